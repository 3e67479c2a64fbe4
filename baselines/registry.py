"""The methods of :mod:`baselines`: name -> how it trains and where it is evaluated.

=============  ==========  ====================================================  =========
name           kind        what                                                  module
=============  ==========  ====================================================  =========
ppo            scratch     SB3 PPO on TiltBoardScraping-v0, tilt ~ U(2.5, 10)    scratch
sac            scratch     SB3 SAC, same                                          scratch
ppo_prim3      scratch     SB3 PPO on TiltBoardScrapingPrim3-v0                   scratch
sac_prim3      scratch     SB3 SAC on TiltBoardScrapingPrim3-v0                   scratch
cmaes          per_tilt    CMA-ES on the 50 kernel weights (Episodic-v0)          episodic
pi2            per_tilt    PI-BB on the 50 kernel weights (Episodic-v0)           episodic
pmnn           reference   the demo PMNN, 0 env episodes                          pmnn
ppo_pmnn       finetune    PPO with the PMNN as the actor's mean                  ppo_pmnn
residual_sac   finetune    SAC residual on the PMNN                               residual_sac
pi2_retrain    finetune    PI2 on the open-loop-equivalent DMP + PMNN retraining  retrain_loop
=============  ==========  ====================================================  =========
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .common import RunContext, TrainOutput

__all__ = ["KINDS", "METHODS", "Method", "get_method"]

KINDS = ("scratch", "per_tilt", "reference", "finetune")


@dataclass(frozen=True)
class Method:
    """One method.

    Attributes
    ----------
    name : str
    kind : {"scratch", "per_tilt", "reference", "finetune"}
        ``scratch``: trained on the training range, evaluated on trained and unseen tilts;
        ``per_tilt``: one run per tilt; ``reference``: no training; ``finetune``: one run
        per novel tilt, from the demo PMNN.
    description : str
    train : callable
        ``train(ctx: RunContext) -> TrainOutput``.
    needs_pmnn : bool
        Needs the demo PMNN bundle.
    """

    name: str
    kind: str
    description: str
    train: Callable[[RunContext], TrainOutput]
    needs_pmnn: bool = False


def _ppo(ctx: RunContext) -> TrainOutput:
    from .scratch import train_scratch

    return train_scratch(ctx, "ppo")


def _sac(ctx: RunContext) -> TrainOutput:
    from .scratch import train_scratch

    return train_scratch(ctx, "sac")


def _cmaes(ctx: RunContext) -> TrainOutput:
    from .episodic import train_cmaes

    return train_cmaes(ctx)


def _pi2(ctx: RunContext) -> TrainOutput:
    from .episodic import train_pi2_bb

    return train_pi2_bb(ctx)


def _pmnn(ctx: RunContext) -> TrainOutput:
    from feedback_models.closed_loop import bundle_factory

    return TrainOutput(factory=bundle_factory(ctx.require_pmnn()), env_id=ctx.env_id,
                       episodes=0, steps=0)


def _ppo_pmnn(ctx: RunContext) -> TrainOutput:
    from .ppo_pmnn import train_ppo_pmnn

    return train_ppo_pmnn(ctx)


def _residual_sac(ctx: RunContext) -> TrainOutput:
    from .residual_sac import train_residual_sac

    return train_residual_sac(ctx)


def _pi2_retrain(ctx: RunContext) -> TrainOutput:
    from .retrain_loop import train_pi2_retrain

    return train_pi2_retrain(ctx)


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("ppo", "scratch", "SB3 PPO from scratch, TiltBoardScraping-v0", _ppo),
    Method("sac", "scratch", "SB3 SAC from scratch, TiltBoardScraping-v0", _sac),
    Method("ppo_prim3", "scratch", "SB3 PPO from scratch, TiltBoardScrapingPrim3-v0", _ppo),
    Method("sac_prim3", "scratch", "SB3 SAC from scratch, TiltBoardScrapingPrim3-v0", _sac),
    Method("cmaes", "per_tilt", "CMA-ES on the kernel weights, per tilt (Episodic-v0)",
           _cmaes),
    Method("pi2", "per_tilt", "PI-BB on the kernel weights, per tilt (Episodic-v0)", _pi2),
    Method("pmnn", "reference", "PMNN-100 from demos (0 env episodes)", _pmnn, True),
    Method("ppo_pmnn", "finetune", "PPO fine-tuning of the PMNN (SB3 actor)", _ppo_pmnn,
           True),
    Method("residual_sac", "finetune", "residual SAC on the PMNN", _residual_sac, True),
    Method("pi2_retrain", "finetune", "PI2 + PMNN retraining loop (arXiv 2007.00450)",
           _pi2_retrain, True),
)}


def get_method(name: str) -> Method:
    """The method ``name``.

    Raises
    ------
    ValueError
        If there is no such method.
    """
    if name not in METHODS:
        raise ValueError(f"method={name!r} is not a method; allowed: {tuple(METHODS)}")
    return METHODS[name]
