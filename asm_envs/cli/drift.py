"""Measure how far results drift across CPUs and math libraries.

The project's results are bit-exact on one machine. Another x86-64 CPU can round
differently: numba compiles for the host CPU (AVX2 and AVX-512 give different
instruction selection), and OpenBLAS picks its kernels by CPU. This command emulates
"another machine" on this one with the switches that select those code paths, runs the
same seeded work under each in a fresh subprocess, and measures how far it drifts from
the host run, in physical units:

* a full corrected demo at --tilt-deg (the dataset's unit of collection): TCP position
  [mm], orientation [deg], electrode counts, paint fraction;
* the default skill regenerated as `asm-envs fit-skill` does (seed 0, 15 demos): the
  plan's position [mm] and orientation [deg], the expected traces ``S_expected``
  [counts];
* closed-loop episodes of TiltBoardScraping-v2 at --tilt-deg: the oracle and an
  open-loop kernel-weights policy; roll misalignment [deg] per step and the paint
  removed [fraction].

The variants (--variants):

* ``host``: no switch (the reference);
* ``host_again``: no switch either, in another process: the same-machine promise, which
  must show no difference at all;
* ``numba_generic``: ``NUMBA_CPU_NAME=generic`` (numba compiles for a generic x86-64);
* ``openblas_<core>``: ``OPENBLAS_CORETYPE=<core>`` (OpenBLAS's kernels for that core);
* ``numpy_simd_baseline``: ``NPY_DISABLE_CPU_FEATURES=X86_V3`` (numpy's ufuncs without
  their AVX2/AVX-512 loops; an AVX-512 machine runs other loops than an AVX2 one);
* ``other_machine``: numba generic and OpenBLAS Prescott at once (what .ci/run uses for
  its second pass);
* ``numpy``: ``ASM_ENVS_DMP_NUMBA=0`` (the numpy fallback paths instead of numba).

The tolerances of the tests that compare with files made elsewhere
(tests/test_cross_machine.py) are taken from these numbers; docs/cross_machine.md lists
them with their source.

Outputs in --out: drift.json, drift.md (the table, also printed) and drift.png.

Examples
--------
  asm-envs drift --out runs/drift
  asm-envs drift --out /tmp/drift --variants host numba_generic --no-skill
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs drift`` (and the hidden ones of a variant's process)."""
    p = parser
    p.add_argument("--out", type=Path, default=Path("runs/drift"),
                   help="output directory (default runs/drift)")
    # default None and the names checked in run: asm_envs.studies.drift_variants's
    # DEFAULT_VARIANTS and VARIANTS (the studies are not imported to build the parser)
    p.add_argument("--variants", nargs="+", default=None, metavar="NAME",
                   help="variants to run, 'host' first (default: all of host, host_again, "
                        "numba_generic, openblas_prescott, openblas_sandybridge, "
                        "numpy_simd_baseline, other_machine, numpy)")
    p.add_argument("--tilt-deg", type=float, default=7.5,
                   help="board roll of the demo and the episodes [deg] (default 7.5)")
    p.add_argument("--seed", type=int, default=0, help="seed of every run (default 0)")
    p.add_argument("--with-sensitivity", action="store_true",
                   help="also run the host with each controller gain of SENSITIVITY "
                        "changed by 1 %% (the real changes a tolerance must catch)")
    p.add_argument("--no-skill", action="store_true",
                   help="skip regenerating the default skill (about 30 s per variant)")
    p.add_argument("--no-figures", action="store_true", help="write no PNG")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    # one variant's process (asm_envs.studies.drift runs it): not for the user
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--worker-gain", default=None, help=argparse.SUPPRESS)
    p.add_argument("--worker-out", type=Path, default=None, help=argparse.SUPPRESS)


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """``viz`` (matplotlib) for the figure; nothing with --no-figures or in a worker."""
    return () if args.worker is not None or args.no_figures else ("viz",)


def command_line(args: argparse.Namespace) -> str:
    """The ``asm-envs drift`` command that reruns this study, every option spelled out."""
    words = ["asm-envs", "drift", "--out", str(args.out), "--variants", *args.variants,
             "--tilt-deg", str(args.tilt_deg), "--seed", str(args.seed)]
    words += [flag for flag, on in (("--with-sensitivity", args.with_sensitivity),
                                    ("--no-skill", args.no_skill),
                                    ("--no-figures", args.no_figures),
                                    ("--no-progress", args.no_progress)) if on]
    return shlex.join(words)


def check_variants(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Fill in --variants's default; ``parser.error`` (exit 2) for an unknown name, as
    argparse's ``choices`` would."""
    from asm_envs.studies.drift_variants import DEFAULT_VARIANTS, VARIANTS

    if args.variants is None:
        args.variants = list(DEFAULT_VARIANTS)
    for name in args.variants:
        if name not in VARIANTS:
            choices = ", ".join(repr(v) for v in sorted(VARIANTS))
            parser.error(f"argument --variants: invalid choice: {name!r} (choose from "
                         f"{choices})")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """A variant's process (hidden --worker), or the whole comparison under --out's lock."""
    check_variants(parser, args)
    if args.worker is None and args.variants[0] != "host":
        parser.error(f"--variants={args.variants!r} is out of range; allowed: a list that "
                     "starts with 'host' (the reference)")
    if abs(args.tilt_deg) > 20:
        parser.error(f"--tilt-deg={args.tilt_deg} is out of range; allowed: [-20, 20]")
    if args.worker is not None:
        if args.worker_out is None:
            parser.error("--worker needs --worker-out")
        from asm_envs.studies.drift_worker import run_worker

        run_worker(args.worker_out, args.tilt_deg, args.seed, gain=args.worker_gain,
                   skill=not args.no_skill)
        return 0
    from asm_envs.output_lock import run_locked
    from asm_envs.studies.drift import VariantFailedError, measure_drift
    from asm_envs.studies.drift_table import format_table

    def work() -> int:
        doc = measure_drift(args.out, variants=args.variants, tilt_deg=args.tilt_deg,
                            seed=args.seed, with_sensitivity=args.with_sensitivity,
                            skill=not args.no_skill, figures=not args.no_figures,
                            progress=not args.no_progress, command=command_line(args))
        print(format_table(doc))
        print("wrote", *doc["files"].values(), sep="\n  ")
        return 0

    return run_locked(args.out, work, failures={VariantFailedError: 1})
