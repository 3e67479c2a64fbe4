"""Hyperparameters (the rows, with an RL-Zoo-format override file) and the benchmark presets.

Every method's hyperparameters and budgets are in its :class:`~baselines.registry.Method`
row. ``hyperparams.yml`` (or any file passed as ``--hyperparams``) overrides them in RL
Zoo's format: one top-level key per method, with RL Zoo's fields (``env_id``,
``n_timesteps``, ``policy``, ``policy_kwargs`` and the algorithm's constructor kwargs;
method-specific knobs under ``method``), merged over the row's (:func:`merge`). The shipped
file overrides nothing.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from asm_envs._checks import check_int, fail
from asm_envs.errors import ConfigError

from .registry import METHODS, get_method

__all__ = ["DEFAULT_HYPERPARAMS", "PRESETS", "Preset", "check_sac_kwargs",
           "effective_hyperparams", "get_preset", "load_hyperparams", "read_overrides",
           "read_yaml"]

DEFAULT_HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams.yml"
#: Keys of a method's entry that are not SB3 constructor kwargs.
META_KEYS = ("env_id", "n_timesteps", "policy", "method")


def read_yaml(path: Path, what: str) -> Any:
    """The YAML document at ``path`` (``what`` names the option in the messages).

    Raises
    ------
    asm_envs.errors.ConfigError
        If the file is missing or is not YAML (a ``ValueError``).
    """
    if not path.is_file():
        raise ConfigError(f"{what}={str(path)!r}: no such file")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None


def read_overrides(path: str | os.PathLike | None = None) -> dict[str, dict[str, Any]]:
    """The entries of an RL-Zoo-format override file, by method.

    Parameters
    ----------
    path : path-like, optional
        The YAML file; default :data:`DEFAULT_HYPERPARAMS`. An empty file overrides
        nothing.

    Returns
    -------
    dict
        Method name -> the hyperparameters it overrides.

    Raises
    ------
    ValueError
        If the file is missing, is not YAML, is not a mapping of method -> mapping, or
        names a method that is not registered.
    """
    p = Path(path) if path is not None else DEFAULT_HYPERPARAMS
    doc = read_yaml(p, "hyperparams")
    doc = {} if doc is None else doc
    if not isinstance(doc, dict) or not all(isinstance(v, dict) for v in doc.values()):
        raise ValueError(f"{p}: expected a mapping of method -> hyperparameters")
    unknown = sorted(set(doc) - set(METHODS))
    if unknown:
        raise ValueError(f"{p}: {unknown} are not methods; allowed: {tuple(METHODS)}")
    return doc


def load_hyperparams(method: str, path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The hyperparameters of ``method``: its row's, with the override file's entry merged in.

    Parameters
    ----------
    method : str
        A registered method.
    path : path-like, optional
        The override file (:func:`read_overrides`); default :data:`DEFAULT_HYPERPARAMS`.

    Returns
    -------
    dict
        A deep copy with ``method`` (dict, possibly empty) and ``policy_kwargs`` (dict)
        always present.

    Raises
    ------
    ValueError
        If ``method`` is not registered, or the file is missing or malformed.
    """
    return effective_hyperparams(method, None, path)


def effective_hyperparams(method: str, preset_override: dict[str, Any] | None = None,
                          path: str | os.PathLike | None = None, *,
                          entry: dict[str, Any] | None = None) -> dict[str, Any]:
    """What a run of ``method`` trains with: its row, then a preset's (or caller's)
    override, then the override file's entry (or ``entry``, if given, instead of the
    file's), each merged over the last (:func:`merge`).

    The file comes last so that a user's ``--hyperparams`` (e.g. a candidate of
    ``asm-envs rl select``) wins over a preset's knobs: the standard preset's
    ``pi2_retrain`` stages once silently replaced a candidate's.

    Raises
    ------
    ValueError
        As :func:`load_hyperparams`.
    """
    row = dict(get_method(method).hyperparams)
    last = read_overrides(path).get(method) if entry is None else entry
    out = merge(merge(row, preset_override), last)
    out.setdefault("method", {})
    out.setdefault("policy_kwargs", {})
    return out


