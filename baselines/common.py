"""What every method shares: the run context, envs, policy factories, curves, checkpoints.

A method is a function ``train(ctx: RunContext) -> TrainOutput``. It trains in
``ctx.out_dir`` and returns a picklable policy factory, which the caller evaluates with
:func:`asm_envs.evaluation.evaluate`; learning-curve points are evaluated the same way,
in this process (:func:`curve_point`).

Checkpoints (:func:`save_checkpoint`, :func:`load_checkpoint`) are ``.npz`` files read
without unpickling: arrays as npz entries, everything else (generator states included)
as JSON. SB3's own model files are the exception: they are written and read only by SB3
(:func:`load_sb3`), whose ``load`` unpickles parts of them, so load them only from run
directories you trust.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs._checks import fail
from asm_envs.atomic import atomic_write_npz
from asm_envs.errors import DataError
from asm_envs.evaluation import EpisodeRecord, evaluate
from asm_envs.safe_io import array_sha256, read_npz, verify_checksums

__all__ = [
    "BIT_GENERATORS",
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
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

    Trusted files only: SB3's ``load`` unpickles parts of the zip (:func:`load_sb3`).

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
    """``PPO.load`` / ``SAC.load`` on the CPU: for trusted files only.

    SB3's zip stores some attributes (spaces, schedules, the policy class) with
    cloudpickle, and ``load`` unpickles them, so a crafted model file can run code. The
    package loads SB3 files only from run directories it wrote itself; never point this
    at a file from elsewhere.
    """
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
#: ``format`` of a checkpoint's state document; ``version`` is :data:`CHECKPOINT_VERSION`.
CHECKPOINT_FORMAT = "baselines-checkpoint"
CHECKPOINT_VERSION = 1
#: The npz entry holding the JSON state document (the other entries are its arrays).
_STATE_ENTRY = "__state__"
#: Tags of the values JSON cannot hold; a state's own dict keys may not start with "__".
_ARRAY, _GENERATOR = "__array__", "__generator__"
#: Bit generators a checkpointed ``np.random.Generator`` may name (NumPy's own).
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_STORABLE = ("None, bool, int, float, str, list, tuple, dict with str keys, numeric ndarray, "
             "np.random.Generator")


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Write ``state`` to ``path`` (an ``.npz``) atomically; nothing in it is a pickle.

    The arrays are npz entries; everything else, generator states included
    (``bit_generator.state``), is one JSON document in the entry ``__state__``, with the
    SHA-256 of every array. An interrupted write leaves the previous checkpoint.

    Parameters
    ----------
    path : Path
        The checkpoint file (``*.npz``).
    state : dict
        Values may be None, bool, int, float, str, lists, tuples (loaded as lists), dicts
        with str keys not starting with ``"__"``, numeric ndarrays, NumPy scalars and
        ``np.random.Generator`` objects.

    Raises
    ------
    asm_envs.errors.ConfigError
        If a value is of another type (nothing is written then).
    """
    arrays: dict[str, np.ndarray] = {}
    doc = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION,
           "state": _encode(state, arrays, "state")}
    doc["checksums"] = {k: array_sha256(v) for k, v in arrays.items()}
    atomic_write_npz(path, {**arrays, _STATE_ENTRY: np.array(json.dumps(doc))})


def load_checkpoint(path: Path) -> dict[str, Any] | None:
    """The state saved by :func:`save_checkpoint`, or None if there is none.

    Read with :func:`asm_envs.safe_io.read_npz`: nothing is unpickled, object arrays and
    damaged files are refused, and every array is checked against its SHA-256.

    Parameters
    ----------
    path : Path
        The checkpoint file (``*.npz``).

    Returns
    -------
    dict or None
        The state, tuples as lists and generators as ``np.random.Generator``; None if
        ``path`` does not exist.

    Raises
    ------
    asm_envs.errors.DataError
        If ``path`` is not a checkpoint (a pickle, a damaged file, an unknown format
        version), or if it does not exist but an older version's pickle checkpoint
        (``path`` with the suffix ``.pkl``) does: that one is never loaded either.
    """
    p = Path(path)
    if not (p.exists() or p.is_symlink()):
        legacy = p.with_suffix(".pkl")
        if legacy.exists():
            raise DataError(legacy, "is a pickle checkpoint of an older version; it is never "
                                    "loaded (unpickling can run arbitrary code): delete it, "
                                    "or start the run afresh (asm-envs rl train --fresh)")
        return None
    arrays = read_npz(p)
    doc = _state_document(p, arrays.pop(_STATE_ENTRY, None))
    verify_checksums(p, arrays, doc.get("checksums"))
    state = _decode(p, doc.get("state"), arrays, "state")
    if not isinstance(state, dict):
        raise DataError(p, f"holds a {type(state).__name__}; expected an object",
                        field="state")
    return state


