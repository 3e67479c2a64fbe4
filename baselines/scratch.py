"""RL from scratch: SB3 PPO and SAC on ``TiltBoardScraping-v2`` and ``...Prim3-v0``.

The tilt of every training episode is drawn uniformly from the training range (2.5-10 deg
by default), so the policy must read the tilt from touch, as the PMNN does.
"""

from __future__ import annotations

from typing import Any

from .common import RunContext, SB3Factory, TrainOutput, make_step_env, sb3_class
from .config import check_sac_kwargs, sb3_kwargs
from .sb3_run import run_sb3, save_sb3, tb_dir

__all__ = ["train_ppo", "train_sac", "train_scratch"]


def train_scratch(ctx: RunContext, algo: str) -> TrainOutput:
    """Train SB3 ``algo`` ("ppo" or "sac") from scratch on ``ctx.env_id``.

    Parameters
    ----------
    ctx : RunContext
        ``hp`` holds the SB3 kwargs (``policy``, ``policy_kwargs``, ...).
    algo : {"ppo", "sac"}

    Returns
    -------
    TrainOutput
        The factory loads ``model.zip`` with SB3's ``load``.
    """
    cls = sb3_class(algo)
    env = make_step_env(ctx.env_id, train_range_deg=ctx.train_range_deg)
    kwargs = sb3_kwargs(ctx.hp)
    if algo == "sac":
        check_sac_kwargs(ctx.method, kwargs)

    def build(e: Any) -> Any:
        return cls(ctx.hp.get("policy", "MlpPolicy"), e, seed=int(ctx.seed), device="cpu",
                   tensorboard_log=tb_dir(ctx), verbose=0, **kwargs)

    model, state = run_sb3(
        ctx, algo=algo, env=env, build=build, curve_factory=lambda m: (lambda _env: m),
        curve_env_id=ctx.env_id, curve_tilts=list(ctx.curve_tilts), start_point=False)
    path = ctx.out_dir / "model.zip"
    save_sb3(model, path)
    env.close()
    return TrainOutput(factory=SB3Factory(str(path), algo), env_id=ctx.env_id,
                       episodes=state["episodes_total"], steps=state["steps"],
                       curve=state["curve"], extra={"train_wall_s": state["train_wall_s"]})


def train_ppo(ctx: RunContext) -> TrainOutput:
    """:func:`train_scratch` with SB3 PPO (the ``ppo`` and ``ppo_prim3`` methods)."""
    return train_scratch(ctx, "ppo")


def train_sac(ctx: RunContext) -> TrainOutput:
    """:func:`train_scratch` with SB3 SAC (the ``sac`` and ``sac_prim3`` methods)."""
    return train_scratch(ctx, "sac")
