"""The methods of :mod:`baselines`: one :class:`Method` row each, all a method needs.

=============  ==========  ====================================================  =========
name           kind        what                                                  module
=============  ==========  ====================================================  =========
ppo            scratch     SB3 PPO on TiltBoardScraping-v2, tilt ~ U(2.5, 10)    scratch
sac            scratch     SB3 SAC, same                                          scratch
ppo_prim3      scratch     SB3 PPO on TiltBoardScrapingPrim3-v2                   scratch
sac_prim3      scratch     SB3 SAC on TiltBoardScrapingPrim3-v2                   scratch
cmaes          per_tilt    CMA-ES on the 50 kernel weights (Episodic-v0)          episodic
pi2            per_tilt    PI-BB on the 50 kernel weights (Episodic-v0)           episodic
pmnn           reference   the demo PMNN, 0 env episodes                          pmnn
ppo_pmnn       finetune    PPO with the PMNN as the actor's mean                  ppo_pmnn
residual_sac   finetune    SAC residual on the PMNN                               residual_sac
pi2_retrain    finetune    PI2 on the open-loop-equivalent DMP + PMNN retraining  retrain_loop
=============  ==========  ====================================================  =========

A row holds how the method trains (its module's ``train(ctx)``, named as a string so that
listing the methods imports neither SB3 nor torch), its hyperparameters in RL Zoo's fields
and its env-episode budget in each benchmark preset. Adding a method is its module and one
row: a line in :data:`_BUILTIN` here, or ``register_method(Method(...))`` from the code
that defines it (``docs/architecture.md``, "How to add..."). ``baselines/hyperparams.yml``
(or ``--hyperparams FILE``) may override any row's hyperparameters
(:func:`baselines.config.load_hyperparams`).

Nothing in the hyperparameters was tuned on an RL outcome: the SB3 entries are SB3's and
RL Zoo's usual defaults for small continuous-control tasks, scaled to our horizon.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from asm_envs._checks import check_choice, fail

from .common import RunContext, TrainOutput

__all__ = ["KINDS", "METHODS", "Method", "get_method", "register_method", "resolve"]

KINDS = ("scratch", "per_tilt", "reference", "finetune")

TrainFn = Callable[[RunContext], TrainOutput]


@dataclass(frozen=True)
class Method:
    """One method: how it trains, its hyperparameters and its budgets.

    Attributes
    ----------
    name : str
    kind : {"scratch", "per_tilt", "reference", "finetune"}
        ``scratch``: trained on the training range, evaluated on trained and unseen tilts;
        ``per_tilt``: one run per tilt; ``reference``: no training; ``finetune``: one run
        per novel tilt, from the demo PMNN.
    description : str
    entry_point : str or callable
        ``train(ctx: RunContext) -> TrainOutput``, or its ``"module:function"`` path,
        imported when the method first trains.
    hyperparams : mapping
        RL Zoo's fields: ``env_id`` (the env it trains on), ``n_timesteps`` (the budget
        when no preset gives one: timesteps for SB3, episodes for the episodic methods),
        ``policy``, ``policy_kwargs`` and the algorithm's constructor kwargs; knobs that
        are not SB3 kwargs go under ``method`` (read by the method's module). Never
        mutated (:func:`baselines.config.load_hyperparams` returns a copy).
    budgets : mapping of str to int
        Env episodes per run (per tilt for the per-tilt methods), by preset name; a
        preset it does not list runs ``n_timesteps``.
    preset_hyperparams : mapping of str to mapping
        Per preset name, hyperparameters merged over the others (e.g. a smaller
        population in ``smoke``).
    needs_pmnn : bool
        Needs the demo PMNN bundle.
    needs_dataset : bool
        Needs the demo dataset.
    factories : mapping of str to str
        The policy factories its runs return that a run record (``run.json``,
        :func:`baselines.runner.save_run`) must know, by the kind the record stores:
        ``"module:Class"`` paths. The shared ones (SB3's, the PMNN bundle's) need none.
    """

    name: str
    kind: str
    description: str
    entry_point: str | TrainFn
    hyperparams: Mapping[str, Any] = field(default_factory=dict)
    budgets: Mapping[str, int] = field(default_factory=dict)
    preset_hyperparams: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    needs_pmnn: bool = False
    needs_dataset: bool = False
    factories: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_choice(f"{self.name}.kind", self.kind, KINDS)
        missing = [k for k in ("env_id", "n_timesteps") if k not in self.hyperparams]
        if missing:
            raise fail(f"{self.name}.hyperparams", sorted(self.hyperparams),
                       "RL Zoo fields with at least env_id and n_timesteps",
                       problem=f"lacks {', '.join(missing)}")
        if not callable(self.entry_point) and ":" not in str(self.entry_point):
            raise fail(f"{self.name}.entry_point", self.entry_point,
                       "a callable or 'module:function'")
        if any(":" not in str(path) for path in self.factories.values()):
            raise fail(f"{self.name}.factories", dict(self.factories),
                       "a mapping of kind -> 'module:Class'")
        for preset, n in self.budgets.items():
            if isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise fail(f"{self.name}.budgets[{preset!r}]", n, "an integer >= 0")

    def trainer(self) -> TrainFn:
        """The ``train(ctx)`` function (its module imported on first use)."""
        if callable(self.entry_point):
            return self.entry_point
        fn: TrainFn = resolve(self.entry_point)
        return fn

    def train(self, ctx: RunContext) -> TrainOutput:
        """Train one run: :meth:`trainer` applied to ``ctx``."""
        return self.trainer()(ctx)


def resolve(path: str) -> Any:
    """The object a ``"module:name"`` path names (the module imported)."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


_METHODS: dict[str, Method] = {}
METHODS: Mapping[str, Method] = MappingProxyType(_METHODS)
"""Every registered method, in table order; a read-only live view."""


def register_method(method: Method) -> Method:
    """Register ``method`` under its name: the one line that adds a method.

    Returns
    -------
    Method
        ``method``, registered.

    Raises
    ------
    ConfigError
        If another row already has the name.
    """
    if _METHODS.get(method.name, method) != method:
        raise fail("Method.name", method.name, "a name no other row uses",
                   problem="is already registered")
    _METHODS[method.name] = method
    return method


def get_method(name: str) -> Method:
    """The method ``name``.

    Raises
    ------
    ValueError
        If there is no such method.
    """
    if name not in _METHODS:
        raise ValueError(f"method={name!r} is not a method; allowed: {tuple(_METHODS)}")
    return _METHODS[name]


# --------------------------------------------------------------------- the built-ins
_MAIN = "asm_envs/TiltBoardScraping-v2"
_PRIM3 = "asm_envs/TiltBoardScrapingPrim3-v2"
_EPISODIC = "asm_envs/TiltBoardScrapingEpisodic-v2"
_KERNEL = {"kernel_weights": "baselines.episodic:KernelWeightsFactory"}


def _ppo_hp(env_id: str, n_timesteps: int, n_steps: int) -> dict[str, Any]:
    return {"env_id": env_id, "n_timesteps": n_timesteps, "policy": "MlpPolicy",
            "n_steps": n_steps, "batch_size": 64, "n_epochs": 10, "gamma": 0.99,
            "gae_lambda": 0.95, "learning_rate": 3.0e-4, "clip_range": 0.2, "ent_coef": 0.0,
            "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0}}


def _sac_hp(env_id: str, n_timesteps: int, *, learning_rate: float = 3.0e-4,
            learning_starts: int = 200) -> dict[str, Any]:
    return {"env_id": env_id, "n_timesteps": n_timesteps, "policy": "MlpPolicy",
            "learning_rate": learning_rate, "buffer_size": 100000,
            "learning_starts": learning_starts, "batch_size": 128, "train_freq": 1,
            "gradient_steps": 1, "gamma": 0.99, "tau": 0.005,
            "policy_kwargs": {"net_arch": [64, 64]}}


# Budgets: `smoke` runs every method for one tiny iteration (one episode or one PPO/SAC
# update, two CMA-ES/PI-BB generations, one PI2 + retraining iteration of 6 episodes);
# `standard` has issue 22's budgets: 100 env episodes per fine-tuner per (seed, tilt)
# (pi2_retrain: one iteration of 94, its settings chosen on validation tilts), CMA-ES and PI-BB
# at the same 100, and 300 for each from-scratch method (reported as "> budget" if it
# never reaches the PMNN's misalignment); `full` runs the authors' whole loop (810) and
# more seeds. The smoke hyperparameters shrink what one iteration is; SAC: a few gradient
# steps at the end of its one episode (not one per step).
_BUILTIN = (
    Method("ppo", "scratch", "SB3 PPO from scratch, TiltBoardScraping-v2",
           "baselines.scratch:train_ppo", _ppo_hp(_MAIN, 200000, 1024),
           budgets={"smoke": 1, "standard": 300, "full": 300},
           preset_hyperparams={"smoke": {"n_epochs": 1}}),
    Method("sac", "scratch", "SB3 SAC from scratch, TiltBoardScraping-v2",
           "baselines.scratch:train_sac", _sac_hp(_MAIN, 50000),
           budgets={"smoke": 1, "standard": 300, "full": 300},
           preset_hyperparams={"smoke": {"learning_starts": 900}}),
    Method("ppo_prim3", "scratch", "SB3 PPO from scratch, TiltBoardScrapingPrim3-v2",
           "baselines.scratch:train_ppo", _ppo_hp(_PRIM3, 100000, 512),
           budgets={"smoke": 1, "standard": 300, "full": 300},
           preset_hyperparams={"smoke": {"n_steps": 356, "n_epochs": 1}}),
    Method("sac_prim3", "scratch", "SB3 SAC from scratch, TiltBoardScrapingPrim3-v2",
           "baselines.scratch:train_sac", _sac_hp(_PRIM3, 30000),
           budgets={"smoke": 1, "standard": 300, "full": 300},
           preset_hyperparams={"smoke": {"learning_starts": 300}}),
    Method("cmaes", "per_tilt", "CMA-ES on the kernel weights, per tilt (Episodic-v0)",
           "baselines.episodic:train_cmaes",
           {"env_id": _EPISODIC,
            "n_timesteps": 200,  # env episodes (one step = one episode) per tilt
            "method": {"sigma0": 0.2,  # initial step size [action units]
                       "popsize": 8}},
           budgets={"smoke": 2, "standard": 100, "full": 200},
           preset_hyperparams={"smoke": {"method": {"popsize": 2}}}, factories=_KERNEL),
    Method("pi2", "per_tilt", "PI-BB on the kernel weights, per tilt (Episodic-v0)",
           "baselines.episodic:train_pi2_bb",
           {"env_id": _EPISODIC,
            "n_timesteps": 200,  # env episodes per tilt
            "method": {"samples": 8,  # rollouts per update
                       "sigma": 0.2,  # exploration std [action units]
                       "sigma_decay": 0.9,  # per update
                       "kl_bound": 1.0}},  # relative-entropy bound of the temperature [nats]
           budgets={"smoke": 2, "standard": 100, "full": 200},
           preset_hyperparams={"smoke": {"method": {"samples": 2}}}, factories=_KERNEL),
    Method("pmnn", "reference", "PMNN-100 from demos (0 env episodes)",
           "baselines.pmnn:train_reference",
           {"env_id": _MAIN,
            "n_timesteps": 0},  # the demo-trained reference: no env episodes
           budgets={"smoke": 0, "standard": 0, "full": 0}, needs_pmnn=True),
    Method("ppo_pmnn", "finetune", "PPO fine-tuning of the PMNN (SB3 actor)",
           "baselines.ppo_pmnn:train_ppo_pmnn",
           {"env_id": _MAIN, "n_timesteps": 100000, "policy": "PMNNActorCriticPolicy",
            "n_steps": 985,  # one episode per rollout
            "batch_size": 197, "n_epochs": 5, "gamma": 0.99, "gae_lambda": 0.95,
            "learning_rate": 1.0e-4, "clip_range": 0.1, "target_kl": 0.01, "ent_coef": 0.0,
            "policy_kwargs": {"critic_arch": [64, 64], "log_std_init": -3.0},
            # rollouts with the actor frozen (the critic learns first): 10, chosen on the
            # validation tilts by `asm-envs rl select` (issue 33;
            # docs/records/rl_selection/ppo_pmnn/; it was 2), the best mean cut of its
            # grid, though no candidate kept every seed within +10 % of its start
            "method": {"critic_warmup_rollouts": 10}},
           budgets={"smoke": 1, "standard": 100, "full": 100},
           preset_hyperparams={"smoke": {"method": {"critic_warmup_rollouts": 0}}},
           needs_pmnn=True),
    Method("residual_sac", "finetune", "residual SAC on the PMNN",
           "baselines.residual_sac:train_residual_sac",
           # no log_std_init in policy_kwargs: SB3's SAC uses it only with gSDE
           {**_sac_hp(_MAIN, 50000, learning_rate=1.0e-4, learning_starts=0),
            "method": {"alpha": 0.2,  # residual scale [action units per unit residual]
                       # log std of the combined action's initial noise [log action
                       # units]: ppo_pmnn's log_std_init, so both start as quiet
                       "action_log_std_init": -3.0,
                       # PMNN rollouts put in the replay buffer before training
                       "prefill_episodes": 2}},
           # the budget includes the prefill episodes (smoke: 1 prefill + 1 trained)
           budgets={"smoke": 2, "standard": 100, "full": 100},
           preset_hyperparams={"smoke": {"learning_starts": 900,
                                         "method": {"prefill_episodes": 1}}},
           needs_pmnn=True,
           factories={"residual_sac": "baselines.residual_sac:ResidualFactory"}),
    Method("pi2_retrain", "finetune", "PI2 + PMNN retraining loop (arXiv 2007.00450)",
           "baselines.retrain_loop:train_pi2_retrain",
           {"env_id": _MAIN,
            "n_timesteps": 810,  # env episodes in all: 2 stages x 5 iterations x 81
            # baselines.retrain_loop.LoopConfig: "preset" names the base, any other key
            # replaces one of its fields. "authors" has the authors' counts (8
            # closed-loop, 3 open-loop, 38 PI2, 8 improved and 8 retrained rollouts per
            # iteration, primitive 2 then 3, 5 iterations each, retrained from the
            # initial PMNN); "authors_more_improved" retrains on 24 improved rollouts
            # instead of 8 (81 per iteration), chosen on issue 22's first measurement
            # (retrain_loop's presets). At -v1, asm-envs distillation finds the
            # new-setting weighting keeps more; not switched, as that study ran at the
            # benchmark's own tilt (docs/baselines.md)
            "method": {"preset": "authors_more_improved"}},
           budgets={"smoke": 6, "standard": 100, "full": 810},
           # `standard`'s 100 episodes: retrain_loop.VALIDATED_100, chosen on the
           # validation tilts (11 and -4 deg) by `asm-envs rl select` (issue 33;
           # docs/records/rl_selection/pi2_retrain/): one iteration on primitives 2 and 3
           # together (the benchmark scores primitive 3), 8 PI2 updates of 8 samples with
           # PoWER's reuse of the 8 best earlier ones, sigma 0.2, 94 episodes. `full`
           # keeps the authors' loop, primitive 2 then 3.
           preset_hyperparams={"smoke": {"method": {"preset": "smoke"}},
                               "standard": {"method": {"preset": "validated_100"}}},
           needs_pmnn=True, needs_dataset=True),
)
for _method in _BUILTIN:
    register_method(_method)
