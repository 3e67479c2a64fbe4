"""Residual SAC on the demo PMNN: ``a = clip(pmnn(obs) + alpha * pi_res(obs), -1, 1)``.

The SAC actor's mean layer starts at zero, so the deterministic residual is exactly 0
and the combined policy is the PMNN at initialisation; the replay buffer is prefilled
with PMNN rollouts (residual 0) before training.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from feedback_models.policy import CouplingPolicy

from .common import RunContext, TrainOutput, load_sb3, make_step_env, set_torch_threads
from .config import sb3_kwargs
from .sb3_run import run_sb3, save_sb3, tb_dir

__all__ = ["ResidualFactory", "ResidualPolicy", "ResidualWrapper", "train_residual_sac",
           "zero_residual"]


class ResidualWrapper(gym.Wrapper):
    """The env seen by the residual agent: its action is added to the base policy's.

    Parameters
    ----------
    env : gymnasium.Env
        A step-wise scraping env.
    base : callable
        ``base(obs, info) -> action`` (the PMNN's ``CouplingPolicy``).
    alpha : float
        Scale of the residual [action units per unit residual], > 0.
    """

    def __init__(self, env: gym.Env, base: Any, alpha: float) -> None:
        super().__init__(env)
        if not alpha > 0:
            raise ValueError(f"alpha={alpha!r} is out of range; allowed: > 0")
        self.base = base
        self.alpha = float(alpha)
        self._obs: Any = None
        self._info: dict = {}

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        obs, info = self.env.reset(**kwargs)
        self._obs, self._info = obs, info
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        a = np.clip(np.asarray(self.base(self._obs, self._info), dtype=np.float64)
                    + self.alpha * np.asarray(action, dtype=np.float64), -1.0, 1.0)
        obs, r, term, trunc, info = self.env.step(a.astype(np.float32))
        self._obs, self._info = obs, info
        return obs, r, term, trunc, info


class ResidualPolicy:
    """``policy(obs, info)``: the base policy plus ``alpha`` times the SAC residual."""

    def __init__(self, base: Any, residual: Any, alpha: float) -> None:
        self.base, self.residual, self.alpha = base, residual, float(alpha)

    def __call__(self, obs: Any, info: dict | None = None) -> np.ndarray:
        r, _ = self.residual.predict(obs, deterministic=True)
        a = np.asarray(self.base(obs, info), dtype=np.float64) + self.alpha * np.asarray(r)
        return np.clip(a, -1.0, 1.0).astype(np.float32)


@dataclass(frozen=True)
class ResidualFactory:
    """Picklable factory of a trained residual policy (SAC zip + PMNN bundle)."""

    sac_path: str
    bundle: str
    alpha: float

    def __call__(self, env: Any) -> ResidualPolicy:
        set_torch_threads(1)
        return ResidualPolicy(CouplingPolicy.load(self.bundle, env),
                              load_sb3("sac", self.sac_path), self.alpha)


def zero_residual(model: Any) -> None:
    """Set the SAC actor's mean layer to zero (deterministic residual exactly 0)."""
    import torch

    mu = model.actor.mu
    layers = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()


def prefill(model: Any, env: gym.Env, episodes: int, rng: np.random.Generator) -> int:
    """Put ``episodes`` residual-0 (pure PMNN) episodes into the replay buffer."""
    zero = np.zeros((1, *model.action_space.shape), dtype=np.float32)
    for _ in range(int(episodes)):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        done = False
        while not done:
            nxt, r, term, trunc, info = env.step(zero[0])
            done = term or trunc
            info = dict(info)
            if trunc and not term:
                info["TimeLimit.truncated"] = True
            model.replay_buffer.add(np.asarray(obs)[None], np.asarray(nxt)[None], zero,
                                    np.array([r], dtype=np.float32), np.array([done]), [info])
            obs = nxt
    return int(episodes)


def train_residual_sac(ctx: RunContext) -> TrainOutput:
    """Residual SAC at ``ctx.tilt_deg`` on the demo PMNN; writes ``OUT/model.zip``."""
    from stable_baselines3 import SAC

    if ctx.tilt_deg is None:
        raise ValueError("residual_sac fine-tunes at one tilt; tilt_deg=None")
    bundle = ctx.require_pmnn()
    knobs = dict(ctx.hp.get("method", {}))
    alpha = float(knobs.get("alpha", 0.2))
    raw = make_step_env(ctx.env_id, tilt_deg=ctx.tilt_deg)
    env = ResidualWrapper(raw, CouplingPolicy.load(bundle, raw), alpha)
    kwargs = sb3_kwargs(ctx.hp)

    def build(e: Any) -> Any:
        model = SAC(ctx.hp.get("policy", "MlpPolicy"), e, seed=int(ctx.seed), device="cpu",
                    tensorboard_log=tb_dir(ctx), verbose=0, **kwargs)
        zero_residual(model)
        return model

    def curve_factory(m: Any) -> Any:
        return lambda e: ResidualPolicy(CouplingPolicy.load(bundle, e), m, alpha)

    prefill_env = ResidualWrapper(make_step_env(ctx.env_id, tilt_deg=ctx.tilt_deg),
                                  None, alpha)
    prefill_env.base = CouplingPolicy.load(bundle, prefill_env)

    model, state = run_sb3(
        ctx, algo="sac", env=env, build=build, curve_factory=curve_factory,
        curve_env_id=ctx.env_id, curve_tilts=[float(ctx.tilt_deg)], start_point=True,
        before_learn=lambda m: prefill(m, prefill_env, int(knobs.get("prefill_episodes", 0)),
                                       ctx.rng("prefill")))
    path = ctx.out_dir / "model.zip"
    save_sb3(model, path)
    env.close()
    prefill_env.close()
    return TrainOutput(factory=ResidualFactory(str(path), str(bundle), alpha),
                       env_id=ctx.env_id, episodes=state["episodes_total"],
                       steps=state["steps"], curve=state["curve"],
                       extra={"train_wall_s": state["train_wall_s"], "alpha": alpha,
                              "tilt_deg": float(ctx.tilt_deg)})
