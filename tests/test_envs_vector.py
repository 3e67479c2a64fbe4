"""The vector entry point: n scraping envs in one process, as SyncVectorEnv steps them.

Each comparison runs the same seeds and actions through ``gym.make_vec(...,
vectorization_mode="sync")`` and through the ids' ``vector_entry_point`` and asks for exact
equality of observations, rewards, terminations, truncations and infos, across an
autoreset, with one thread and with two.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.envs.vector import ScrapingVectorEnv
from asm_envs.errors import ConfigError

PRIM3 = "asm_envs/TiltBoardScrapingPrim3-v2"


def _rollout(venv: gym.vector.VectorEnv, n_steps: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    out = [venv.reset(seed=seed, options={"roll_deg": 7.5})]
    for _ in range(n_steps):
        out.append(venv.step(rng.uniform(-0.3, 0.3, venv.action_space.shape)
                             .astype(np.float32)))
    venv.close()
    return out


def _assert_same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for t, (x, y) in enumerate(zip(a, b, strict=True)):
        assert len(x) == len(y)
        for u, v in zip(x[:-1], y[:-1], strict=True):  # obs, (reward, terminated, truncated)
            np.testing.assert_array_equal(u, v, err_msg=f"step {t}")
        ia, ib = x[-1], y[-1]
        assert sorted(ia) == sorted(ib), t
        for key in ia:
            np.testing.assert_array_equal(np.asarray(ia[key]), np.asarray(ib[key]),
                                          err_msg=f"step {t}, info[{key!r}]")


@pytest.mark.parametrize("threads", [1, 2])
def test_the_vector_env_steps_as_sync_vector_env_bit_for_bit(threads):
    # 400 steps: every Prim3 episode ends (about 354 steps), so both envs autoreset once
    n = 400
    sync = _rollout(gym.make_vec(PRIM3, 2, vectorization_mode="sync"), n, seed=3)
    vec = gym.make_vec(PRIM3, 2, vectorization_mode="vector_entry_point", threads=threads)
    assert isinstance(vec.unwrapped, ScrapingVectorEnv) and vec.unwrapped.threads == threads
    ours = _rollout(vec, n, seed=3)
    _assert_same(sync, ours)
    ends = np.array([s[2] | s[3] for s in ours[1:]])
    assert ends.any(axis=0).all(), "no env reached its episode's end"


def test_the_episodic_vector_env_scores_a_population_in_one_call():
    rng = np.random.default_rng(0)
    single = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2")
    pop = rng.normal(0.0, 0.02, (3, *single.action_space.shape)).astype(np.float32)
    want = []
    for i, member in enumerate(pop):
        single.reset(seed=10 + i, options={"roll_deg": 5.0})
        want.append(single.step(member)[1])
    single.close()
    venv = gym.make_vec("asm_envs/TiltBoardScrapingEpisodic-v2", 3,
                        vectorization_mode="vector_entry_point", threads=2)
    venv.reset(seed=10, options={"roll_deg": 5.0})
    _, rewards, terminated, _, _ = venv.step(pop)
    venv.close()
    np.testing.assert_array_equal(rewards, np.array(want))
    assert terminated.all()


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigError, match="num_envs=0"):
        gym.make_vec(PRIM3, 0, vectorization_mode="vector_entry_point")
    with pytest.raises(ConfigError, match="threads=0"):
        gym.make_vec(PRIM3, 1, vectorization_mode="vector_entry_point", threads=0)
    venv = gym.make_vec(PRIM3, 2, vectorization_mode="vector_entry_point", threads=1)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="seed has 3 entries"):
        venv.reset(seed=[1, 2, 3])
    venv.close()
