"""The subcommands' ``--backend``, ``--workers`` and ``--ray-address`` options."""

from __future__ import annotations

from typing import Any

from asm_envs.parallel.run import BACKENDS, DEFAULT_BACKEND

__all__ = ["add_backend_arguments", "check_backend_arguments"]


def add_backend_arguments(parser: Any, *, workers_help: str = "jobs run at once") -> None:
    """Add ``--backend``, ``--workers`` and ``--ray-address`` to an argparse parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    workers_help : str
        What one worker runs, for ``--workers``'s help text.
    """
    parser.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND,
                        help="where the jobs run: serial (this process), process (a local "
                             "pool of spawned processes) or ray (Ray tasks on a local "
                             "instance or, with --ray-address, a cluster); the numbers "
                             f"do not depend on it (default: {DEFAULT_BACKEND})")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help=f"{workers_help} (>= 1; the pool's processes, or Ray tasks "
                             "in flight and the local Ray instance's CPUs; ignored by "
                             "serial; default: 2)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="join a running Ray cluster (started with `ray start --head`; "
                             "e.g. HEAD_IP:6379, or auto) instead of starting a local one; "
                             "needs --backend ray")


def check_backend_arguments(parser: Any, args: Any) -> None:
    """``parser.error`` (exit status 2) for bad ``--workers`` / ``--ray-address`` values."""
    if args.workers < 1:
        parser.error(f"--workers={args.workers} is out of range; allowed: integers >= 1")
    if args.ray_address is not None and args.backend != "ray":
        parser.error(f"--ray-address={args.ray_address!r} needs --backend ray "
                     f"(got --backend {args.backend})")
    if args.ray_address is not None and not args.ray_address.strip():
        parser.error("--ray-address='' is out of range; allowed: HOST:PORT, "
                     "ray://HOST:PORT or auto")
