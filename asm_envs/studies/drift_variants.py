"""The cross-machine drift study's variants: the switches that emulate another machine.

Light (stdlib only), so that ``asm-envs drift --help`` can list them. Each variant is
a set of environment variables that selects another code path of the same computation:
numba's target CPU, OpenBLAS's kernels, numpy's SIMD loops, or the numpy fallback of the
DMP kernels. :data:`SENSITIVITY` lists the real changes (a controller gain changed by 1 %)
that a cross-machine tolerance must still catch.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["DEFAULT_VARIANTS", "EPISODE_KINDS", "SENSITIVITY", "VARIANTS",
           "variant_environment"]

#: Extra environment of each variant (on top of the caller's environment).
VARIANTS: dict[str, dict[str, str]] = {
    "host": {},
    "host_again": {},
    "numba_generic": {"NUMBA_CPU_NAME": "generic"},
    "openblas_prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "openblas_sandybridge": {"OPENBLAS_CORETYPE": "SandyBridge"},
    "other_machine": {"NUMBA_CPU_NAME": "generic", "OPENBLAS_CORETYPE": "Prescott"},
    "numpy_simd_baseline": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    "numpy": {"ASM_ENVS_DMP_NUMBA": "0"},
}
#: The variants run by default, the reference ``host`` first.
DEFAULT_VARIANTS = ("host", "host_again", "numba_generic", "openblas_prescott",
                    "openblas_sandybridge", "numpy_simd_baseline", "other_machine", "numpy")
#: Real changes the tolerances must still catch: a controller gain changed by 1 %
#: (``--with-sensitivity``). Each is (description, SimConfig field path, factor).
SENSITIVITY: dict[str, tuple[str, str, float]] = {
    "hand_kp_lin_+1%": ("hand impedance 3000 -> 3030 N/m", "scene.hand_kp_lin", 1.01),
    "force_kp_+1%": ("z force loop kp +1 %", "force.kp", 1.01),
}

#: The closed-loop episodes of each run: the oracle and an open-loop kernel-weights policy.
EPISODE_KINDS = ("oracle", "kernel_weights")


def variant_environment(name: str, out_dir: str | os.PathLike[str],
                        base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment a variant's process runs under.

    Parameters
    ----------
    name : str
        A key of :data:`VARIANTS`.
    out_dir : path-like
        The study's output directory: the variant's numba cache goes in
        ``out_dir/numba_cache_<name>``.
    base : mapping, optional
        The environment to start from (default: this process's).

    Returns
    -------
    dict
        ``base`` plus the variant's switches; ``ASM_ENVS_DMP_NUMBA`` removed unless the
        variant is ``numpy``; ``NUMBA_CACHE_DIR`` of its own (numba keys its cache by CPU
        name, but a fresh one proves that no variant runs machine code compiled for
        another).
    """
    env = {**(os.environ if base is None else base), **VARIANTS[name]}
    if name != "numpy":
        env.pop("ASM_ENVS_DMP_NUMBA", None)
    env["NUMBA_CACHE_DIR"] = str(Path(out_dir) / f"numba_cache_{name}")
    return env
