"""Lost-tool detection (issue 14, failure 5 and item 5).

Failure 5: with ``orientation_scale = 1e4`` (accepted) random actions slipped the tool
26.9 m out of the grasp, and the episode still ended ``terminated=True,
sim_unstable=False``. Now the scale is bounded (a half turn per unit action), and a legal
configuration that still loses the tool is truncated with ``info["tool_lost"] = True``;
``info["tool_slip_mm"]`` is reported every step, and demos carry the same check.
"""

from __future__ import annotations

import numpy as np
import pytest

from asm_envs.demos.collect import run_episode
from asm_envs.demos.demonstrator import DemonstratorConfig, nominal_trajectory
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.envs import NominalPolicy, TiltBoardScrapingEnv
from asm_envs.errors import ConfigError
from asm_envs.sim import ScrapingSim
from asm_envs.sim.simulator import TOOL_LOST_SLIP_MM


def _square_wave(n_act: int, step: int, period: int = 50) -> np.ndarray:
    """Bang-bang action: +-1 on every dim, switching every ``period`` steps."""
    return np.full(n_act, 1.0 if (step // period) % 2 else -1.0, dtype=np.float32)


def test_failure5_huge_orientation_scale_is_rejected() -> None:
    """Failure 5's configuration is no longer accepted: the error names the bound."""
    with pytest.raises(ConfigError, match=r"orientation_scale=10000.0 is out of range; "
                                          r"allowed: \(0.0, 490.8"):
        TiltBoardScrapingEnv(orientation_scale=1e4)
    with pytest.raises(ConfigError, match=r"position_scale=100.0 is out of range"):
        TiltBoardScrapingEnv(coupling="pose", position_scale=100.0)


def test_legal_config_that_loses_the_tool_is_truncated() -> None:
    """A legal scale and an adversarial (bang-bang) action sequence shake the tool out.

    Before: no ``tool_slip_mm``/``tool_lost`` in ``info``, and the episode went on with an
    empty hand (the slip reaches several cm) to end ``terminated=True``.
    """
    env = TiltBoardScrapingEnv(coupling="pose", position_scale=5.0, episode_primitives=(2, 3))
    _, info = env.reset(seed=0, options={"roll_deg": 20.0})
    assert info["tool_lost"] is False and 0.0 <= info["tool_slip_mm"] < 2.0
    slips = []
    for k in range(2000):
        obs, reward, terminated, truncated, info = env.step(_square_wave(6, k))
        slips.append(info["tool_slip_mm"])
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert info["tool_lost"] is True and not info["sim_unstable"] and not info["is_success"]
    assert info["tool_slip_mm"] > TOOL_LOST_SLIP_MM
    assert np.isfinite(obs).all() and np.isfinite(reward)
    assert np.all(np.diff(slips) >= 0)  # the largest slip so far, reported every step
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(6, np.float32))
    env.close()


def test_threshold_is_a_kwarg_and_normal_episodes_keep_the_tool() -> None:
    """Every step reports the slip; the threshold decides; a nominal episode keeps it."""
    strict = TiltBoardScrapingEnv(episode_primitives=(2,), tool_lost_mm=0.05)
    normal = TiltBoardScrapingEnv(episode_primitives=(2,))
    assert normal.tool_lost_mm == TOOL_LOST_SLIP_MM == 20.0
    for env in (strict, normal):
        _, info = env.reset(seed=1, options={"roll_deg": 5.0})
        policy = NominalPolicy(env)
        while True:
            _, _, terminated, truncated, info = env.step(policy())
            assert {"tool_slip_mm", "tool_lost"} <= set(info)
            assert info["tool_lost"] == (info["tool_slip_mm"] > env.tool_lost_mm)
            if terminated or truncated:
                break
        env.close()
        if env is strict:  # the 0.6 mm of a normal episode exceed 0.05 mm
            assert truncated and info["tool_lost"]
        else:
            assert terminated and not truncated and not info["tool_lost"]
            assert info["tool_slip_mm"] < 2.0
    for bad in (0.0, -1.0, float("nan"), "20"):
        with pytest.raises(ConfigError, match="tool_lost_mm="):
            TiltBoardScrapingEnv(tool_lost_mm=bad)


def test_demo_metrics_carry_the_slip_and_flag_a_lost_tool() -> None:
    """``Demo.metrics`` has a ``tool_slip_mm`` column and ``Demo.tool_lost`` the check."""
    sim = ScrapingSim()
    plan = nominal_trajectory(sim.geometry, sim.dt, DemonstratorConfig())
    kept = run_episode(sim, plan, roll_deg=5.0, seed=3)
    lost = run_episode(sim, plan, roll_deg=5.0, seed=3, tool_lost_mm=0.05)
    assert kept.metrics.shape[1] == len(METRIC_NAMES) and "tool_slip_mm" in METRIC_NAMES
    slip = kept.metric("tool_slip_mm")
    assert np.all(np.diff(slip) >= 0) and slip[-1] <= kept.grasp_slip * 1e3
    assert not kept.tool_lost and kept.grasp_slip * 1e3 < 2.0
    assert lost.tool_lost and not lost.sim_unstable
    np.testing.assert_array_equal(lost.metrics, kept.metrics)  # only the flag differs
    with pytest.raises(ConfigError, match="tool_lost_mm"):
        run_episode(sim, plan, roll_deg=5.0, seed=3, tool_lost_mm=float("inf"))
