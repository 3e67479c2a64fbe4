"""``python -m asm_envs``: the ``asm-envs`` command."""

from asm_envs.cli import main

raise SystemExit(main())