def _encode(obj: Any, arrays: dict[str, np.ndarray], where: str) -> Any:
    """``obj`` as JSON, its arrays moved to ``arrays`` (tagged ``{"__array__": name}``)."""
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, np.generic) and obj.dtype.kind in "biuf":
        return obj.item()
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "biufc":
        name = f"a{len(arrays)}"
        arrays[name] = np.ascontiguousarray(obj)
        return {_ARRAY: name}
    if isinstance(obj, np.random.Generator):
        st = obj.bit_generator.state
        if st.get("bit_generator") not in BIT_GENERATORS:
            raise fail(where, obj, f"generators of {BIT_GENERATORS}",
                       problem="cannot be checkpointed")
        return {_GENERATOR: st}
    if isinstance(obj, (list, tuple)):
        return [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, dict):
        bad = [k for k in obj if not isinstance(k, str) or k.startswith("__")]
        if bad:
            raise fail(f"{where} key", bad[0], 'str not starting with "__"',
                       problem="cannot be checkpointed")
        return {k: _encode(v, arrays, f"{where}.{k}") for k, v in obj.items()}
    raise fail(where, type(obj).__name__, _STORABLE, problem="cannot be checkpointed")


def _state_document(path: Path, entry: np.ndarray | None) -> dict[str, Any]:
    """The JSON document of a checkpoint's ``__state__`` entry, format checked."""
    if entry is None or entry.shape != () or entry.dtype.kind != "U":
        raise DataError(path, "is missing or not a string; is this a checkpoint?",
                        field=_STATE_ENTRY)
    try:
        doc = json.loads(str(entry[()]))
    except (json.JSONDecodeError, RecursionError) as exc:
        raise DataError(path, f"is not valid JSON: {exc}", field=_STATE_ENTRY) from None
    if not isinstance(doc, dict) or doc.get("format") != CHECKPOINT_FORMAT:
        raise DataError(path, f"is not a {CHECKPOINT_FORMAT!r} document",
                        field=_STATE_ENTRY)
    if doc.get("version") != CHECKPOINT_VERSION:
        raise DataError(path, f"has an unknown format version; allowed: {CHECKPOINT_VERSION}",
                        field="version", value=doc.get("version"))
    return doc


def _decode(path: Path, obj: Any, arrays: dict[str, np.ndarray], where: str) -> Any:
    """The value :func:`_encode` encoded as ``obj`` (tagged arrays and generators)."""
    if isinstance(obj, list):
        return [_decode(path, v, arrays, f"{where}[{i}]") for i, v in enumerate(obj)]
    if not isinstance(obj, dict):
        return obj
    if _ARRAY in obj:
        name = obj[_ARRAY]
        if len(obj) != 1 or not isinstance(name, str) or name not in arrays:
            raise DataError(path, "names no array of the file", field=where, value=obj)
        return arrays[name]
    if _GENERATOR in obj:
        return _generator(path, obj[_GENERATOR], where)
    return {k: _decode(path, v, arrays, f"{where}.{k}") for k, v in obj.items()}


def _generator(path: Path, state: Any, where: str) -> np.random.Generator:
    """A Generator with the recorded ``bit_generator.state`` (NumPy's bit generators only)."""
    name = state.get("bit_generator") if isinstance(state, dict) else None
    if name not in BIT_GENERATORS:
        raise DataError(path, f"is not a generator state of {BIT_GENERATORS}", field=where,
                        value=name)
    bit = getattr(np.random, name)(0)
    try:
        bit.state = state
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
        raise DataError(path, f"is not a valid {name} state: {exc}", field=where) from None
    return np.random.Generator(bit)


def make_logger(out_dir: Path) -> Any:
    """An SB3 logger writing TensorBoard event files and a CSV under ``out_dir/tb``."""
    from stable_baselines3.common.logger import configure

    return configure(str(Path(out_dir) / "tb"), ["tensorboard", "csv"])
