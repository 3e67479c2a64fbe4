"""The authors' PI2 + retraining loop (Sutanto et al., arXiv 2007.00450), at one novel tilt.

The loop improves the primitives of :attr:`LoopConfig.stages` one stage after the other
(the authors: primitive 2, then primitive 3), :attr:`LoopConfig.iterations` iterations
each. One iteration, with the authors' counts (:data:`AUTHORS`, the defaults of
:class:`LoopConfig`; 65 rollouts in all, :attr:`LoopConfig.rollouts_per_iteration`):

1. **closed loop** (``closed_loop_rollouts``, 8): the current PMNN at the tilt;
2. **open-loop equivalent**: least-squares phase-kernel weights ``w`` (25 per coupled
   primitive, the episodic env's parametrisation) of the roll coupling those rollouts
   applied, and ``open_loop_rollouts`` (3) rollouts of it, to check that it behaves like
   the closed loop;
3. **PI2** (``samples``, 38, per update): the stage's weights perturbed with
   ``N(0, Sigma)``, per-time-step PI2 with the relative-entropy temperature and the cost
   of a step the squared roll misalignment in the stage's primitives
   (:func:`baselines.pi2.pi2_time_update_cov`); ``Sigma`` starts at ``sigma^2 I`` in
   each stage and is adapted from iteration to iteration. A sample's episode stops when
   the stage's last primitive ends (``truncate_samples``; the authors ran a sample only
   up to the primitive it improves);
4. **improved** (``improved_rollouts``, 8): rollouts of the improved coupling term;
5. **retraining**: each stage primitive's PMNN is retrained, from the *initial* (demo)
   PMNN's weights and normaliser (``retrain_from="initial"``;
   :func:`~baselines.pmnn.warm_start_copy`, then ``fit(..., warm_start=True)``), on its
   demos plus the improved rollouts' ``(dS, p, u, C)``;
6. **retrained** (``retrained_rollouts``, 8): closed-loop rollouts of the retrained PMNN.

Each iteration's record (``TrainOutput.extra["history"]``, hence the run's JSON) puts
the misalignment of every group side by side: the closed loop it started from, the
open-loop equivalent, the improved open loop and the retrained PMNN's closed loop, per
rollout and on average, with the retraining's data counts and stopping step, and
``kept``: per stage primitive, ``(closed loop - retrained) / (closed loop - improved)``,
the share of PI2's gain that survived the distillation (1: all of it, <= 0: none).
:func:`distillation_table` prints it.

The distillation knobs (issue 22, item 1): how many improved rollouts enter the
retraining set (``improved_rollouts``, and ``accumulate`` to keep a stage's earlier
iterations' rollouts), their share of the training rows (``new_share``, reached by
repeating them), and whether early stopping watches the new setting only
(``early_stop_on="new"``) or the demos and the new setting pooled (``"mixed"``).

The method's row (``baselines.registry``) runs :data:`AUTHORS_MORE_IMPROVED`, the
authors' loop with 24 improved rollouts: in issue 22's first measurement it kept the most
of PI2's gain (none kept all of it). ``asm-envs distillation`` measures the options
again (``baselines.distillation_study``); at ``-v1`` it finds the new-setting
weighting (``new_share=0.5``) keeps more in primitive 3 (docs/baselines.md). The
standard benchmark's 100 episodes run :data:`VALIDATED_100`, chosen on the validation
tilts (``asm-envs rl select``, issue 33): several PI2 updates of few samples
(``updates``), each also weighing the best earlier samples (``reuse_samples``), distilled
once at the end.

Every iteration's PMNN is saved as a ``CouplingPolicy`` bundle (``OUT/iter{k}/bundle``)
and evaluated on the run's curve seeds (a learning-curve point).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from asm_envs._checks import check_choice, check_finite, check_int, fail
from asm_envs.constants import ROLL_AXIS
from asm_envs.envs.task import ScrapingTask, task_of
from feedback_models.closed_loop import bundle_factory
from feedback_models.data import SupervisedSet
from feedback_models.policy import CouplingPolicy
from feedback_models.training import TrainingConfig

from .common import (
    RunContext,
    TrainOutput,
    curve_point,
    load_checkpoint,
    make_logger,
    make_step_env,
    save_checkpoint,
)
from .episodic import KernelWeightsPolicy
from .pi2 import pi2_time_update_cov
from .pmnn import load_pmnns, warm_start_copy

__all__ = ["AUTHORS", "AUTHORS_MORE_IMPROVED", "COSTS", "LOOP_PRESETS", "SMOKE",
           "VALIDATED_100", "LoopConfig",
           "best_samples", "distillation_table", "fit_kernel_weights", "floor_covariance",
           "kept_share", "new_setting_repeat", "record_rollout", "retrain_pmnn", "rollout_summary",
           "step_costs", "train_pi2_retrain"]

#: Per-step PI2 costs: the squared roll misalignment [deg^2] (the authors' cost: the
#: squared rotation error), or minus the env's reward.
COSTS = ("squared_roll_error", "reward")
#: Where a retraining starts: the demo PMNN (the authors), or the current iteration's.
RETRAIN_FROM = ("initial", "current")
#: Which validation rows early stopping watches.
EARLY_STOP_ON = ("mixed", "new")


@dataclass(frozen=True)
class LoopConfig:
    """The counts and knobs of the PI2 + retraining loop; the defaults are the authors'.

    Read from a run's ``hp["method"]`` by :meth:`from_knobs`.

    Attributes
    ----------
    closed_loop_rollouts : int
        Closed-loop rollouts of the current PMNN per iteration, >= 1; the open-loop
        equivalent is fitted to all of them (authors: 8).
    open_loop_rollouts : int
        Rollouts of the open-loop equivalent before PI2, >= 0 (authors: 3).
    samples : int
        PI2 samples per update, >= 2 (authors: 38).
    updates : int
        PI2 updates per iteration, >= 1 (authors: 1).
    reuse_samples : int
        Earlier samples each PI2 update weighs beside its own, >= 0 (authors: 0): the
        ``reuse_samples`` lowest-cost samples of the stage so far (earlier updates and
        iterations), their perturbations taken about the current mean. This is PoWER's
        importance sampling by the best rollouts (Kober & Peters, "Policy search for motor
        primitives in robotics", NIPS 2008 / Mach. Learn. 2011, sec. 3.3), which lets an
        update with few new rollouts stand on more.
    improved_rollouts : int
        Rollouts of the improved coupling term, >= 1: the retraining set (authors: 8).
    retrained_rollouts : int
        Closed-loop rollouts of the retrained PMNN, >= 0 (authors: 8).
    reuse_closed_loop : bool
        Take the previous iteration's retrained rollouts as this iteration's closed-loop
        rollouts (same PMNN) instead of running new ones. The authors' code does this
        (65 rollouts in the first iteration, 57 after); False runs all 65 each time.
    stages : tuple of tuple of int
        The primitives improved together, stage after stage (authors: ``((2,), (3,))``).
    iterations : int
        Iterations per stage, >= 1 (authors: 5). The run stops earlier when the episode
        budget would be exceeded (after at least one iteration).
    cost : {"squared_roll_error", "reward"}
        Per-step PI2 cost in the stage's primitives (:data:`COSTS`).
    sigma : float
        Initial exploration std of the kernel weights [action units], > 0.
    kl_bound : float
        Relative-entropy bound of the temperature [nats], > 0 (authors: 1).
    adapt_covariance : bool
        Adapt the exploration covariance (authors: yes); False keeps ``sigma^2 I``.
    cov_damping : float
        Damping ``c`` >= 0 of the covariance adaptation (authors: 2;
        :func:`~baselines.pi2.pi2_time_update_cov`).
    min_sigma : float
        Floor of the adapted exploration std [action units], > 0: the covariance's
        eigenvalues are kept at ``min_sigma^2`` or above (with few samples the weights can
        fall on one sample, and the adapted covariance would vanish).
    projection : bool
        Project per-step updates on the kernels (Theodorou et al.); the authors' PI2
        does not.
    truncate_samples : bool
        End a PI2 sample's episode when the stage's last primitive ends.
    retrain_from : {"initial", "current"}
        Start each retraining from the demo PMNN (authors) or from the current one.
    accumulate : bool
        Retrain on every improved rollout of the stage so far, not only this iteration's
        (the authors: this iteration's).
    retrain_steps : int
        RMSProp steps of a retraining, >= 1.
    retrain_lr : float
        RMSProp learning rate, > 0.
    retrain_patience : int
        Early stopping after this many evaluations without a better validation NMSE.
    retrain_evals : int
        Evaluations over the retraining (every ``retrain_steps // retrain_evals`` steps).
    val_fraction : float
        Fraction of the demo rows and of the new rows held out for validation, in (0, 1).
    new_share : float or None
        Share of the training rows that are the new setting's, in (0, 1), reached by
        repeating those rows a whole number of times (at least once); None: each row
        once (the authors).
    early_stop_on : {"mixed", "new"}
        Early stopping on the held-out demo and new rows pooled, or on the new rows only.
    ridge : float
        Tikhonov term of the open-loop-equivalent fit, >= 0.
    """

    closed_loop_rollouts: int = 8
    open_loop_rollouts: int = 3
    samples: int = 38
    updates: int = 1
    reuse_samples: int = 0
    improved_rollouts: int = 8
    retrained_rollouts: int = 8
    reuse_closed_loop: bool = False
    stages: tuple[tuple[int, ...], ...] = ((2,), (3,))
    iterations: int = 5
    cost: str = "squared_roll_error"
    sigma: float = 0.1
    kl_bound: float = 1.0
    adapt_covariance: bool = True
    cov_damping: float = 2.0
    min_sigma: float = 1.0e-3
    projection: bool = False
    truncate_samples: bool = True
    retrain_from: str = "initial"
    accumulate: bool = False
    retrain_steps: int = 500
    retrain_lr: float = 1.0e-3
    retrain_patience: int = 10
    retrain_evals: int = 10
    val_fraction: float = 0.15
    new_share: float | None = None
    early_stop_on: str = "mixed"
    ridge: float = 1.0e-6

    def __post_init__(self) -> None:
        for name, low in (("closed_loop_rollouts", 1), ("open_loop_rollouts", 0),
                          ("samples", 2), ("updates", 1), ("reuse_samples", 0),
                          ("improved_rollouts", 1),
                          ("retrained_rollouts", 0), ("iterations", 1),
                          ("retrain_steps", 1), ("retrain_patience", 1),
                          ("retrain_evals", 1)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), low))
        for name in ("reuse_closed_loop", "adapt_covariance", "projection",
                     "truncate_samples", "accumulate"):
            if not isinstance(getattr(self, name), bool):
                raise fail(name, getattr(self, name), "True, False")
        stages = self.stages
        if not isinstance(stages, (list, tuple)) or not stages or not all(
                isinstance(s, (list, tuple)) and s and
                all(not isinstance(p, bool) and p in (2, 3) for p in s) and
                len(set(s)) == len(s) for s in stages):
            raise fail("stages", stages, "a non-empty sequence of non-empty sequences of "
                                         "distinct coupled primitives (2, 3)")
        object.__setattr__(self, "stages", tuple(tuple(int(p) for p in s) for s in stages))
        check_choice("cost", self.cost, COSTS)
        check_choice("retrain_from", self.retrain_from, RETRAIN_FROM)
        check_choice("early_stop_on", self.early_stop_on, EARLY_STOP_ON)
        # (name, low, high, low end open, high end open)
        for name, lo, hi, lo_open, hi_open in (
                ("sigma", 0.0, math.inf, True, False),
                ("kl_bound", 0.0, math.inf, True, False),
                ("cov_damping", 0.0, math.inf, False, False),
                ("min_sigma", 0.0, math.inf, True, False),
                ("retrain_lr", 0.0, math.inf, True, False),
                ("val_fraction", 0.0, 1.0, True, True),
                ("ridge", 0.0, math.inf, False, False)):
            object.__setattr__(self, name, check_finite(
                name, getattr(self, name), low=lo, high=hi, low_open=lo_open,
                high_open=hi_open))
        if self.new_share is not None:
            object.__setattr__(self, "new_share", check_finite(
                "new_share", self.new_share, low=0.0, high=1.0, low_open=True,
                high_open=True))

    @property
    def rollouts_per_iteration(self) -> int:
        """Env episodes of one iteration that runs its own closed loop (authors: 65)."""
        return (self.closed_loop_rollouts + self.open_loop_rollouts
                + self.samples * self.updates + self.improved_rollouts
                + self.retrained_rollouts)

    def iteration_rollouts(self, *, reused: bool) -> dict[str, int]:
        """The episodes of one iteration by group (``reused``: its closed loop is the
        previous iteration's retrained rollouts, 0 new episodes)."""
        return {"closed_loop": 0 if reused else self.closed_loop_rollouts,
                "open_loop": self.open_loop_rollouts,
                "samples": self.samples * self.updates,
                "improved": self.improved_rollouts,
                "retrained": self.retrained_rollouts}

    def schedule(self) -> list[tuple[int, int]]:
        """``(stage index, iteration in the stage)`` of every iteration, in run order."""
        return [(s, i) for s in range(len(self.stages)) for i in range(self.iterations)]

    @classmethod
    def from_knobs(cls, knobs: Mapping[str, Any]) -> LoopConfig:
        """The config of a method row's ``method`` knobs.

        ``preset`` (default ``"authors"``) names the base in :data:`LOOP_PRESETS`; every
        other key replaces that field.

        Raises
        ------
        asm_envs.errors.ConfigError
            For an unknown preset or key, or a value out of range.
        """
        rest = dict(knobs)
        name = rest.pop("preset", "authors")
        check_choice("preset", name, tuple(LOOP_PRESETS))
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(rest) - names)
        if unknown:
            raise fail("pi2_retrain.method", unknown, f"keys of {sorted(names)} or 'preset'",
                       problem="has unknown keys")
        return dataclasses.replace(LOOP_PRESETS[name], **rest)

    def as_dict(self) -> dict[str, Any]:
        """The fields as JSON-friendly values (stages as lists)."""
        d = dataclasses.asdict(self)
        d["stages"] = [list(s) for s in self.stages]
        return d


#: The authors' loop (rl_tactile_fb.py): 8 + 3 + 38 + 8 + 8 rollouts per iteration,
#: primitives 2 then 3, 5 iterations each, retrained from the initial PMNN.
AUTHORS = LoopConfig()
#: The CI smoke run: one iteration on primitive 2 of 1 + 1 + 2 + 1 + 1 rollouts (the two
#: samples stop after primitive 2) and a 20-step retraining.
SMOKE = LoopConfig(closed_loop_rollouts=1, open_loop_rollouts=1, samples=2,
                   improved_rollouts=1, retrained_rollouts=1, stages=((2,),), iterations=1,
                   retrain_steps=20, retrain_evals=2)
#: The authors' loop with 24 improved rollouts per iteration instead of 8 (81 rollouts):
#: the distillation fix that kept most of PI2's gain in issue 22's first measurement (12
#: deg, seed 0, two iterations on primitive 2, issue 10's physics: 65 % and 68 % of the
#: gain kept, against 56 % and 1 % with 8). At -v1, 3 seeds on primitives 2 and 3
#: together, it keeps 41 % and 33 % of primitive 3's gain and the new-setting weighting
#: 56 % and 51 % (asm-envs distillation, docs/baselines.md).
AUTHORS_MORE_IMPROVED = dataclasses.replace(AUTHORS, improved_rollouts=24)
#: Issue 33's setting for a 100-episode budget, chosen on the validation tilts (11 and
#: -4 deg) by ``asm-envs rl select --grid baselines/selection_grids/pi2_retrain.yml``
#: among 11 candidates (docs/records/rl_selection/pi2_retrain/): one iteration on
#: primitives 2 and 3 together of 6 closed-loop rollouts, 8 PI2 updates of 8 samples
#: each, every update also weighing the 8 best earlier samples (PoWER's reuse), twice the
#: authors' initial exploration (sigma 0.2), and 24 improved rollouts distilled into the
#: PMNN at the end: 94 episodes. It cut the validation tilts' mean primitive-3
#: misalignment by 72 % and 81 %; the authors' single update (the row before) by 19 % and
#: 23 %.
VALIDATED_100 = dataclasses.replace(AUTHORS_MORE_IMPROVED, stages=((2, 3),),
                                    closed_loop_rollouts=6, open_loop_rollouts=0, samples=8,
                                    updates=8, reuse_samples=8, retrained_rollouts=0,
                                    sigma=0.2)
LOOP_PRESETS: dict[str, LoopConfig] = {"authors": AUTHORS,
                                       "authors_more_improved": AUTHORS_MORE_IMPROVED,
                                       "validated_100": VALIDATED_100,
                                       "smoke": SMOKE}


# ----------------------------------------------------------------------- rollouts
def record_rollout(env: Any, policy: Any, *, tilt_deg: float, seed: int,
                   stop_after: int | None = None) -> dict[str, Any]:
    """One episode with per-step observations, actions, rewards, misalignments, primitives.

    Parameters
    ----------
    env : gymnasium.Env
        A step-wise scraping env.
    policy : callable
        ``policy(obs, info) -> action``.
    tilt_deg : float
        Board roll [deg].
    seed : int
        Reset seed.
    stop_after : int, optional
        End the episode early once primitive ``stop_after`` has ended (the next
        primitive's first step is the last one recorded).

    Returns
    -------
    dict
        ``obs`` (T, 43): the observation each action was chosen from; ``obs_prim`` (T,)
        int: its primitive (whose kernels or PMNN chose the action); ``action`` (T,);
        ``reward`` (T,); ``mis_deg`` (T,): the signed roll misalignment after the step
        [deg]; ``prim`` (T,) int: the primitive after the step (the evaluation's
        per-primitive misalignment uses it); ``seed``: the reset seed (int);
        ``stopped_after``: ``stop_after`` if the episode was cut short there, else 0.
    """
    task = task_of(env)
    obs, info = env.reset(seed=int(seed), options={"roll_deg": float(tilt_deg)})
    rows: dict[str, list] = {k: [] for k in ("obs", "obs_prim", "action", "reward",
                                             "mis_deg", "prim")}
    done = stopped = False
    while not done:
        a = np.asarray(policy(obs, info), dtype=np.float32).reshape(1)
        nxt, r, term, trunc, info = env.step(a)
        rows["obs"].append(np.asarray(obs, dtype=np.float64))
        rows["obs_prim"].append(int(task.decode_observation(obs)[3]))
        rows["action"].append(float(np.clip(a[0], -1.0, 1.0)))
        rows["reward"].append(float(r))
        rows["mis_deg"].append(float(info["roll_misalignment_deg"]))
        rows["prim"].append(int(info["primitive"]))
        obs, done = nxt, bool(term or trunc)
        stopped = stop_after is not None and int(info["primitive"]) > stop_after
        done = done or stopped
    out: dict[str, Any] = {k: np.asarray(v) for k, v in rows.items()}
    out["seed"] = int(seed)
    out["stopped_after"] = int(stop_after) if stop_after is not None and stopped else 0
    return out


def _stage_rows(roll: Mapping[str, Any], prims: Sequence[int]) -> np.ndarray:
    """Mask of the steps whose action a stage primitive chose."""
    return np.isin(roll["obs_prim"], np.asarray(prims))


def step_costs(roll: Mapping[str, Any], prims: Sequence[int], cost: str
               ) -> np.ndarray:
    """Per-step PI2 cost of a rollout over the steps of ``prims`` (:data:`COSTS`)."""
    sel = _stage_rows(roll, prims)
    if cost == "squared_roll_error":
        return np.asarray(roll["mis_deg"], dtype=np.float64)[sel] ** 2  # [deg^2]
    return -np.asarray(roll["reward"], dtype=np.float64)[sel]


def rollout_summary(rolls: Sequence[Mapping[str, Any]], prims: Sequence[int],
                    cost: str) -> dict[str, Any]:
    """The misalignments and costs of a group of rollouts (JSON-friendly).

    Returns
    -------
    dict
        ``n``; ``seeds``; ``mis_deg``: per primitive (``"2"``, ``"3"``), the mean
        ``|misalignment|`` over its steps of every rollout [deg] (None where a rollout
        has no such step, e.g. a truncated sample); ``mean_mis_deg``: their means;
        ``cost``: each rollout's summed PI2 cost over ``prims``; ``mean_cost``.
    """
    mis: dict[str, list[float | None]] = {"2": [], "3": []}
    for r in rolls:
        cut = int(r.get("stopped_after", 0))
        for p in (2, 3):
            # a cut episode's first step of the next primitive is no measure of it
            m = np.abs(np.asarray(r["mis_deg"])[np.asarray(r["prim"]) == p])
            mis[str(p)].append(float(m.mean()) if m.size and not (cut and p > cut)
                               else None)
    costs = [float(step_costs(r, prims, cost).sum()) for r in rolls]

    def _mean(v: list[float | None]) -> float | None:
        x = [a for a in v if a is not None]
        return float(np.mean(x)) if x else None

    return {"n": len(rolls), "seeds": [int(r["seed"]) for r in rolls], "mis_deg": mis,
            "mean_mis_deg": {k: _mean(v) for k, v in mis.items()}, "cost": costs,
            "mean_cost": _mean(list(costs))}


# ------------------------------------------------------------- open-loop equivalent
def _activations(kp: KernelWeightsPolicy, obs: np.ndarray) -> np.ndarray:
    """Kernel activations (T, n_prim * n_basis) of every step (0 outside coupled prims)."""
    n = kp.n_basis
    g = np.zeros((len(obs), len(kp.prims) * n))
    for t, o in enumerate(obs):
        prim, k = kp.basis(o)
        if prim in kp.prims:
            i = kp.prims.index(prim)
            g[t, i * n:(i + 1) * n] = k
    return g


def _weight_index(kp: KernelWeightsPolicy, prims: Sequence[int]) -> np.ndarray:
    """Indices of ``prims``' kernel weights in the full weight vector."""
    n = kp.n_basis
    return np.concatenate([np.arange(kp.prims.index(p) * n, (kp.prims.index(p) + 1) * n)
                           for p in prims])


def fit_kernel_weights(kp: KernelWeightsPolicy, obs: np.ndarray, action: np.ndarray,
                       ridge: float = 1e-6) -> np.ndarray:
    """Least-squares kernel weights reproducing ``action`` (the open-loop-equivalent DMP).

    Parameters
    ----------
    kp : KernelWeightsPolicy
        Supplies the kernels and the primitive order.
    obs : ndarray, shape (T, 43)
        The observations of one or more rollouts, stacked (several rollouts: the fit of
        their mean coupling term).
    action : ndarray, shape (T,)
    ridge : float
        Tikhonov term (kernels far from any sample stay near 0).

    Returns
    -------
    ndarray, shape (n_prim * n_basis,), clipped to [-1, 1]
    """
    g = _activations(kp, obs)
    a = np.asarray(action, dtype=np.float64)
    w = np.linalg.solve(g.T @ g + ridge * np.eye(g.shape[1]), g.T @ a)
    return np.clip(w, -1.0, 1.0)


# -------------------------------------------------------------------- retraining
def _pairs(task: ScrapingTask, roll: Mapping[str, Any], prim: int
           ) -> SupervisedSet | None:
    """``(dS, p, u, C)`` of the steps whose action primitive ``prim``'s coupling chose."""
    sel = np.asarray(roll["obs_prim"]) == prim
    if not sel.any():
        return None
    dec = [task.decode_observation(o.astype(np.float32)) for o in roll["obs"][sel]]
    ds = np.stack([d[0] for d in dec])
    p = np.array([d[1] for d in dec])
    u = np.array([d[2] for d in dec])
    c = roll["action"][sel] * task.orientation_scale  # the roll coupling term applied [rad]
    return SupervisedSet(ds, p, u, c[:, None])


def _split(data: SupervisedSet, fraction: float, rng: np.random.Generator
           ) -> tuple[SupervisedSet, SupervisedSet]:
    """(train, validation) rows of ``data``, ``fraction`` of them (at least 1) held out."""
    order = rng.permutation(data.n)
    n_val = min(data.n - 1, max(1, round(fraction * data.n)))
    return data.subset(order[n_val:]), data.subset(order[:n_val])


def new_setting_repeat(n_demo: int, n_new: int, share: float | None) -> int:
    """Times the new rows repeat so that they make ``share`` of the training rows.

    ``round(share / (1 - share) * n_demo / n_new)``, at least 1; 1 for ``share=None``.
    """
    if share is None or n_new == 0:
        return 1
    return max(1, round(share / (1.0 - share) * n_demo / n_new))


def retrain_pmnn(base: Any, demos: SupervisedSet, new: Sequence[SupervisedSet],
                 cfg: LoopConfig, rng: np.random.Generator, seed: int
                 ) -> tuple[Any, dict[str, Any]]:
    """Retrain a copy of ``base`` on the demos plus the new setting's rows.

    Parameters
    ----------
    base : PMNN
        The PMNN to start from (left unchanged).
    demos : SupervisedSet
        The primitive's demo rows (roll column).
    new : sequence of SupervisedSet
        The new setting's rows (the improved rollouts), at least one set.
    cfg : LoopConfig
        ``val_fraction``, ``new_share``, ``early_stop_on`` and the training knobs.
    rng : numpy.random.Generator
        Draws the validation splits.
    seed : int
        Seed of the mini-batches and dropout.

    Returns
    -------
    (model, info)
        The retrained PMNN, and what the retraining did (row counts, repeat, stopping).
    """
    new_all = SupervisedSet.concatenate(list(new))
    demo_tr, demo_va = _split(demos, cfg.val_fraction, rng)
    new_tr, new_va = _split(new_all, cfg.val_fraction, rng)
    repeat = new_setting_repeat(demo_tr.n, new_tr.n, cfg.new_share)
    train = SupervisedSet.concatenate([demo_tr] + [new_tr] * repeat)
    val = new_va if cfg.early_stop_on == "new" else SupervisedSet.concatenate([demo_va,
                                                                               new_va])
    tc = TrainingConfig(lr=cfg.retrain_lr, max_steps=cfg.retrain_steps,
                        eval_every=max(1, cfg.retrain_steps // cfg.retrain_evals),
                        patience=cfg.retrain_patience)
    model = warm_start_copy(base, training=tc, seed=seed)
    hist = model.fit(train, val, warm_start=True)
    info = {"demo_rows": int(demo_tr.n), "new_rows": int(new_tr.n), "repeat": int(repeat),
            "new_share": float(new_tr.n * repeat / train.n), "val_rows": int(val.n),
            "early_stop_on": cfg.early_stop_on,
            "best_step": int(np.asarray(hist.best_step).reshape(-1)[0]),
            "best_val_nmse": float(np.asarray(hist.best_val_nmse).reshape(-1)[0]),
            "start_val_nmse": float(np.asarray(hist.val_nmse[0]).reshape(-1)[0]),
            "stop_reason": hist.stop_reason}
    return model, info


# -------------------------------------------------------------------------- loop
def floor_covariance(cov: np.ndarray, min_sigma: float) -> np.ndarray:
    """``cov`` symmetrised with its eigenvalues raised to ``min_sigma^2`` at least."""
    vals, vecs = np.linalg.eigh(0.5 * (cov + cov.T))
    return (vecs * np.maximum(vals, min_sigma ** 2)) @ vecs.T


class _Episodes:
    """Runs the episodes of one iteration at the tilt, each with a fresh seed from ``rng``,
    and counts them (episodes, env steps) and the progress bar."""

    def __init__(self, env: Any, tilt: float, rng: np.random.Generator, bar: Any) -> None:
        self.env, self.tilt, self.rng, self.bar = env, tilt, rng, bar
        self.episodes = self.steps = 0

    def one(self, policy: Any, stop_after: int | None = None) -> dict[str, Any]:
        """One rollout (:func:`record_rollout`), counted."""
        r = record_rollout(self.env, policy, tilt_deg=self.tilt,
                           seed=int(self.rng.integers(2**31)), stop_after=stop_after)
        self.episodes += 1
        self.steps += len(r["action"])
        self.bar.update(1)
        return r

    def run(self, policy: Any, n: int) -> list[dict[str, Any]]:
        """``n`` full rollouts of ``policy``."""
        return [self.one(policy) for _ in range(n)]


def best_samples(pool: Sequence[Mapping[str, Any]], n: int) -> list[Mapping[str, Any]]:
    """The ``n`` samples of ``pool`` of lowest summed cost (earliest first on a tie)."""
    order = sorted(range(len(pool)), key=lambda k: (float(np.sum(pool[k]["cost"])), k))
    return [pool[k] for k in order[:n]]


def _pi2_samples(eps_run: _Episodes, task: ScrapingTask, kp: KernelWeightsPolicy,
                 w_all: np.ndarray, idx: np.ndarray, cov: np.ndarray, prims: Sequence[int],
                 cfg: LoopConfig, pool: Sequence[Mapping[str, Any]] = ()
                 ) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]],
                            list[Mapping[str, Any]]]:
    """``cfg.updates`` PI2 updates of ``w_all[idx]``.

    Each update draws ``cfg.samples`` perturbations from ``N(0, cov)`` and weighs them
    with the ``cfg.reuse_samples`` best samples of ``pool`` (``params``: the stage
    weights a sample ran with, ``cost`` (T_k,), ``acts`` (T_k, n)), their perturbations
    taken about the current mean.

    Returns
    -------
    (theta, cov, rolls, pool)
        The new weights and covariance, this call's rollouts, and the pool to carry on
        (the best ``cfg.reuse_samples`` of the old pool and the new samples).
    """
    theta = w_all[idx].copy()
    rolls: list[dict[str, Any]] = []
    pool = list(pool)
    stop = max(prims) if cfg.truncate_samples else None
    for _ in range(cfg.updates):
        eps = eps_run.rng.standard_normal((cfg.samples, idx.size)) @ np.linalg.cholesky(cov).T
        fresh: list[Mapping[str, Any]] = []
        for e in eps:
            w = w_all.copy()
            w[idx] = theta + e
            r = eps_run.one(KernelWeightsPolicy(w, task), stop_after=stop)
            sel = _stage_rows(r, prims)
            fresh.append({"params": theta + e, "cost": step_costs(r, prims, cfg.cost),
                          "acts": _activations(kp, r["obs"][sel])[:, idx]})
            rolls.append(r)
        reused = best_samples(pool, cfg.reuse_samples)
        batch = [*fresh, *reused]
        T = max(len(b["cost"]) for b in batch)
        c_mat = np.zeros((len(batch), T))
        g = np.zeros((T, idx.size))
        for k, b in enumerate(batch):
            c_mat[k, :len(b["cost"])] = b["cost"]
            # the steps' activations agree across samples (same skill)
            g[:len(b["acts"])] = np.maximum(g[:len(b["acts"])], b["acts"])
        # the new samples' own draws (bit for bit the loop without reuse), then the
        # reused samples' offsets from the current mean
        eps_b = np.concatenate([eps, np.reshape([np.asarray(b["params"]) - theta
                                                 for b in reused], (-1, idx.size))])
        new_theta, new_cov = pi2_time_update_cov(
            theta, cov, eps_b, c_mat, g, kl_bound=cfg.kl_bound, projection=cfg.projection,
            cov_damping=cfg.cov_damping)
        theta = np.clip(new_theta, -1.0, 1.0)
        if cfg.adapt_covariance:
            cov = floor_covariance(new_cov, cfg.min_sigma)
        pool = best_samples([*pool, *fresh], cfg.reuse_samples)
    return theta, cov, rolls, pool


def kept_share(closed: float | None, improved: float | None, retrained: float | None
               ) -> float | None:
    """The share of PI2's gain over a closed loop that the retrained PMNN kept.

    ``(c - r) / (c - o)`` of the misalignments [deg] of the closed loop ``c``, PI2's
    improved open loop ``o`` and the retrained closed loop ``r``: 1 all of it, <= 0 none;
    None when one is missing or PI2 found no gain (``c - o <= 0``).
    """
    if closed is None or improved is None or retrained is None or closed - improved <= 0:
        return None
    return float((closed - retrained) / (closed - improved))


def train_pi2_retrain(ctx: RunContext) -> TrainOutput:
    """The PI2 + retraining loop at ``ctx.tilt_deg`` from the demo PMNN.

    The knobs are ``ctx.hp["method"]`` (:meth:`LoopConfig.from_knobs`); the episode
    budget is ``ctx.episodes`` (else ``hp["n_timesteps"]``): iterations run in
    :meth:`LoopConfig.schedule` order while the next one fits in it, and at least one
    runs. A checkpoint (``OUT/checkpoint.npz``) is written after every iteration.

    Returns
    -------
    TrainOutput
        Its factory runs the last iteration's bundle (``OUT/iter{k}/bundle``); ``extra``
        holds ``config``, ``history`` (one record per iteration, see the module
        docstring) and ``iterations``.
    """
    from tqdm.auto import tqdm

    from asm_envs.datasets.hdf5 import load_dataset

    if ctx.tilt_deg is None:
        raise ValueError("pi2_retrain fine-tunes at one tilt; tilt_deg=None")
    if ctx.dataset is None:
        raise ValueError("pi2_retrain retrains on the demos; dataset=None")
    tilt = float(ctx.tilt_deg)
    bundle0 = ctx.require_pmnn()
    cfg = LoopConfig.from_knobs(ctx.hp.get("method", {}))
    budget = int(ctx.episodes if ctx.episodes is not None else ctx.hp["n_timesteps"])
    schedule = cfg.schedule()
    env = make_step_env(ctx.env_id, tilt_deg=tilt)
    task = task_of(env)  # the unit conversions of the policies and the pairs
    kp = KernelWeightsPolicy(None, task)
    ckpt = ctx.out_dir / "checkpoint.npz"  # arrays, JSON, generator state: no pickle
    state = load_checkpoint(ckpt) if ctx.resume else None
    if state is None:
        state = {"iteration": 0, "episodes": 0, "steps": 0, "bundle": str(bundle0),
                 "rng": ctx.rng("loop", repr(tilt)), "history": [], "cov": None, "pool": [],
                 "carry": [], "stage_new": [],
                 "curve": [curve_point(bundle_factory(bundle0), env_id=ctx.env_id,
                                       tilts=[tilt], seeds=ctx.curve_seeds, episodes=0,
                                       steps=0)]}
    rng: np.random.Generator = state["rng"]
    demos = load_dataset(ctx.dataset)
    initial = load_pmnns(bundle0)
    logger = make_logger(ctx.out_dir)
    t0 = time.perf_counter()
    with tqdm(total=budget, initial=state["episodes"], unit="episode",
              disable=not ctx.progress, desc=f"pi2_retrain {tilt:g} deg") as bar:
        while state["iteration"] < len(schedule):
            it = state["iteration"]
            s, i_stage = schedule[it]
            prims = cfg.stages[s]
            reuse = cfg.reuse_closed_loop and bool(state["carry"])
            need = sum(cfg.iteration_rollouts(reused=reuse).values())
            if it > 0 and state["episodes"] + need > budget:
                break
            episodes = _Episodes(env, tilt, rng, bar)
            run = episodes.run
            # 1. the closed loop of the current PMNN (or the last iteration's retrained
            # rollouts of the same PMNN)
            cl = state["carry"] if reuse else run(CouplingPolicy.load(state["bundle"], task),
                                                  cfg.closed_loop_rollouts)
            # 2. its open-loop equivalent, fitted to every closed-loop rollout
            w_all = fit_kernel_weights(kp, np.concatenate([r["obs"] for r in cl]),
                                       np.concatenate([r["action"] for r in cl]), cfg.ridge)
            ole = run(KernelWeightsPolicy(w_all, task), cfg.open_loop_rollouts)
            # 3. PI2 on the stage's weights; the covariance carries over within a stage
            idx = _weight_index(kp, prims)
            cov = state["cov"] if (i_stage > 0 and state["cov"] is not None) else \
                cfg.sigma ** 2 * np.eye(idx.size)
            pool = state.get("pool", []) if i_stage > 0 else []
            theta, cov, samples, pool = _pi2_samples(episodes, task, kp, w_all, idx, cov,
                                                     prims, cfg, pool)
            # 4. the improved coupling term
            w_new = w_all.copy()
            w_new[idx] = theta
            improved = run(KernelWeightsPolicy(w_new, task), cfg.improved_rollouts)
            # 5. retrain the stage's PMNNs on the demos + the improved rollouts
            new_rolls = ([*state["stage_new"], *improved] if cfg.accumulate and i_stage > 0
                         else list(improved))
            models = load_pmnns(state["bundle"])
            retrain_info = {}
            for prim in prims:
                rows = demos.primitive(prim)
                demo_set = SupervisedSet(rows.dS, rows.p, rows.u,
                                         rows.C[:, ROLL_AXIS:ROLL_AXIS + 1])
                new_sets = [x for x in (_pairs(task, r, prim) for r in new_rolls)
                            if x is not None]
                if not new_sets:
                    raise RuntimeError(f"pi2_retrain: the improved rollouts never reached "
                                       f"primitive {prim} (the episodes ended early)")
                base = initial[prim] if cfg.retrain_from == "initial" else models[prim]
                models[prim], retrain_info[str(prim)] = retrain_pmnn(
                    base, demo_set, new_sets, cfg, rng,
                    seed=int(ctx.seed) * 100 + it * 10 + prim)
            out = CouplingPolicy(models, task).save(ctx.out_dir / f"iter{it + 1}" / "bundle")
            # 6. the retrained PMNN's closed loop
            retrained = run(CouplingPolicy.load(out, task), cfg.retrained_rollouts)

            state["bundle"] = str(out)
            state["carry"] = retrained if cfg.reuse_closed_loop else []
            state["stage_new"] = new_rolls if cfg.accumulate else []
            state["cov"] = cov
            state["pool"] = pool
            state["episodes"] += episodes.episodes
            state["steps"] += episodes.steps
            state["iteration"] = it + 1
            point = curve_point(bundle_factory(out), env_id=ctx.env_id, tilts=[tilt],
                                seeds=ctx.curve_seeds, episodes=state["episodes"],
                                steps=state["steps"])
            state["curve"].append(point)
            evals = [r["misalignment_p3_mean_deg"] for r in point["records"]]
            summ = {name: rollout_summary(rolls, prims, cfg.cost) for name, rolls in
                    (("closed_loop", cl), ("open_loop", ole), ("samples", samples),
                     ("improved", improved), ("retrained", retrained))}
            summ["closed_loop"]["reused"] = reuse
            kept = {str(p): kept_share(*(summ[g]["mean_mis_deg"][str(p)] for g in
                                         ("closed_loop", "improved", "retrained")))
                    for p in prims}
            entry = {"iteration": it + 1, "stage": s, "stage_iteration": i_stage + 1,
                     "prims": list(prims), "episodes": state["episodes"],
                     "steps": state["steps"], **summ, "kept": kept, "retrain": retrain_info,
                     "retrain_rollouts": len(new_rolls),
                     "sigma_mean": float(np.sqrt(np.mean(np.diag(cov)))),
                     "eval_mis_p3_deg": float(np.mean(evals)) if evals else None,
                     "eval_seeds": [int(r["seed"]) for r in point["records"]]}
            state["history"].append(entry)
            for name in ("closed_loop", "open_loop", "improved", "retrained"):
                for p, m in summ[name]["mean_mis_deg"].items():
                    if m is not None:
                        logger.record(f"loop/{name}_mis_p{p}_deg", m)
            logger.record("loop/sigma_mean", entry["sigma_mean"])
            logger.dump(state["episodes"])
            save_checkpoint(ckpt, state)
    env.close()
    logger.close()
    return TrainOutput(factory=bundle_factory(state["bundle"]), env_id=ctx.env_id,
                       episodes=state["episodes"], steps=state["steps"], curve=state["curve"],
                       extra={"config": cfg.as_dict(), "history": state["history"],
                              "iterations": state["iteration"],
                              "planned_iterations": len(schedule), "tilt_deg": tilt,
                              "train_wall_s": time.perf_counter() - t0})


def distillation_table(history: Sequence[Mapping[str, Any]]) -> str:
    """The per-iteration distillation log as Markdown: per iteration, the mean
    misalignment [deg] of each group in the stage's primitives and in primitive 3."""
    lines = ["| iter | prims | episodes | closed loop | open-loop eq. | improved (OL) "
             "| retrained (CL) | kept | eval p3 (CL) |", "|---|---|---|---|---|---|---|---|---|"]

    def cell(e: Mapping[str, Any], group: str) -> str:
        m = e[group]["mean_mis_deg"]
        parts = [f"p{p} {m[str(p)]:.2f}" for p in (2, 3) if m.get(str(p)) is not None]
        return ", ".join(parts) if parts else "—"

    for e in history:
        ev = e.get("eval_mis_p3_deg")
        kept = ", ".join(f"p{p} {'—' if k is None else f'{k:.0%}'}"
                         for p, k in e.get("kept", {}).items())
        lines.append(f"| {e['iteration']} | {','.join(map(str, e['prims']))} "
                     f"| {e['episodes']} | {cell(e, 'closed_loop')} | {cell(e, 'open_loop')} "
                     f"| {cell(e, 'improved')} | {cell(e, 'retrained')} | {kept or '—'} "
                     f"| {'—' if ev is None or not math.isfinite(ev) else f'{ev:.2f}'} |")
    return "\n".join(lines)
