"""The scraping task through DeepMind's ``dm_env`` interface (for dm_control users).

:func:`load` returns a :class:`dm_env.Environment` that owns one Gymnasium env made with
``gymnasium.make`` from the same id and keyword arguments, so the simulator, the skill,
the reward and the episode end are the Gymnasium env's own: there is one implementation of
the task, and this module only translates the interface::

    import numpy as np
    from asm_envs import dm_control

    env = dm_control.load(seed=0, roll_deg=5.0)      # asm_envs/TiltBoardScraping-v2
    ts = env.reset()                                 # StepType.FIRST
    while not ts.last():
        ts = env.step(np.zeros(env.action_spec().shape, np.float32))
    env.gym_info["is_success"]                       # the Gymnasium info of that step
    env.close()

``dm_env`` comes with ``dm-control``. ``import asm_envs`` imports neither; importing this
module imports ``dm_env`` only (not ``dm_control`` or its MuJoCo bindings).

Interface mapping
-----------------
===========================================  =============================================
Gymnasium                                    dm_env
===========================================  =============================================
``reset()`` -> ``obs, info``                 ``dm_env.restart(obs)`` (reward, discount None)
``step(a)``, neither flag                    ``dm_env.transition(r, obs)``, discount 1.0
``step(a)``, ``terminated``                  ``dm_env.termination(r, obs)``, discount 0.0
``step(a)``, ``truncated`` only              ``dm_env.truncation(r, obs)``, discount 1.0
``observation_space`` (``Box`` / ``Dict``)   ``observation_spec()``: ``BoundedArray`` / dict
``action_space`` (``Box``)                   ``action_spec()``: ``BoundedArray``
``info``                                     :attr:`ScrapingEnvironment.gym_info`
===========================================  =============================================

The scraping envs terminate when the skill's last primitive of the episode completes and
truncate only when the physics diverges (``info["sim_unstable"]``), or at
``max_episode_steps`` if that ``gymnasium.make`` argument is given. As ``dm_env``
requires, a ``step`` before any ``reset`` or after a LAST step ignores its action and
starts a new episode (it returns the FIRST step).

Seeding
-------
``dm_env.Environment.reset`` takes no seed, so the seed is given once, to :func:`load`,
and follows Gymnasium's convention: the first episode resets the Gymnasium env with
``reset(seed=seed)`` and every later episode with ``reset()``, which continues the
env's own ``np_random`` stream (it draws the board tilt and the simulator's noise seed of
each episode). Two environments loaded with the same seed and fed the same actions
therefore give identical trajectories, episode after episode, and episode ``k`` equals
episode ``k`` of ``gymnasium.make(env_id, **kwargs)`` reset with ``seed`` once. With
``seed=None`` the first reset draws fresh OS entropy (not reproducible).

This folder is the top floor of the package (``docs/architecture.md``, section "Floors"):
``environment.py`` holds the translation; the envs are reached only through
``gymnasium.make``.
"""

from asm_envs.dm_control.environment import DEFAULT_ENV_ID as DEFAULT_ENV_ID
from asm_envs.dm_control.environment import ScrapingEnvironment, load, spec_from_space

__all__ = ["ScrapingEnvironment", "load", "spec_from_space"]