def sb3_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    """The SB3 constructor kwargs of a hyperparameter entry (all but :data:`META_KEYS`)."""
    return {k: copy.deepcopy(v) for k, v in entry.items() if k not in META_KEYS}


def check_sac_kwargs(method: str, kwargs: dict[str, Any]) -> None:
    """Refuse SAC kwargs that SB3 would silently ignore.

    SB3's SAC actor uses ``policy_kwargs.log_std_init`` only with gSDE (``use_sde``);
    otherwise its log std is a linear layer at PyTorch's default initialisation, whatever
    the value (residual SAC once started 2.4 times noisier than its YAML said).

    Parameters
    ----------
    method : str
        The method (for the message).
    kwargs : dict
        SAC constructor kwargs (:func:`sb3_kwargs`).

    Raises
    ------
    asm_envs.errors.ConfigError
        If ``log_std_init`` is set without ``use_sde: true``.
    """
    pk = kwargs.get("policy_kwargs") or {}
    if "log_std_init" in pk and not kwargs.get("use_sde", False):
        raise fail(f"{method}.policy_kwargs.log_std_init", pk["log_std_init"],
                   "only with use_sde: true (SB3's SAC ignores it otherwise; residual_sac "
                   "sets its initial noise with method.action_log_std_init)",
                   problem="has no effect")


@dataclass(frozen=True)
class Preset:
    """One benchmark size.

    The methods' budgets and preset hyperparameters are in their rows
    (:attr:`Method.budgets <baselines.registry.Method.budgets>`,
    :attr:`~baselines.registry.Method.preset_hyperparams`, keyed by the preset's name);
    :attr:`budgets` and :attr:`overrides` collect them.

    Attributes
    ----------
    name : str
    seeds : int
        Training seeds per method (the runs of the rliable statistics).
    eval_seeds : int
        Evaluation episodes per run and tilt: the env seeds ``1000 * seed + k``, ``k <
        eval_seeds`` (:func:`~baselines.common.eval_seeds_for`), the same for every
        method at a training seed, and for the PMNN before fine-tuning. The statistics
        bootstrap over seeds x episodes (:mod:`baselines.stats`).
    trained_tilts, unseen_tilts : tuple of float
        Evaluation tilts [deg] inside and outside the training range.
    finetune_tilts : tuple of float
        Novel tilts of the fine-tuning methods [deg].
    episodic_tilts : tuple of float
        Tilts at which the per-tilt methods (CMA-ES, PI-BB) are run [deg].
    curve_points : int
        Evaluations along each learning curve (plus the start for the fine-tuners).
    curve_tilts : tuple of float
        Tilts of the from-scratch learning curves [deg] (the per-tilt and fine-tuning
        methods use their own tilt).
    curve_seeds : int
        Evaluation episodes per curve point and tilt: the first ``curve_seeds`` of the
        evaluation's env seeds (at most ``eval_seeds``), so with ``curve_seeds ==
        eval_seeds`` a fine-tuner's curve starts on the very episodes of the PMNN's
        evaluation and ends on those of its own.
    demo_demos_per_setting : int
        Demos per setting when the demo dataset has to be collected.
    demo_pmnn_steps : int
        RMSProp steps when the demo PMNN has to be trained.
    speed_steps : int
        Training steps of each side of the speed probe (0 skips it).
    budgets_of : str or None
        The preset whose method budgets, per-preset hyperparameters and demo PMNN this
        one uses (None: its own). The ``validation`` preset names ``standard``, so that a
        setting chosen on its tilts ran with the test's very budget, knobs and PMNN.
    """

    name: str
    seeds: int
    eval_seeds: int
    trained_tilts: tuple[float, ...]
    unseen_tilts: tuple[float, ...]
    finetune_tilts: tuple[float, ...]
    episodic_tilts: tuple[float, ...]
    curve_points: int
    curve_tilts: tuple[float, ...]
    curve_seeds: int
    demo_demos_per_setting: int = 15
    demo_pmnn_steps: int = 4000
    speed_steps: int = 2048
    budgets_of: str | None = None

    @property
    def base(self) -> str:
        """The preset name the budgets, hyperparameters and demo PMNN are keyed by."""
        return self.budgets_of or self.name

    def __post_init__(self) -> None:
        for name in ("seeds", "eval_seeds", "curve_seeds"):
            check_int(f"Preset.{name}", getattr(self, name), 1)
        if self.curve_seeds > self.eval_seeds:
            raise fail("Preset.curve_seeds", self.curve_seeds,
                       f"at most eval_seeds={self.eval_seeds} (a prefix of its env seeds)")

    @property
    def budgets(self) -> dict[str, int]:
        """Env episodes per run, by method (the registered rows that give this preset one;
        the others run their ``n_timesteps``)."""
        return {m.name: m.budgets[self.base] for m in METHODS.values()
                if self.base in m.budgets}

    @property
    def overrides(self) -> dict[str, dict[str, Any]]:
        """Per method, this preset's hyperparameters, merged over the method's own."""
        return {m.name: copy.deepcopy(dict(m.preset_hyperparams[self.base]))
                for m in METHODS.values() if self.base in m.preset_hyperparams}


