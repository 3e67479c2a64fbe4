"""PPO fine-tuning of the demo PMNN: the PMNN is the actor's mean inside an SB3 policy.

:class:`PMNNActorCriticPolicy` is an SB3 ``ActorCriticPolicy`` whose ``action_net`` is a
:class:`~baselines.pmnn.PMNNHead` loaded from a ``CouplingPolicy`` bundle, fed the raw
observation (the head applies the PMNN's own normalisation), with a small initial
``log_std`` and an MLP critic. The first ``critic_warmup_rollouts`` rollouts train the
critic only (the actor's parameters are frozen), then PPO updates both with a small
learning rate and ``target_kl``. The result is saved back to a ``CouplingPolicy`` bundle,
so every tool that runs a PMNN runs the fine-tuned one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticPolicy

from feedback_models.closed_loop import bundle_factory
from feedback_models.policy import CouplingPolicy

from .common import RunContext, TrainOutput, make_step_env
from .config import sb3_kwargs
from .pmnn import PMNNHead, load_pmnns
from .sb3_run import run_sb3, save_sb3, tb_dir

__all__ = ["ActorWarmup", "PMNNActorCriticPolicy", "build_ppo_pmnn", "train_ppo_pmnn"]


class PMNNActorCriticPolicy(ActorCriticPolicy):
    """SB3 actor-critic whose action mean is the bundle's PMNN.

    Parameters
    ----------
    observation_space, action_space, lr_schedule
        As for :class:`~stable_baselines3.common.policies.ActorCriticPolicy`.
    bundle : str
        The ``CouplingPolicy`` bundle of 1-output PMNNs.
    tactile_scale, orientation_scale : float
        The env's observation and action scales (``env.unwrapped``'s attributes).
    critic_arch : list of int
        Hidden widths of the critic MLP.
    **kwargs
        Other ``ActorCriticPolicy`` kwargs (e.g. ``log_std_init``); ``net_arch`` is set
        here (no actor MLP: the actor's latent is the flat observation).
    """

    def __init__(self, observation_space: Any, action_space: Any, lr_schedule: Any, *,
                 bundle: str, tactile_scale: float = 100.0, orientation_scale: float = 60.0,
                 critic_arch: list[int] | None = None, **kwargs: Any) -> None:
        self.bundle = str(bundle)
        self.tactile_scale = float(tactile_scale)
        self.orientation_scale = float(orientation_scale)
        kwargs["net_arch"] = {"pi": [], "vf": list(critic_arch or [64, 64])}
        kwargs.setdefault("log_std_init", -3.0)
        if tuple(action_space.shape) != (1,):
            raise ValueError(f"action_space {action_space}; allowed: Box of shape (1,) "
                             "(coupling='roll')")
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = PMNNHead(load_pmnns(self.bundle), tactile_scale=self.tactile_scale,
                                   orientation_scale=self.orientation_scale)
        # the optimiser must hold the PMNN's parameters, not the replaced linear layer's
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1),
                                              **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(bundle=self.bundle, tactile_scale=self.tactile_scale,
                    orientation_scale=self.orientation_scale,
                    critic_arch=list(self.net_arch["vf"]))
        data.pop("net_arch", None)
        return data

    def actor_parameters(self) -> list[Any]:
        """The actor's trainable parameters (the PMNN weights and ``log_std``)."""
        return [*self.action_net.parameters(), self.log_std]

    def to_coupling_policy(self, env: Any) -> CouplingPolicy:
        """The current actor mean as a ``CouplingPolicy`` (float32 weights, as trained ones)."""
        return CouplingPolicy(self.action_net.to_models(load_pmnns(self.bundle)), env)


class ActorWarmup(BaseCallback):
    """Freeze the actor for the first ``rollouts`` rollouts (the critic learns first)."""

    def __init__(self, rollouts: int) -> None:
        super().__init__(verbose=0)
        self.rollouts = int(rollouts)
        self.seen = 0

    def _set(self, trainable: bool) -> None:
        for p in self.model.policy.actor_parameters():
            p.requires_grad_(trainable)

    def _on_training_start(self) -> None:
        self._set(self.seen >= self.rollouts)

    def _on_rollout_end(self) -> None:
        # called before the update of this rollout
        self.seen += 1
        self._set(self.seen > self.rollouts)

    def _on_step(self) -> bool:
        return True


class _FineTunedFactory:
    """Curve factory: the current PPO actor mean as a CouplingPolicy (deterministic)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def __call__(self, env: Any) -> CouplingPolicy:
        return self.model.policy.to_coupling_policy(env)


def build_ppo_pmnn(env: Any, hp: dict[str, Any], bundle: str | Path, *, seed: int,
                   tensorboard_log: str | None = None) -> Any:
    """A new PPO model whose actor mean is the PMNN of ``bundle``.

    Parameters
    ----------
    env : gymnasium.Env
        A step-wise scraping env (its scales go to the PMNN head).
    hp : dict
        The ``ppo_pmnn`` hyperparameters.
    bundle : path-like
        The ``CouplingPolicy`` bundle.
    seed : int
    tensorboard_log : str, optional

    Returns
    -------
    stable_baselines3.PPO
    """
    from stable_baselines3 import PPO

    base = env.unwrapped
    kwargs = sb3_kwargs(hp)
    pk = dict(kwargs.pop("policy_kwargs", {}))
    pk.update(bundle=str(bundle), tactile_scale=base.tactile_scale,
              orientation_scale=base.orientation_scale)
    return PPO(PMNNActorCriticPolicy, env, policy_kwargs=pk, seed=int(seed), device="cpu",
               tensorboard_log=tensorboard_log, verbose=0, **kwargs)


def train_ppo_pmnn(ctx: RunContext) -> TrainOutput:
    """PPO fine-tuning of the demo PMNN at ``ctx.tilt_deg``; writes ``OUT/bundle``.

    Returns
    -------
    TrainOutput
        Its factory is ``feedback_models.closed_loop.bundle_factory(OUT/bundle)``.
    """
    if ctx.tilt_deg is None:
        raise ValueError("ppo_pmnn fine-tunes at one tilt; tilt_deg=None")
    bundle = ctx.require_pmnn()
    env = make_step_env(ctx.env_id, tilt_deg=ctx.tilt_deg)
    warm = int(ctx.hp.get("method", {}).get("critic_warmup_rollouts", 0))

    def build(e: Any) -> Any:
        return build_ppo_pmnn(e, ctx.hp, bundle, seed=ctx.seed, tensorboard_log=tb_dir(ctx))

    model, state = run_sb3(
        ctx, algo="ppo", env=env, build=build, curve_factory=_FineTunedFactory,
        curve_env_id=ctx.env_id, curve_tilts=[float(ctx.tilt_deg)], start_point=True,
        callbacks=[ActorWarmup(warm)])
    save_sb3(model, ctx.out_dir / "model.zip")
    out: Path = model.policy.to_coupling_policy(env).save(ctx.out_dir / "bundle")
    env.close()
    return TrainOutput(factory=bundle_factory(out), env_id=ctx.env_id,
                       episodes=state["episodes_total"], steps=state["steps"],
                       curve=state["curve"], extra={"train_wall_s": state["train_wall_s"],
                                                    "tilt_deg": float(ctx.tilt_deg)})
