"""A synthetic corrected-demo dataset with a learnable ground truth, for smoke runs and tests.

``asm-envs benchmark --synthetic`` (:data:`BENCHMARK_SYNTHETIC`) benchmarks on it
without the simulator; the tests use it as a small dataset file. It says nothing about the
simulator. Built only with the public API of :mod:`asm_envs.datasets`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.constants import N_TACTILE_CHANNELS, ROLL_AXIS
from asm_envs.datasets import DemoRecord, PrimitivePairs, write_dataset
from asm_envs.datasets.hdf5 import demo_id_for
from asm_envs.demos import METRIC_NAMES
from asm_envs.dmp import CanonicalSystem

__all__ = ["BENCHMARK_SYNTHETIC", "synthetic_demos", "write_synthetic_dataset"]

#: The :func:`synthetic_demos` arguments of ``asm-envs benchmark --synthetic``: the
#: default 4 settings x 15 demos, primitives of 2.6, 3.7 and 3.6 s.
BENCHMARK_SYNTHETIC: dict[str, Any] = {"demos_per_setting": 15,
                                       "durations_s": (2.6, 3.7, 3.6)}


def synthetic_demos(settings_deg: Sequence[float] = (2.5, 5.0, 7.5, 10.0),
                    demos_per_setting: int = 4,
                    durations_s: Sequence[float] = (1.0, 1.5, 1.5),
                    rate_hz: float = 100.0, seed: int = 0) -> list[DemoRecord]:
    """Synthetic corrected demos with a phase-dependent, learnable ground truth.

    Per demo a latent tilt ``s = roll/10 * (1 + 0.15 n)``; electrode deviations
    ``dS = 40 s (1.3 - p) a + sum_r b_r phi_r(p) m_r + 0.5 e`` (fixed mixing
    vectors ``a``, ``m_r``; four per-demo nuisance factors ``b_r`` with phase
    shapes ``phi_r`` that carry no information on the target, so that the
    electrodes span about 5 dimensions; white noise ``e``), and the roll coupling
    term (primitives 2 and 3)
    ``C = -0.05 s u (1 + 0.8 sin(3 pi (1 - p))) + noise``: it vanishes with
    ``u`` and its gain depends on the phase, which is what a PMNN represents.
    Only for tests and smoke runs; it says nothing about the simulator. The raw
    recordings (pose, tactile, metrics) are placeholders of the right shapes.

    Parameters
    ----------
    settings_deg : sequence of float
        Board roll of each setting [deg].
    demos_per_setting : int
        Demos per setting (the K of leave-one-demo-out).
    durations_s : sequence of 3 floats
        Duration of primitives 1, 2 and 3 [s].
    rate_hz : float
        Sample rate of the pairs [Hz].
    seed : int
        Seed of everything random.

    Returns
    -------
    list of DemoRecord
    """
    n_ch = N_TACTILE_CHANNELS
    rng = np.random.default_rng(seed)
    cs = CanonicalSystem()
    mix = rng.normal(size=n_ch)
    nuisance_mix = rng.normal(size=(4, n_ch))
    demos = []
    for si, roll in enumerate(settings_deg):
        for trial in range(demos_per_setting):
            s = roll / 10.0 * (1.0 + 0.15 * rng.normal())
            nuisance_amp = 1.0 * rng.normal(size=4)  # per-demo, unrelated to the target
            prims = {}
            for i, dur in zip((1, 2, 3), durations_s, strict=True):
                k = int(round(dur * rate_hz))
                t = np.arange(k) / rate_hz
                p, u = cs.phase(t, dur)
                shapes = np.stack([np.ones(k), p, np.sin(np.pi * p), p**2], axis=1)
                dS = (40.0 * s * np.outer(1.3 - p, mix)
                      + (shapes * nuisance_amp) @ nuisance_mix
                      + 0.5 * rng.normal(size=(k, n_ch)))
                C = 1e-3 * rng.normal(size=(k, 3))
                if i > 1:
                    clean = -0.05 * s * u * (1.0 + 0.8 * np.sin(3.0 * np.pi * (1.0 - p)))
                    C[:, ROLL_AXIS] = clean + 0.05 * clean.std() * rng.normal(size=k)
                prims[i] = PrimitivePairs(t=t, p=p, u=u, dS=dS, C_target=C)
            n_tac = sum(len(pp.t) for pp in prims.values())
            n_pose = 3 * n_tac
            b1 = 3 * len(prims[1].t)
            raw = {"t_pose": np.arange(n_pose) / (3 * rate_hz),
                   "pose": np.tile([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (n_pose, 1)),
                   "t_tactile": np.arange(n_tac) / rate_hz,
                   "tactile": np.zeros((n_tac, n_ch), dtype=np.int16),
                   "segments": np.array([0, b1, b1 + 3 * len(prims[2].t), n_pose]),
                   "metrics": np.zeros((n_pose, len(METRIC_NAMES)))}
            demos.append(DemoRecord(demo_id_for(si, trial), float(roll), trial, si,
                                    int(rng.integers(2**31)), raw, prims))
    return demos


def write_synthetic_dataset(path: Path, **kwargs: Any) -> Path:
    """Write :func:`synthetic_demos` (``kwargs``) as a dataset file with ``synthetic`` metadata.

    Parameters
    ----------
    path : Path
        Dataset file to write.
    **kwargs
        Passed to :func:`synthetic_demos`.

    Returns
    -------
    Path
    """
    demos = synthetic_demos(**kwargs)
    meta = {"synthetic": True, "generator": "feedback_models.bench.synthetic.synthetic_demos",
            "settings_deg": sorted({d.roll_deg for d in demos}),
            "kwargs": {k: (list(v) if isinstance(v, tuple | list) else v)
                       for k, v in kwargs.items()}}
    write_dataset(path, demos, meta)
    return Path(path)

