"""Hyperparameters (one RL-Zoo-format YAML file) and the benchmark presets.

``hyperparams.yml`` has one top-level key per method with RL Zoo's fields: ``env_id``,
``n_timesteps`` (the default budget), ``policy``, ``policy_kwargs`` and the algorithm's
constructor kwargs; method-specific knobs that are not SB3 kwargs sit under ``method``.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from asm_envs._checks import fail

__all__ = ["DEFAULT_HYPERPARAMS", "PRESETS", "Preset", "check_sac_kwargs", "get_preset",
           "load_hyperparams"]

DEFAULT_HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams.yml"
#: Keys of a method's entry that are not SB3 constructor kwargs.
META_KEYS = ("env_id", "n_timesteps", "policy", "method")


def load_hyperparams(method: str, path: str | os.PathLike | None = None) -> dict[str, Any]:
    """The entry of ``method`` in the hyperparameter file.

    Parameters
    ----------
    method : str
        Method name (a key of the file).
    path : path-like, optional
        The YAML file; default :data:`DEFAULT_HYPERPARAMS`.

    Returns
    -------
    dict
        A deep copy with ``method`` (dict, possibly empty) and ``policy_kwargs`` (dict)
        always present.

    Raises
    ------
    ValueError
        If the file is missing or malformed, or has no entry for ``method``.
    """
    p = Path(path) if path is not None else DEFAULT_HYPERPARAMS
    if not p.is_file():
        raise ValueError(f"hyperparams={str(p)!r}: no such file")
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{p}: expected a mapping of method -> hyperparameters")
    if method not in doc:
        raise ValueError(f"method={method!r} has no entry in {p}; allowed: {sorted(doc)}")
    entry = copy.deepcopy(doc[method])
    if not isinstance(entry, dict) or "env_id" not in entry or "n_timesteps" not in entry:
        raise ValueError(f"{p}: entry {method!r} needs at least env_id and n_timesteps")
    entry.setdefault("method", {})
    entry.setdefault("policy_kwargs", {})
    return entry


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

    Attributes
    ----------
    name : str
    seeds : int
        Training seeds per method (the runs of the rliable statistics).
    eval_seeds : int
        Evaluation episodes per run and tilt (episode seeds ``1000 * seed + k``).
    trained_tilts, unseen_tilts : tuple of float
        Evaluation tilts [deg] inside and outside the training range.
    finetune_tilts : tuple of float
        Novel tilts of the fine-tuning methods [deg].
    episodic_tilts : tuple of float
        Tilts at which the per-tilt methods (CMA-ES, PI-BB) are run [deg].
    budgets : dict of str to int
        Env episodes per run (per tilt for the per-tilt methods).
    curve_points : int
        Evaluations along each learning curve (plus the start for the fine-tuners).
    curve_tilts : tuple of float
        Tilts of the from-scratch learning curves [deg] (the per-tilt and fine-tuning
        methods use their own tilt).
    curve_seeds : int
        Evaluation episodes per curve point and tilt.
    overrides : dict of str to dict
        Per method, hyperparameters replacing the YAML's (e.g. a smaller ``n_steps``).
    demo_demos_per_setting : int
        Demos per setting when the demo dataset has to be collected.
    demo_pmnn_steps : int
        RMSProp steps when the demo PMNN has to be trained.
    speed_steps : int
        Training steps of each side of the speed probe (0 skips it).
    """

    name: str
    seeds: int
    eval_seeds: int
    trained_tilts: tuple[float, ...]
    unseen_tilts: tuple[float, ...]
    finetune_tilts: tuple[float, ...]
    episodic_tilts: tuple[float, ...]
    budgets: dict[str, int]
    curve_points: int
    curve_tilts: tuple[float, ...]
    curve_seeds: int
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    demo_demos_per_setting: int = 15
    demo_pmnn_steps: int = 4000
    speed_steps: int = 2048


TRAINED = (2.5, 5.0, 7.5, 10.0)
UNSEEN = (1.25, 6.25, 8.75, 12.0, -5.0)

PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke", seeds=1, eval_seeds=1, trained_tilts=(5.0,), unseen_tilts=(12.0,),
        finetune_tilts=(12.0,), episodic_tilts=(12.0,),
        budgets={"ppo": 1, "sac": 1, "ppo_prim3": 1, "sac_prim3": 1, "cmaes": 2, "pi2": 2,
                 "pmnn": 0, "ppo_pmnn": 1, "residual_sac": 1, "pi2_retrain": 4},
        curve_points=1, curve_tilts=(12.0,), curve_seeds=1,
        # SAC: a few gradient steps at the end of its one episode (not one per step)
        overrides={"sac": {"learning_starts": 900}, "sac_prim3": {"learning_starts": 300},
                   "ppo": {"n_epochs": 1}, "ppo_prim3": {"n_steps": 356, "n_epochs": 1},
                   "cmaes": {"method": {"popsize": 2}},
                   "pi2": {"method": {"samples": 2}},
                   "ppo_pmnn": {"method": {"critic_warmup_rollouts": 0}},
                   "residual_sac": {"learning_starts": 900,
                                    "method": {"prefill_episodes": 1}},
                   "pi2_retrain": {"method": {"iterations": 1, "samples": 2,
                                              "improved_rollouts": 1, "retrain_steps": 20}}},
        demo_demos_per_setting=1, demo_pmnn_steps=200, speed_steps=256),
    # Sized for a shared 2-core machine: while it was measured the machine ran at load ~10
    # and each of our single-threaded processes got 10-20 % of a core. So every budget is
    # far below the issue's: the fine-tuners (at 12 and -5 deg) get 24
    # (PPO), 4 + 2 prefill (residual SAC, one gradient step per env step) and 41
    # (pi2_retrain: one iteration of the YAML's, the authors', 38 samples) episodes
    # instead of ~100; the from-scratch budgets are tokens (the table says "> budget").
    # `full` has the budgets and both novel tilts.
    "standard": Preset(
        name="standard", seeds=3, eval_seeds=1, trained_tilts=TRAINED, unseen_tilts=UNSEEN,
        finetune_tilts=(12.0, -5.0), episodic_tilts=(10.0, 12.0),
        budgets={"ppo": 10, "sac": 3, "ppo_prim3": 15, "sac_prim3": 6, "cmaes": 8,
                 "pi2": 8, "pmnn": 0, "ppo_pmnn": 24, "residual_sac": 4,
                 "pi2_retrain": 41},
        curve_points=5, curve_tilts=(6.25, 12.0), curve_seeds=1,
        speed_steps=2048),
    "full": Preset(
        name="full", seeds=10, eval_seeds=3, trained_tilts=TRAINED, unseen_tilts=UNSEEN,
        finetune_tilts=(12.0, -5.0), episodic_tilts=TRAINED + UNSEEN,
        budgets={"ppo": 200, "sac": 50, "ppo_prim3": 300, "sac_prim3": 80, "cmaes": 200,
                 "pi2": 200, "pmnn": 0, "ppo_pmnn": 100, "residual_sac": 100,
                 "pi2_retrain": 300},
        curve_points=10, curve_tilts=UNSEEN, curve_seeds=2, speed_steps=8192),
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
