"""What every method shares: the run context, envs, policy factories, curves, checkpoints.

A method is a function ``train(ctx: RunContext) -> TrainOutput``. It trains in
``ctx.out_dir`` and returns a picklable policy factory, which the caller evaluates with
:func:`asm_envs.evaluation.evaluate`; learning-curve points are evaluated the same way,
in this process (:func:`curve_point`).
"""

from __future__ import annotations

import math
import os
import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_path
from asm_envs.evaluation import EpisodeRecord, evaluate

__all__ = [
    "CURVE_FIELDS",
    "RunContext",
    "SB3Factory",
    "TrainOutput",
    "curve_point",
    "eval_seeds_for",
    "load_checkpoint",
    "make_logger",
    "make_step_env",
    "save_checkpoint",
    "seed_sequence",
    "set_torch_threads",
]

#: Episode fields kept per curve point.
CURVE_FIELDS = ("tilt_deg", "seed", "misalignment_p3_mean_deg", "success")


def set_torch_threads(n: int = 1) -> None:
    """``torch.set_num_threads(n)`` (the machine is shared; RL runs use one core each)."""
    import torch

    torch.set_num_threads(int(n))


def seed_sequence(*keys: int | str) -> np.random.SeedSequence:
    """A seed sequence from integers and strings (strings hashed stably, not ``hash``)."""
    ints = []
    for k in keys:
        if isinstance(k, str):
            ints.append(int.from_bytes(k.encode()[:8].ljust(8, b"\0"), "little"))
        else:
            ints.append(int(k))
    return np.random.SeedSequence(ints)


def eval_seeds_for(seed: int, n: int) -> list[int]:
    """Evaluation episode seeds of training seed ``seed``: ``1000 * seed + k``, k < n.

    Distinct from every training episode seed (those come from the training RNG), the
    same for every method, so scores pair up across methods at (tilt, seed).
    """
    return [1000 * int(seed) + k for k in range(int(n))]


@dataclass
class RunContext:
    """Everything one training run needs.

    Attributes
    ----------
    method : str
    seed : int
    out_dir : Path
        Run directory (checkpoints, TensorBoard logs, the trained model).
    hp : dict
        The method's hyperparameters (:func:`baselines.config.load_hyperparams`).
    episodes : int or None
        Env-episode budget; None takes ``hp["n_timesteps"]`` (timesteps for SB3
        methods, episodes for the episodic ones).
    tilt_deg : float or None
        The single tilt of a per-tilt or fine-tuning run [deg].
    train_range_deg : (float, float)
        Roll range of the from-scratch training envs [deg].
    curve_tilts : tuple of float
        Learning-curve tilts [deg] (per-tilt methods use ``tilt_deg``).
    curve_seeds : list of int
        Learning-curve episode seeds.
    curve_points : int
        Curve evaluations over the budget.
    pmnn_bundle : Path or None
        The demo PMNN's ``CouplingPolicy`` bundle.
    dataset : Path or None
        The demo dataset the PMNN was trained on.
    progress : bool
        Show progress bars.
    resume : bool
        Continue from the last checkpoint in ``out_dir`` if there is one.
    """

    method: str
    seed: int
    out_dir: Path
    hp: dict[str, Any]
    episodes: int | None = None
    tilt_deg: float | None = None
    train_range_deg: tuple[float, float] = (2.5, 10.0)
    curve_tilts: tuple[float, ...] = ()
    curve_seeds: list[int] = field(default_factory=list)
    curve_points: int = 0
    pmnn_bundle: Path | None = None
    dataset: Path | None = None
    progress: bool = True
    resume: bool = True

    @property
    def env_id(self) -> str:
        """The env the method trains on."""
        return str(self.hp["env_id"])

    def rng(self, *keys: int | str) -> np.random.Generator:
        """A generator for this run (method, seed, keys): no global RNG is touched."""
        return np.random.default_rng(seed_sequence(self.method, self.seed, *keys))

    def require_pmnn(self) -> Path:
        """The PMNN bundle, or a clear error."""
        if self.pmnn_bundle is None or not (Path(self.pmnn_bundle) / "policy.json").is_file():
            raise ValueError(f"method {self.method!r} needs a PMNN bundle; got "
                             f"pmnn_bundle={self.pmnn_bundle!r}")
        return Path(self.pmnn_bundle)

    def curve_schedule(self, budget: int, *, start: bool) -> list[int]:
        """Episode counts at which to evaluate: ``curve_points`` evenly up to ``budget``."""
        n = max(0, int(self.curve_points))
        pts = sorted({max(1, math.ceil(budget * (i + 1) / n)) for i in range(n)}) if n else []
        return ([0] if start else []) + [p for p in pts if p <= budget]


