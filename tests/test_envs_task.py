"""``ScrapingTask``: the env's spaces, units, observation and reward without a simulator."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.envs.policies import KernelWeightsPolicy, NominalPolicy
from asm_envs.envs.task import ScrapingTask, task_of
from asm_envs.sim import ScrapingSim
from asm_envs.skills import load_default_skill

MAIN = "asm_envs/TiltBoardScraping-v2"


@pytest.fixture(scope="module")
def env():
    e = gym.make(MAIN)
    yield e
    e.close()


def test_the_task_needs_no_simulator(monkeypatch):
    def no_sim(*args, **kwargs):
        raise AssertionError("the task built a simulator")

    monkeypatch.setattr(ScrapingSim, "__init__", no_sim)
    monkeypatch.setattr(mujoco, "MjModel", None)  # nor any MuJoCo model
    task = ScrapingTask()
    assert task.observation_space.shape == (43,) and task.n_channels == 38
    assert task.action_space.shape == (1,)


def test_the_env_is_a_shell_around_its_task(env):
    task = env.unwrapped.task
    assert task_of(env) is task and task_of(env.unwrapped) is task and task_of(task) is task
    alone = ScrapingTask(load_default_skill())
    assert alone.observation_space == env.observation_space
    assert alone.action_space == env.action_space
    u = env.unwrapped
    for name in ("skill", "episode_primitives", "coupled_primitives", "coupling", "obs_mode",
                 "tactile_scale", "orientation_scale", "position_scale", "weights",
                 "success_paint_fraction", "success_misalignment_deg", "u_min"):
        assert getattr(u, name) == getattr(task, name), name
    with pytest.raises(TypeError, match="ScrapingTask"):
        task_of(object())


def test_conversions_give_hand_computed_values(env):
    """The task's units against the class docstring's formulas, worked out here by hand.

    The env only forwards to its task, so comparing the two would compare a function
    with itself; the values come from the skill's tables and the documented constants:
    ``dS / 100`` counts per unit, the closed-form phase of the canonical system, roll at
    60 rad per unit of action on the world-y rotation (entry 4 of the coupling), and the
    reward weights 10, 1, 0.2 and 0.1 with ``dt = 0.01`` s.
    """
    skill = load_default_skill()
    task = ScrapingTask(skill)
    tac = (np.arange(38) * 37) % 4096
    prim2 = skill.primitives[1]
    t = 7 * 0.01  # the 8th 100 Hz sample of primitive 2
    w = 0.5 * prim2.canonical.alpha_u / prim2.tau
    p, u = (1 + w * t) * np.exp(-w * t), -prim2.tau * w * w * t * np.exp(-w * t)
    want = np.r_[(tac - skill.expected_tactile(2)[7]) / 100.0, p, u, 0.0, 1.0, 0.0]
    got = task.observation_from_tactile(tac, 2, 7)
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6)  # float32 of the formula
    np.testing.assert_allclose(task.coupling_from_action([0.37]),
                               [0, 0, 0, 0, 0.37 * 60.0, 0], rtol=1e-15)
    np.testing.assert_allclose(task.coupling_from_action([-1.5]), [0, 0, 0, 0, -60.0, 0])
    c = np.array([0.01, 0.02, 0.03, 0.4, 5.0, -0.6])
    np.testing.assert_allclose(task.action_from_coupling(c), [5.0 / 60.0], rtol=1e-7)
    assert task.coupling_term([0.37], 2) == pytest.approx([0, 0, 0, 0, 0.37 * 60.0, 0])
    assert task.coupling_term([0.37], 1) == [0.0] * 6  # primitive 1 is not coupled
    assert task.reward_terms(0.01, 0.5, 3.0, [0.3], 3) == pytest.approx(
        (10 * 0.01, 1 * 0.5 * 0.01, -0.2 * 3.0 * 0.01, -0.1 * 0.3 ** 2 * 0.01), rel=1e-12)
    # primitive 1 is in the air and uncoupled: only the paint term counts
    assert task.reward_terms(0.01, 0.5, 3.0, [0.3], 1) == pytest.approx((0.1, 0, 0, 0))
    assert task.clip_action([1.5]) == ([1.0], 1)
    with pytest.raises(ValueError, match="action"):
        task.clip_action([np.nan])
    with pytest.raises(ValueError, match="action.shape"):
        task.clip_action([0.1, 0.2])
    # and the env gives the task's values (it forwards them; see the shell test above)
    u_env = env.unwrapped
    np.testing.assert_array_equal(u_env.observation_from_tactile(tac, 2, 7), got)
    assert u_env.reward_terms(0.01, 0.5, 3.0, [0.3], 3) == task.reward_terms(
        0.01, 0.5, 3.0, [0.3], 3)


def test_info_carries_the_applied_coupling_and_ds(env):
    task = env.unwrapped.task
    obs, info = env.reset(seed=3, options={"roll_deg": 5.0})
    np.testing.assert_array_equal(info["dS"], task.decode_observation(obs)[0])
    rng = np.random.default_rng(0)
    for _ in range(400):  # into primitive 2 (coupled)
        a = rng.uniform(-1.2, 1.2, 1).astype(np.float32)
        obs, _, _, _, info = env.step(a)
        want = task.coupling_from_action(a) if info["primitive"] in task.coupled_primitives \
            else np.zeros(6)
        np.testing.assert_array_equal(info["coupling"], want)
        np.testing.assert_array_equal(info["dS"], task.decode_observation(obs)[0])
    assert info["primitive"] == 2 and info["coupling"][4] != 0.0


def test_policies_take_the_task(env):
    task = env.unwrapped.task
    w = np.random.default_rng(3).uniform(-0.3, 0.3, 50).astype(np.float32)
    obs, info = env.reset(seed=0)
    by_env, by_task = KernelWeightsPolicy(w, env), KernelWeightsPolicy(w, task)
    for _ in range(300):
        a = by_env(obs)
        np.testing.assert_array_equal(a, by_task(obs))
        obs, *_ = env.step(a)
    np.testing.assert_array_equal(NominalPolicy(task)(obs), np.zeros(1, np.float32))


def test_the_task_checks_its_knobs():
    with pytest.raises(ValueError, match="coupling"):
        ScrapingTask(coupling="yaw")
    with pytest.raises(ValueError, match="n_channels"):
        ScrapingTask(n_channels=4)  # the shipped skill has 38 channels
    with pytest.raises(ValueError, match="episode_primitives"):
        ScrapingTask(episode_primitives=(1, 3))
