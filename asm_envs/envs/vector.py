"""Many scraping envs in one process: the ``vector_entry_point`` of every scraping id.

``gym.make_vec(id, n, vectorization_mode="vector_entry_point")`` builds a
:class:`ScrapingVectorEnv`: ``n`` envs of the id, each with its own simulator (its own
``MjData``), stepped in one process, one after the other by default.

``threads=2`` steps the envs on a pool of threads. MuJoCo releases the GIL inside
``mj_step`` (two threads of raw ``mj_step`` loops ran 1.93x one), but the Python between
two ``mj_step`` calls holds it, and handing it over costs about what it saves: in three
back-to-back rounds on 2 cores (load 0.35-0.45, issue 32), 2 envs ran 3232-4770 env steps/s
in one thread and 2729-3399 on two (0.57-1.05x), with the GIL's switch interval at 5 ms,
0.5 ms or 50 us alike; a thread pool's round trip alone costs about 70 us per step. An
``AsyncVectorEnv`` of 2 worker processes ran 2577-4024 in the same rounds. Threads pay
only once the control loop between two ``mj_step`` calls is compiled (issue 32, open).
The results do not depend on the thread count: every env is stepped by exactly one thread
per step, and the batch is assembled in env order afterwards (``tests/test_envs_vector.py``
checks both counts against ``SyncVectorEnv`` bit for bit).

Semantics are :class:`gymnasium.vector.SyncVectorEnv`'s: next-step autoreset (the step
after an episode ends resets that env and returns its first observation with zero reward),
``reset(seed=s)`` seeds env ``i`` with ``s + i``, and the infos are batched with the
``_key`` masks of :meth:`gymnasium.vector.VectorEnv._add_info`. The episodic id's vector
env is how CMA-ES or PI² score a population in one call: one row of actions per member.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space, concatenate, create_empty_array, iterate

from asm_envs._checks import check_int
from asm_envs.envs.episodic import TiltBoardScrapingEpisodicEnv
from asm_envs.envs.scraping import TiltBoardScrapingEnv

__all__ = ["ScrapingVectorEnv", "make_episodic_vector_env", "make_scraping_vector_env"]


class ScrapingVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` scraping envs stepped by threads in one process.

    Parameters
    ----------
    env_fns : sequence of callables
        One constructor per env (each returns a scraping env).
    threads : int
        Worker threads, >= 1 (default 1: the envs one after the other in the caller's
        thread; 2 measured no faster, see the module docstring).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], *, threads: int = 1
                 ) -> None:
        if len(env_fns) < 1:
            raise ValueError("env_fns is empty; a vector env needs at least one env")
        self.envs = [fn() for fn in env_fns]
        self.num_envs = len(self.envs)
        first = self.envs[0]
        self.metadata = {**first.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.render_mode = first.render_mode
        self.spec = first.spec
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.threads = check_int("threads", threads, 1)
        self._pool = (ThreadPoolExecutor(self.threads, thread_name_prefix="asm_envs_vec")
                      if self.threads > 1 else None)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._obs: Any = create_empty_array(self.single_observation_space, self.num_envs)
        self._rewards = np.zeros(self.num_envs, dtype=np.float64)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)

    def _map(self, fn: Callable[[int], Any]) -> list[Any]:
        """``fn(i)`` for every env index, on the pool; results in env order."""
        if self._pool is None:
            return [fn(i) for i in range(self.num_envs)]
        return list(self._pool.map(fn, range(self.num_envs)))

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset every env; ``seed`` int gives env ``i`` the seed ``seed + i``."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed has {len(seeds)} entries; expected {self.num_envs}")
        results = self._map(lambda i: self.envs[i].reset(seed=seeds[i], options=options))
        infos: dict[str, Any] = {}
        for i, (_, info) in enumerate(results):
            infos = self._add_info(infos, info, i)
        self._autoreset[:] = False
        self._obs = concatenate(self.single_observation_space, [o for o, _ in results],
                                self._obs)
        return self._obs.copy() if isinstance(self._obs, np.ndarray) else self._obs, infos

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """Step every env with its row of ``actions`` (next-step autoreset)."""
        rows = list(iterate(self.action_space, actions))
        if len(rows) != self.num_envs:
            raise ValueError(f"actions hold {len(rows)} rows; expected {self.num_envs}")
        autoreset = self._autoreset.copy()

        def one(i: int) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
            env = self.envs[i]
            if autoreset[i]:
                obs, info = env.reset()
                return obs, 0.0, False, False, info
            return env.step(rows[i])

        results = self._map(one)
        infos: dict[str, Any] = {}
        for i, (_, reward, terminated, truncated, info) in enumerate(results):
            self._rewards[i] = reward
            self._terminations[i] = terminated
            self._truncations[i] = truncated
            infos = self._add_info(infos, info, i)
        self._autoreset = np.logical_or(self._terminations, self._truncations)
        self._obs = concatenate(self.single_observation_space, [r[0] for r in results],
                                self._obs)
        obs = self._obs.copy() if isinstance(self._obs, np.ndarray) else self._obs
        return (obs, self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def render(self) -> tuple[Any, ...] | None:
        """Every env's frame (``render_mode="rgb_array"``), in env order."""
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        """Close the envs and stop the threads."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self.envs:
            env.close()


def _vector_env(env_class: type[gym.Env], num_envs: int, threads: int,
                kwargs: dict[str, Any]) -> ScrapingVectorEnv:
    n = check_int("num_envs", num_envs, 1)
    kwargs.pop("max_episode_steps", None)  # the ids have none; episodes end by themselves
    return ScrapingVectorEnv([lambda: env_class(**kwargs) for _ in range(n)],
                             threads=threads)


def make_scraping_vector_env(num_envs: int = 1, *, threads: int = 1,
                             **kwargs: Any) -> ScrapingVectorEnv:
    """The ``vector_entry_point`` of the step-wise ids: ``num_envs``
    :class:`~asm_envs.envs.scraping.TiltBoardScrapingEnv` with ``kwargs``."""
    return _vector_env(TiltBoardScrapingEnv, num_envs, threads, kwargs)


def make_episodic_vector_env(num_envs: int = 1, *, threads: int = 1,
                             **kwargs: Any) -> ScrapingVectorEnv:
    """The ``vector_entry_point`` of ``TiltBoardScrapingEpisodic``: a population's rollouts
    in one call, one row of kernel weights per member."""
    return _vector_env(TiltBoardScrapingEpisodicEnv, num_envs, threads, kwargs)
