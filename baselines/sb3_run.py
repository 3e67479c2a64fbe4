"""The SB3 training loop every SB3 method shares: budget, curves, checkpoints, resumption.

:func:`run_sb3` trains an SB3 model for a budget of env episodes (converted to timesteps
with the env's fixed episode length), counts episodes, evaluates learning-curve points
through :mod:`asm_envs.evaluation` at scheduled episode counts, writes a checkpoint
(model zip, replay buffer, progress) every ``checkpoint_every`` episodes and resumes from
the last one, logs to TensorBoard and shows a tqdm bar.

The progress file (``checkpoint/progress.npz``) is ours and is read without unpickling
(:func:`~baselines.common.load_checkpoint`). The model zip and the replay buffer are
SB3's own files, written and read only by SB3 (``save``/``load``,
``save_replay_buffer``/``load_replay_buffer``), and SB3 unpickles parts of them: resume
only from run directories you trust (ones this package wrote).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from asm_envs._checks import fail
from asm_envs.atomic import atomic_path

from .common import RunContext, curve_point, load_checkpoint, save_checkpoint

__all__ = ["EpisodeCallback", "episode_length", "run_sb3"]


def episode_length(env: Any) -> int:
    """Env steps of one episode of a step-wise scraping env (fixed by the skill)."""
    base = env.unwrapped
    return int(sum(base.skill.primitives[p - 1].n_steps // base.substeps
                   for p in base.episode_primitives))


def save_sb3(model: Any, path: Path) -> None:
    """``model.save`` to ``path`` atomically."""
    with atomic_path(path, suffix=".zip") as tmp:
        model.save(str(tmp))


class EpisodeCallback(BaseCallback):
    """Counts episodes; curve points, checkpoints and the progress bar at episode ends.

    Parameters
    ----------
    state : dict
        ``episodes``, ``curve`` (list), shared with :func:`run_sb3` (and checkpointed).
    schedule : list of int
        Episode counts at which to add a curve point.
    evaluate_point : callable
        ``evaluate_point(model, episodes, steps) -> dict`` (a curve point).
    checkpoint : callable
        ``checkpoint(model)``, called every ``checkpoint_every`` episodes.
    checkpoint_every : int
    bar : tqdm
    """

    def __init__(self, state: dict[str, Any], schedule: list[int],
                 evaluate_point: Callable[[Any, int, int], dict[str, Any]],
                 checkpoint: Callable[[Any], None], checkpoint_every: int, bar: Any) -> None:
        super().__init__(verbose=0)
        self.state = state
        self.schedule = schedule
        self.evaluate_point = evaluate_point
        self.checkpoint = checkpoint
        self.checkpoint_every = max(1, int(checkpoint_every))
        self.bar = bar

    def _on_step(self) -> bool:
        self.bar.update(1)
        dones = self.locals.get("dones")
        if dones is None or not bool(dones[0]):
            return True
        st = self.state
        st["episodes"] += 1
        self.logger.record("rollout/episodes", st["episodes"])
        if st["episodes"] in self.schedule:
            st["curve"].append(self.evaluate_point(self.model, st["episodes"],
                                                   int(self.model.num_timesteps)))
            pt = st["curve"][-1]["records"]
            mis = sum(r["misalignment_p3_mean_deg"] for r in pt) / max(1, len(pt))
            self.logger.record("eval/misalignment_p3_mean_deg", mis)
        if st["episodes"] % self.checkpoint_every == 0:
            self.checkpoint(self.model)
        return True


def run_sb3(ctx: RunContext, *, algo: str, env: Any, build: Callable[[Any], Any],
            curve_factory: Callable[[Any], Callable[[Any], Any]], curve_env_id: str,
            curve_tilts: list[float], start_point: bool, prefill_episodes: int = 0,
            before_learn: Callable[[Any], None] | None = None,
            callbacks: list[BaseCallback] | None = None,
            checkpoint_every: int = 5) -> tuple[Any, dict[str, Any]]:
    """Train an SB3 model for ``ctx.episodes`` env episodes (or ``n_timesteps`` steps).

    The episode budget includes the ``prefill_episodes`` that ``before_learn`` spends (a
    replay-buffer prefill runs the env too): the model trains on ``ctx.episodes`` minus
    those, and the curve points fall at evenly spaced env-episode counts, prefill
    included. A budget that leaves no episode to train on fails before anything runs.

    Parameters
    ----------
    ctx : RunContext
    algo : {"ppo", "sac"}
    env : gymnasium.Env
        The training env (SB3 wraps it in a ``DummyVecEnv`` with a ``Monitor``).
    build : callable
        ``build(env) -> model``: a new SB3 model (seeded, ``tensorboard_log`` set).
    curve_factory : callable
        ``curve_factory(model) -> factory(env) -> policy`` of the current policy.
    curve_env_id : str
        Env of the curve evaluations.
    curve_tilts : list of float
    start_point : bool
        Evaluate a curve point before training (the fine-tuners' episode 0).
    prefill_episodes : int
        Env episodes ``before_learn`` runs (>= 0; counted in the budget).
    before_learn : callable, optional
        ``before_learn(model)`` on a fresh model, e.g. a replay-buffer prefill of
        ``prefill_episodes`` episodes.
    callbacks : list of BaseCallback, optional
        Extra callbacks.
    checkpoint_every : int
        Episodes between checkpoints.

    Notes
    -----
    Resuming loads ``OUT/checkpoint/model.zip`` and ``replay_buffer.pkl`` through SB3,
    which unpickles parts of them: trusted run directories only.

    Returns
    -------
    (model, state) : the trained model and ``{"episodes", "steps", "curve", ...}``.
    """
    from tqdm.auto import tqdm

    from .common import load_sb3

    prefilled = int(prefill_episodes)
    if prefilled < 0:
        raise fail("prefill_episodes", prefill_episodes, "an episode count (>= 0)")
    if ctx.episodes is not None and int(ctx.episodes) - prefilled < 1:
        # checked before the prefill runs: a too-small budget costs nothing
        raise fail("episodes", ctx.episodes, f"more than the {prefilled} episodes the "
                   "replay-buffer prefill takes (at least one to train on)")
    ep_len = episode_length(env)
    ckdir = ctx.out_dir / "checkpoint"
    progress_file = ckdir / "progress.npz"
    state = load_checkpoint(progress_file) if ctx.resume else None
    if state is not None and (ckdir / "model.zip").is_file():
        model = load_sb3(algo, ckdir / "model.zip", env=env)
        buf = ckdir / "replay_buffer.pkl"
        if hasattr(model, "load_replay_buffer") and buf.is_file():
            model.load_replay_buffer(str(buf))  # SB3's own pickle: trusted directories only
        reset = False
    else:
        state = {"episodes": 0, "prefill_episodes": prefilled, "curve": []}
        model = build(env)
        if start_point:
            state["curve"].append(_point(ctx, curve_factory(model), curve_env_id, curve_tilts,
                                         0, 0))
        if before_learn is not None:
            before_learn(model)
        reset = True

    def evaluate_point(m: Any, episodes: int, steps: int) -> dict[str, Any]:
        return _point(ctx, curve_factory(m), curve_env_id, curve_tilts,
                      episodes + prefilled, steps)

    def checkpoint(m: Any) -> None:
        save_sb3(m, ckdir / "model.zip")
        if hasattr(m, "save_replay_buffer"):
            with atomic_path(ckdir / "replay_buffer.pkl", suffix=".pkl") as tmp:
                m.save_replay_buffer(str(tmp))
        save_checkpoint(progress_file, state)

    if ctx.episodes is not None:
        # the env-episode budget covers the prefill: those are env episodes too
        budget_episodes = int(ctx.episodes) - prefilled
        total = budget_episodes * ep_len
    else:
        total = int(ctx.hp["n_timesteps"])
        budget_episodes = max(1, total // ep_len)
    # curve points at evenly spaced env-episode counts, prefill included
    schedule = [p - prefilled for p in ctx.curve_schedule(budget_episodes + prefilled,
                                                          start=False) if p > prefilled]
    done_steps = 0 if reset else int(model.num_timesteps)
    t0 = time.perf_counter()
    with tqdm(total=total, initial=done_steps, disable=not ctx.progress,
              desc=f"{ctx.method} seed {ctx.seed}", unit="step") as bar:
        cb = [EpisodeCallback(state, schedule, evaluate_point, checkpoint, checkpoint_every,
                              bar), *(callbacks or [])]
        if total > done_steps:
            model.learn(total_timesteps=total - done_steps, callback=cb,
                        reset_num_timesteps=reset, tb_log_name="run")
    state["steps"] = int(model.num_timesteps) + prefilled * ep_len
    state["train_wall_s"] = time.perf_counter() - t0
    state["episodes_total"] = state["episodes"] + prefilled
    return model, state


def _point(ctx: RunContext, factory: Callable[[Any], Any], env_id: str, tilts: list[float],
           episodes: int, steps: int) -> dict[str, Any]:
    return curve_point(factory, env_id=env_id, tilts=tilts, seeds=ctx.curve_seeds,
                       episodes=episodes, steps=steps)


def tb_dir(ctx: RunContext) -> str:
    """TensorBoard directory of a run."""
    return os.fspath(ctx.out_dir / "tb")