@dataclass
class TrainOutput:
    """What a training run returns.

    Attributes
    ----------
    factory : callable
        Picklable ``factory(env) -> policy`` of the trained policy.
    env_id : str
        The step-wise env it is evaluated in.
    episodes, steps : int
        Env episodes (resets) and env steps (100 Hz) used in training, curve
        evaluations excluded.
    curve : list of dict
        ``{"episodes", "steps", "records": [{tilt_deg, seed, misalignment, success}]}``.
    extra : dict
        Method-specific JSON-friendly details.
    """

    factory: Callable[[Any], Any]
    env_id: str
    episodes: int
    steps: int
    curve: list[dict[str, Any]] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def make_step_env(env_id: str, *, tilt_deg: float | None = None,
                  train_range_deg: tuple[float, float] | None = None, **kwargs: Any) -> Any:
    """A step-wise (or episodic) scraping env with the tilt drawn as the run needs.

    Parameters
    ----------
    env_id : str
    tilt_deg : float, optional
        A fixed tilt [deg] (a one-setting discrete distribution).
    train_range_deg : (float, float), optional
        Uniform roll range [deg] otherwise.
    **kwargs
        Other env kwargs.

    Returns
    -------
    gymnasium.Env
    """
    import gymnasium as gym

    import asm_envs  # noqa: F401  (registers the ids)

    if tilt_deg is not None:
        kwargs.update(tilt_distribution="discrete", settings_deg=(float(tilt_deg),))
    elif train_range_deg is not None:
        kwargs.update(tilt_distribution="uniform",
                      roll_range_deg=tuple(float(t) for t in train_range_deg))
    return gym.make(env_id, **kwargs)


@dataclass(frozen=True)
class SB3Factory:
    """Picklable factory of a saved SB3 model (SB3's own ``load``), for ``evaluate``.

    Attributes
    ----------
    path : str
        The ``.zip`` written by ``model.save``.
    algo : {"ppo", "sac"}
    """

    path: str
    algo: str

    def __call__(self, env: Any) -> Any:
        """The loaded model (``evaluate`` wraps its ``predict``)."""
        set_torch_threads(1)
        return load_sb3(self.algo, self.path)


def sb3_class(algo: str) -> Any:
    """The SB3 algorithm class of ``algo``."""
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo not in classes:
        raise ValueError(f"algo={algo!r} is not supported; allowed: {tuple(classes)}")
    return classes[algo]


def load_sb3(algo: str, path: str | os.PathLike, env: Any = None) -> Any:
    """``PPO.load`` / ``SAC.load`` on the CPU."""
    return sb3_class(algo).load(str(path), env=env, device="cpu")


def curve_point(factory: Callable[[Any], Any], *, env_id: str, tilts: Sequence[float],
                seeds: Sequence[int], episodes: int, steps: int,
                name: str = "curve") -> dict[str, Any]:
    """One learning-curve point: the current policy evaluated in this process.

    Parameters
    ----------
    factory : callable
        ``factory(env) -> policy`` of the current policy (need not be picklable).
    env_id : str
    tilts : sequence of float
        [deg]
    seeds : sequence of int
    episodes, steps : int
        Training env episodes and steps so far.
    name : str
        Policy name in the records.

    Returns
    -------
    dict
        ``{"episodes", "steps", "records"}`` (see :class:`TrainOutput`).
    """
    records = evaluate({name: factory}, list(tilts), list(seeds), env_id=env_id, workers=1,
                       progress=False)
    return {"episodes": int(episodes), "steps": int(steps),
            "records": [record_row(r) for r in records]}


def record_row(r: EpisodeRecord) -> dict[str, Any]:
    """The curve fields of an episode record."""
    return {"tilt_deg": float(r.tilt_deg), "seed": int(r.seed),
            "misalignment_p3_mean_deg": float(r.misalignment_p3_mean_deg),
            "success": bool(r.success)}


# ------------------------------------------------------------------ checkpoints
def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Pickle ``state`` to ``path`` atomically (an interrupted write leaves the old one)."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(pickle.dumps(state))


def load_checkpoint(path: Path) -> dict[str, Any] | None:
    """The state saved by :func:`save_checkpoint`, or None if there is none."""
    p = Path(path)
    if not p.is_file():
        return None
    with p.open("rb") as fh:
        return pickle.load(fh)


def make_logger(out_dir: Path) -> Any:
    """An SB3 logger writing TensorBoard event files and a CSV under ``out_dir/tb``."""
    from stable_baselines3.common.logger import configure

    return configure(str(Path(out_dir) / "tb"), ["tensorboard", "csv"])
