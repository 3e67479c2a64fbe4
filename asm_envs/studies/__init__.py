"""Studies and measurements over the envs: the tactile calibration, its fit and ablation,
the soak, the cross-machine drift and the speed benchmarks.

The floor above every other folder of ``asm_envs`` (it runs demos, datasets and envs); the
``asm-envs`` subcommands (``asm_envs.cli``) call it. Import the modules themselves
(``asm_envs.studies.calibrate``): this ``__init__`` imports nothing, so that loading one
study does not load the others' dependencies.
"""
