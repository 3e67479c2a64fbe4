"""The PPO bound of ``asm-envs bench env`` (issue 32, item 5): its two ingredients."""

from __future__ import annotations

import gymnasium as gym
import mujoco
from gymnasium.utils.env_checker import check_env

from baselines.env_speed import NoOpScrapingEnv, physics_s_per_step


def test_the_no_op_env_has_our_spaces_and_episode_length_and_passes_the_env_checker():
    like = gym.make("asm_envs/TiltBoardScrapingPrim3-v2")
    env = NoOpScrapingEnv(like, 7)
    assert env.observation_space == like.observation_space
    assert env.action_space == like.action_space
    like.close()
    check_env(env, skip_render_check=True)
    env.reset(seed=0)
    ends = [env.step(env.action_space.sample())[2] for _ in range(7)]
    assert ends == [False] * 6 + [True]


def test_physics_per_step_counts_the_resets_lead_in_too():
    per_step, episode_steps = physics_s_per_step(1, seed=0)
    # a Prim3 episode is about 354 env steps of 3 control steps of 2 substeps of ~25 us;
    # its reset runs primitive 2 (about as many steps again) inside the same timer
    assert 300 < episode_steps < 420
    assert 6 * 5e-6 < per_step < 6 * 5e-4
    env = gym.make("asm_envs/TiltBoardScrapingPrim3-v2")
    inner = env.unwrapped
    env.reset(seed=1)
    after_reset = float(inner.sim.data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)
    env.close()
    assert after_reset > 0.0  # the lead-in's physics is on the timer the bound reads
