"""Residual SAC on the demo PMNN: ``a = clip(pmnn(obs) + alpha * pi_res(obs), -1, 1)``.

The SAC actor's mean layer starts at zero, so the deterministic residual is exactly 0
and the combined policy is the PMNN at initialisation; the replay buffer is prefilled
with PMNN rollouts (residual 0) before training.

Two knobs keep the actor still until its critic knows something about actions (issue 33,
item 3): ``method.critic_warmup_steps`` freezes the actor (:class:`CriticWarmup`) for the
first gradient steps, so that only the critics (and the entropy coefficient) learn; and
``method.prefill_noise`` fills the replay buffer with the initial policy's noisy actions
instead of residual 0. A buffer of residual-0 actions only holds one action per state:
the critic's slope in the action, which the actor follows, is then an extrapolation.

The exploration noise starts as quiet as PPO-PMNN's. SB3's SAC actor ignores
``policy_kwargs.log_std_init`` unless gSDE is on: its ``log_std`` is a linear layer of the
latent, at PyTorch's random initialisation, so the combined action started with a std of
about 0.12 (2.4 times PPO-PMNN's ``exp(-3)``). :func:`init_residual_noise` instead zeroes
that layer's weights and sets its bias, so that ``alpha * tanh(N(0, s^2))``, the combined
action's noise about the PMNN, has the std ``exp(method.action_log_std_init)`` on every
observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from asm_envs._checks import check_finite, check_int, fail
from feedback_models.policy import CouplingPolicy

from .common import RunContext, TrainOutput, load_sb3, make_step_env, set_torch_threads
from .config import check_sac_kwargs, sb3_kwargs
from .sb3_run import run_sb3, save_sb3, tb_dir

__all__ = ["CriticWarmup", "ResidualFactory", "ResidualPolicy", "ResidualWrapper",
           "build_residual_sac", "combine", "init_residual_noise", "prefill",
           "residual_log_std", "squashed_std", "train_residual_sac", "zero_residual"]

#: SB3's clamp of the SAC actor's log std (``stable_baselines3.sac.policies``).
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


def combine(base_action: Any, residual: Any, alpha: float) -> np.ndarray:
    """The combined action ``clip(base + alpha * residual, -1, 1)`` (float64)."""
    return np.clip(np.asarray(base_action, dtype=np.float64)
                   + float(alpha) * np.asarray(residual, dtype=np.float64), -1.0, 1.0)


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
        a = combine(self.base(self._obs, self._info), action, self.alpha)
        obs, r, term, trunc, info = self.env.step(a.astype(np.float32))
        self._obs, self._info = obs, info
        return obs, r, term, trunc, info


class ResidualPolicy:
    """``policy(obs, info)``: the base policy plus ``alpha`` times the SAC residual."""

    def __init__(self, base: Any, residual: Any, alpha: float) -> None:
        self.base, self.residual, self.alpha = base, residual, float(alpha)

    def __call__(self, obs: Any, info: dict | None = None) -> np.ndarray:
        r, _ = self.residual.predict(obs, deterministic=True)
        return combine(self.base(obs, info), r, self.alpha).astype(np.float32)


@dataclass(frozen=True)
class ResidualFactory:
    """Picklable factory of a trained residual policy (SAC zip + PMNN bundle).

    The SAC zip is loaded by SB3's own ``load``, which unpickles parts of it: trusted
    files only (:func:`baselines.common.load_sb3`).
    """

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


def squashed_std(log_std: float) -> float:
    """Std of ``tanh(x)``, ``x ~ N(0, exp(log_std)^2)``: SAC's squashed noise at mean 0.

    The trapezoid rule on a 1e-3-spaced grid of +-12 standard deviations: spectrally
    accurate for this smooth, Gaussian-weighted integrand (relative error ~1e-16 over
    SB3's log-std range against mpmath, where Gauss-Hermite quadrature loses digits to the
    steep tanh of a large std).
    """
    x = np.linspace(-12.0, 12.0, 24001)
    w = np.exp(-0.5 * x**2)
    y = np.tanh(math.exp(float(log_std)) * x)
    return float(np.sqrt(w @ y**2 / w.sum()))


def residual_log_std(action_std: float, alpha: float) -> float:
    """The SAC log std whose squashed noise, times ``alpha``, has the std ``action_std``.

    Parameters
    ----------
    action_std : float
        Std of the combined action's noise about the base action [action units], > 0.
    alpha : float
        The residual scale, > 0.

    Returns
    -------
    float
        ``log s`` with ``alpha * squashed_std(log s) == action_std`` (to 1e-12 in log s).

    Raises
    ------
    asm_envs.errors.ConfigError
        If ``action_std / alpha`` is beyond what SB3's clamped log std can reach.
    """
    alpha = check_finite("alpha", alpha, low=0.0, low_open=True)
    std = check_finite("action_std", action_std, low=0.0, low_open=True)
    lo, hi = LOG_STD_MIN, LOG_STD_MAX
    reach = alpha * squashed_std(hi)
    if not std < reach:
        raise fail("action_std", std, f"(0, {reach:.4g}) at alpha={alpha:g} (SAC's log std "
                                      f"is clamped to [{lo:g}, {hi:g}])")
    # squashed_std increases with log_std: bisect
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if alpha * squashed_std(mid) < std else (lo, mid)
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def init_residual_noise(model: Any, action_std: float, alpha: float) -> float:
    """Start the SAC actor's noise so that the combined action's std is ``action_std``.

    The actor's ``log_std`` layer gets zero weights (the same noise on every observation,
    as PPO's state-independent ``log_std``) and the bias :func:`residual_log_std`. Both
    stay trainable.

    Parameters
    ----------
    model : stable_baselines3.SAC
        Without gSDE (``use_sde=False``, SAC's default).
    action_std : float
        [action units]
    alpha : float
        The residual scale of :class:`ResidualWrapper`.

    Returns
    -------
    float
        The log std set.

    Raises
    ------
    asm_envs.errors.ConfigError
        If the model uses gSDE (its ``log_std`` is a parameter matrix, set by SB3's own
        ``log_std_init``).
    """
    import torch

    actor = model.actor
    if actor.use_sde or not isinstance(actor.log_std, torch.nn.Linear):
        raise fail("use_sde", actor.use_sde, "False (with gSDE, SB3's log_std_init applies)",
                   problem="is not supported")
    log_std = residual_log_std(action_std, alpha)
    with torch.no_grad():
        actor.log_std.weight.zero_()
        actor.log_std.bias.fill_(log_std)
    return log_std


def build_residual_sac(env: gym.Env, hp: dict[str, Any], *, seed: int,
                       tensorboard_log: str | None = None) -> Any:
    """A new residual SAC model on ``env``: residual mean 0, initial noise as configured.

    Parameters
    ----------
    env : ResidualWrapper
    hp : dict
        The ``residual_sac`` hyperparameters (``method.alpha``,
        ``method.action_log_std_init``: the log std of the combined action's initial
        noise, default -3 as PPO-PMNN's ``log_std_init``).
    seed : int
    tensorboard_log : str, optional

    Returns
    -------
    stable_baselines3.SAC
    """
    from stable_baselines3 import SAC

    kwargs = sb3_kwargs(hp)
    check_sac_kwargs("residual_sac", kwargs)
    knobs = dict(hp.get("method", {}))
    alpha = float(knobs.get("alpha", 0.2))
    log_std = check_finite("method.action_log_std_init",
                           knobs.get("action_log_std_init", -3.0))
    model = SAC(hp.get("policy", "MlpPolicy"), env, seed=int(seed), device="cpu",
                tensorboard_log=tensorboard_log, verbose=0, **kwargs)
    zero_residual(model)
    init_residual_noise(model, math.exp(log_std), alpha)
    return model


class CriticWarmup(BaseCallback):
    """Freeze the SAC actor for the first ``steps`` env steps of training.

    SB3's SAC steps the actor's optimiser after every critic update; with the actor's
    parameters frozen (``requires_grad`` off) that step changes nothing, while the critics
    and the entropy coefficient keep learning. ``steps=0`` never freezes it.
    """

    def __init__(self, steps: int) -> None:
        super().__init__(verbose=0)
        self.steps = int(steps)

    def _set(self) -> None:
        trainable = self.num_timesteps >= self.steps
        for p in self.model.actor.parameters():
            p.requires_grad_(trainable)

    def _on_training_start(self) -> None:
        self._set()

    def _on_step(self) -> bool:
        self._set()
        return True


def prefill(model: Any, env: gym.Env, episodes: int, rng: np.random.Generator, *,
            noise: bool = False) -> None:
    """Put ``episodes`` episodes of the base policy into the replay buffer.

    ``noise=False``: residual 0 (the pure PMNN); True: the initial SAC policy's sampled
    residual (its mean is 0, its noise the configured initial noise), so the buffer holds
    several actions per state. The draws come from SB3's seeded torch generator.
    """
    zero = np.zeros((1, *model.action_space.shape), dtype=np.float32)
    for _ in range(int(episodes)):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        done = False
        while not done:
            act = (model.predict(np.asarray(obs)[None], deterministic=False)[0]
                   .astype(np.float32).reshape(zero.shape) if noise else zero)
            nxt, r, term, trunc, info = env.step(act[0])
            done = term or trunc
            info = dict(info)
            if trunc and not term:
                info["TimeLimit.truncated"] = True
            model.replay_buffer.add(np.asarray(obs)[None], np.asarray(nxt)[None], act,
                                    np.array([r], dtype=np.float32), np.array([done]), [info])
            obs = nxt


def train_residual_sac(ctx: RunContext) -> TrainOutput:
    """Residual SAC at ``ctx.tilt_deg`` on the demo PMNN; writes ``OUT/model.zip``."""
    if ctx.tilt_deg is None:
        raise ValueError("residual_sac fine-tunes at one tilt; tilt_deg=None")
    bundle = ctx.require_pmnn()
    knobs = dict(ctx.hp.get("method", {}))
    alpha = float(knobs.get("alpha", 0.2))
    raw = make_step_env(ctx.env_id, tilt_deg=ctx.tilt_deg)
    env = ResidualWrapper(raw, CouplingPolicy.load(bundle, raw), alpha)

    def build(e: Any) -> Any:
        return build_residual_sac(e, ctx.hp, seed=ctx.seed, tensorboard_log=tb_dir(ctx))

    def curve_factory(m: Any) -> Any:
        return lambda e: ResidualPolicy(CouplingPolicy.load(bundle, e), m, alpha)

    prefill_env = ResidualWrapper(make_step_env(ctx.env_id, tilt_deg=ctx.tilt_deg),
                                  None, alpha)
    prefill_env.base = CouplingPolicy.load(bundle, prefill_env)

    n_prefill = int(knobs.get("prefill_episodes", 0))
    noisy = knobs.get("prefill_noise", False)
    if not isinstance(noisy, bool):
        raise fail("residual_sac.method.prefill_noise", noisy, "True, False")
    warm = check_int("residual_sac.method.critic_warmup_steps",
                     knobs.get("critic_warmup_steps", 0), 0)
    model, state = run_sb3(
        ctx, algo="sac", env=env, build=build, curve_factory=curve_factory,
        curve_env_id=ctx.env_id, curve_tilts=[float(ctx.tilt_deg)], start_point=True,
        prefill_episodes=n_prefill,
        before_learn=lambda m: prefill(m, prefill_env, n_prefill, ctx.rng("prefill"),
                                       noise=noisy),
        callbacks=[CriticWarmup(warm)])
    path = ctx.out_dir / "model.zip"
    save_sb3(model, path)
    env.close()
    prefill_env.close()
    return TrainOutput(factory=ResidualFactory(str(path), str(bundle), alpha),
                       env_id=ctx.env_id, episodes=state["episodes_total"],
                       steps=state["steps"], curve=state["curve"],
                       extra={"train_wall_s": state["train_wall_s"], "alpha": alpha,
                              "tilt_deg": float(ctx.tilt_deg)})
