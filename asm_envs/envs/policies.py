"""Reference policies of the scraping envs: ``nominal`` (no coupling) and ``oracle``.

Both are callables ``policy(obs, info=None) -> action`` bound to one env. The
oracle reads the env's privileged state (true tilt and misalignment), so it is
an upper reference for the learned feedback models, not a deployable policy.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NominalPolicy", "OraclePolicy", "make_policy"]


class NominalPolicy:
    """Zero coupling: the nominal skill, unadapted (the paper's baseline)."""

    def __init__(self, env) -> None:
        self.env = env.unwrapped
        self._zero = np.zeros(self.env.action_space.shape, dtype=np.float32)

    def __call__(self, obs=None, info=None) -> np.ndarray:
        return self._zero.copy()


class OraclePolicy:
    """Roll correction from the true tilt: feedforward plus PI on the true misalignment.

    In the coupled primitives the roll coupling term is ::

        C = a b (roll_board - g_off) + a b (kp e + ki int e dt),

    with ``e`` the true roll misalignment of the blade [rad] and ``g_off`` the
    roll of the DMP's evolving goal relative to its steady-state goal. The first
    term is what holds the DMP's orientation ``roll_board`` off the nominal one in
    steady state (``C = a b delta``, less what the goal still holds after a
    primitive hand-over); the feedback removes the residual from tracking and
    contact compliance. The feedforward ramps in over ``ramp_s`` after the skill's
    first coupled primitive starts (in skill time, so a Prim3 episode that starts
    after a corrected lead-in does not ramp again), so the grasp is not jerked.
    Other coupled dims stay 0.

    Parameters
    ----------
    env : TiltBoardScrapingEnv (or a wrapper of it)
    kp : float, default 1.0
        Proportional gain, relative to ``a b`` (dimensionless).
    ki : float, default 2.0
        Integral gain, relative to ``a b`` [1/s].
    ramp_s : float, default 0.3
        Feedforward ramp-in time [s].
    """

    def __init__(self, env, *, kp: float = 1.0, ki: float = 2.0, ramp_s: float = 0.3) -> None:
        self.env = env.unwrapped
        for name, v in (("kp", kp), ("ki", ki), ("ramp_s", ramp_s)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}={v!r} is out of range; allowed: finite >= 0")
        self.kp, self.ki, self.ramp_s = float(kp), float(ki), float(ramp_s)
        self._episode = -1
        self._zero = np.zeros(self.env.action_space.shape, dtype=np.float32)

    def reset(self) -> None:
        """Forget the integral (done automatically on a new episode)."""
        self._integral = 0.0

    def __call__(self, obs=None, info=None) -> np.ndarray:
        env = self.env
        if env.episode_id != self._episode:
            self._episode = env.episode_id
            self.reset()
        s = env.privileged_state()
        if not s["coupled"]:
            return self._zero.copy()
        quat = env.skill.primitives[s["primitive"] - 1].quat
        ab = quat.alpha * quat.beta
        e = s["misalignment"]
        ramp = 1.0 if self.ramp_s == 0 else min(1.0, s["time_coupled"] / self.ramp_s)
        c = np.zeros(6)
        c[4] = ab * (ramp * s["roll"] - s["goal_offset"][1]
                     + self.kp * e + self.ki * self._integral)
        self._integral += e * env.dt
        return np.clip(env.action_from_coupling(c), -1.0, 1.0)


def make_policy(name: str, env, **kwargs):
    """``"nominal"`` or ``"oracle"`` reference policy for ``env``."""
    if name == "nominal":
        return NominalPolicy(env, **kwargs)
    if name == "oracle":
        return OraclePolicy(env, **kwargs)
    raise ValueError(f"name={name!r} is not a reference policy; allowed: ('nominal', 'oracle')")