TRAINED = (2.5, 5.0, 7.5, 10.0)
UNSEEN = (1.25, 6.25, 8.75, 12.0, -5.0)
#: The validation tilts of the fine-tuners' settings [deg] (issue 33): never scored.
VALIDATION = (11.0, -4.0)

PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke", seeds=1, eval_seeds=1, trained_tilts=(5.0,), unseen_tilts=(12.0,),
        finetune_tilts=(12.0,), episodic_tilts=(12.0,),
        curve_points=1, curve_tilts=(12.0,), curve_seeds=1,
        demo_demos_per_setting=1, demo_pmnn_steps=200, speed_steps=256),
    # Issue 22's budgets (baselines.registry: 100 episodes per fine-tuner and per
    # CMA-ES/PI-BB run, 300 per from-scratch run), 3 seeds, fine-tuning at 12 and -5 deg.
    # The evaluation: 10 env seeds per (method, seed, tilt), and every curve point on the
    # same 10, so that a 0.3 deg change shows outside the CIs (issue 22, item 2). Run it on
    # a quiet machine; do not shrink it when the machine is busy.
    "standard": Preset(
        name="standard", seeds=3, eval_seeds=10, trained_tilts=TRAINED, unseen_tilts=UNSEEN,
        finetune_tilts=(12.0, -5.0), episodic_tilts=(10.0, 12.0),
        curve_points=5, curve_tilts=(6.25, 12.0), curve_seeds=10,
        speed_steps=2048),
    # Issue 33: the tilts every fine-tuner's settings are chosen on (11 and -4 deg), one
    # degree inside the test's 12 and -5, with the standard preset's seeds, evaluation,
    # budgets, per-preset knobs and demo PMNN. The test tilts are never run by it.
    "validation": Preset(
        name="validation", seeds=3, eval_seeds=10, trained_tilts=TRAINED,
        unseen_tilts=VALIDATION, finetune_tilts=VALIDATION, episodic_tilts=VALIDATION,
        curve_points=5, curve_tilts=VALIDATION, curve_seeds=10, speed_steps=0,
        budgets_of="standard"),
    "full": Preset(
        name="full", seeds=10, eval_seeds=10, trained_tilts=TRAINED, unseen_tilts=UNSEEN,
        finetune_tilts=(12.0, -5.0), episodic_tilts=TRAINED + UNSEEN,
        curve_points=10, curve_tilts=UNSEEN, curve_seeds=10, speed_steps=8192),
}


def get_preset(name: str) -> Preset:
    """The preset ``name``.

    Raises
    ------
    ValueError
        If there is no such preset.
    """
    if name not in PRESETS:
        raise ValueError(f"preset={name!r} is not a preset; allowed: {tuple(PRESETS)}")
    return PRESETS[name]


def merge(entry: dict[str, Any], override: dict[str, Any] | None) -> dict[str, Any]:
    """``entry`` with ``override`` applied (``method`` and ``policy_kwargs`` merged key-wise)."""
    out = copy.deepcopy(entry)
    for k, v in (override or {}).items():
        if k in ("method", "policy_kwargs") and isinstance(v, dict):
            out.setdefault(k, {}).update(copy.deepcopy(v))
        else:
            out[k] = copy.deepcopy(v)
    return out
