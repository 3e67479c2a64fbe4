"""The tactile fit's recording: the contact loads of one physics run, replayed per candidate.

The physics is run once (:func:`record`): every tactile sample of the simulated episodes
logs the contact loads it came from (pad normal forces, fingertip forces and torques,
``ScrapingSim.contact_log``). Each candidate electrode model is then evaluated offline on
those loads, with its own noise, drift and filter (:func:`simulate_recording`), which
makes one evaluation take about a second. :func:`load_or_record` keeps the loads in
``recording.npz``, keyed by the physics and the recording's settings, so that a second
fit with the same physics reuses them.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from asm_envs.calibration.real_trial import HAND208_ROLL_DEG
from asm_envs.demos import build_skill, collect_demos, unroll_plan
from asm_envs.demos.demonstrator import DemonstratorConfig
from asm_envs.sim import ScrapingSim
from asm_envs.sim.tactile import BioTacArray, TactileConfig

__all__ = [
    "DATASET_SETTINGS",
    "PATTERN_SETTINGS",
    "load_or_record",
    "record",
    "recording_key",
    "simulate_counts",
    "simulate_recording",
]

#: Corrected settings of the dataset (the pooled PCA of the sign-blind statistics) [deg].
DATASET_SETTINGS = (2.5, 5.0, 7.5, 10.0)
#: Further settings of the recording: the second real trial's tilt, and negative tilts for
#: the pinning target (no pinned electrode within +-10 deg) [deg].
PATTERN_SETTINGS = (float(HAND208_ROLL_DEG), -2.5, -5.0, -10.0)


def record(sim: ScrapingSim, *, settings: tuple[float, ...], n_demos: int, n_unrolls: int,
           seed: int, teacher: DemonstratorConfig | None = None) -> dict:
    """Run the skill's unrolls and corrected demos once, logging the contact loads.

    Parameters
    ----------
    sim : ScrapingSim
        The simulator of the recording (its physics; the electrode model is not used).
    settings : tuple of float
        Board rolls of the corrected demos [deg].
    n_demos : int
        Corrected demos per setting.
    n_unrolls : int
        Nominal unrolls of the skill (``S_expected`` is their mean).
    seed : int
        Master seed (the skill is fitted from 15 nominal demos with it).
    teacher : DemonstratorConfig, optional
        The teacher of the corrected demos.

    Returns
    -------
    dict
        ``boundaries`` (the primitives' boundaries in tactile samples), ``nominal`` and
        one entry per setting (a float key): the loads ``(pads, forces, torques)``, each
        shaped (episodes, T, ...).

    Raises
    ------
    RuntimeError
        A corrected demo went unstable.
    """
    skill = build_skill(seed=seed, n_demos=15, progress=False, sim=sim)
    plan = skill.plan()
    out: dict = {"boundaries": tuple(int(b) // sim.tactile_every for b in plan.boundaries)}
    log: list[Any] = []
    sim.contact_log = log
    unroll_plan(skill, n_unrolls, seed, sim=sim)
    out["nominal"] = _split(log, n_unrolls)
    for roll in tqdm(settings, desc="corrected demos", unit="setting"):
        log.clear()
        demos = collect_demos((roll,), n_demos=n_demos, seed=seed, mode="corrected",
                              plan=plan, progress=False, sim=sim, config=teacher)
        if any(d.sim_unstable for d in demos):
            raise RuntimeError(f"a corrected demo at {roll} deg went unstable")
        out[float(roll)] = _split(log, n_demos)
    sim.contact_log = None
    return out


def _split(log: list, n: int) -> tuple[np.ndarray, ...]:
    """The logged loads (pads, forces, torques) of ``n`` equal episodes, shaped
    (n, T, ...) each."""
    pads, forces, torques = (np.array([e[i] for e in log]) for i in range(3))
    return tuple(a.reshape(n, -1, *a.shape[1:]) for a in (pads, forces, torques))


def recording_key(sim: ScrapingSim, settings: tuple[float, ...], teacher: DemonstratorConfig,
                  *, demos: int, unrolls: int, seed: int) -> np.ndarray:
    """The cache key of a recording: its sizes, seed and a hash of the physics (int64 (4,)).

    The loads depend on the physics and the recording, not on the electrode model.
    """
    physics = hashlib.sha256(repr((sim.config.scene, sim.config.force, sim.config.roll,
                                   sim.config.control_hz, sim.config.tactile_average,
                                   settings, teacher)).encode()
                             ).hexdigest()
    return np.array([demos, unrolls, seed, int(physics[:12], 16)]).astype(np.int64)


def load_or_record(cache: Path, sim: ScrapingSim, *, settings: tuple[float, ...],
                   demos: int, unrolls: int, seed: int,
                   teacher: DemonstratorConfig) -> dict:
    """The recording of :func:`record`, from ``cache`` if it holds this one, else recorded
    and written there (``.npz``)."""
    names: tuple[Any, ...] = ("nominal", *settings)
    key = recording_key(sim, settings, teacher, demos=demos, unrolls=unrolls, seed=seed)
    if cache.exists() and np.array_equal(np.load(cache)["key"], key):
        # the physics does not depend on the electrode model: reuse its loads
        with np.load(cache) as z:
            rec: dict[Any, Any] = {"boundaries": tuple(int(b) for b in z["boundaries"])}
            for name in names:
                rec[name] = tuple(z[f"{name}_{i}"] for i in range(3))
        return rec
    rec = record(sim, settings=settings, n_demos=demos, n_unrolls=unrolls, seed=seed,
                 teacher=teacher)
    arrays: dict[str, Any] = {f"{name}_{i}": rec[name][i] for name in names for i in range(3)}
    np.savez(cache, key=key, boundaries=np.array(rec["boundaries"]), **arrays)
    return rec


def simulate_counts(arr: BioTacArray, loads: tuple, seed: int) -> np.ndarray:
    """Counts (n_episodes, T, 38) of ``arr`` on logged loads; episode ``i`` seeded
    ``(seed, i)``."""
    pads, forces, torques = loads
    out = np.empty((pads.shape[0], pads.shape[1], arr.n_channels))
    for i in range(pads.shape[0]):
        arr.reset(np.random.default_rng([seed, i]))
        out[i] = arr.sample_sequence(pads[i], forces[i], torques[i])
    return out


def simulate_recording(config: TactileConfig, rec: dict[Any, Any], pad_pos: np.ndarray,
                       pad_nrm: np.ndarray) -> dict:
    """The counts of ``config`` on every recorded setting.

    Parameters
    ----------
    config : TactileConfig
        The candidate electrode model.
    rec : dict
        :func:`record`.
    pad_pos, pad_nrm : ndarray
        The pads' positions [m] and normals (``ScrapingSim.pad_positions``,
        ``pad_normals``).

    Returns
    -------
    dict
        ``"nominal"`` (seeded 7), each corrected setting (seeded 11), counts shaped
        (episodes, T, 38), and ``"baseline"``, the sensor's resting values (38,)
        [counts]. Both the statistics and the pattern read these, so one evaluation
        simulates once.
    """
    arr = BioTacArray(pad_pos, pad_nrm, config, n_fingers=2)
    out: dict = {"nominal": simulate_counts(arr, rec["nominal"], 7),
                 "baseline": arr.baseline.reshape(-1)}
    for key, loads in rec.items():
        if isinstance(key, float):
            out[key] = simulate_counts(arr, loads, 11)
    return out

