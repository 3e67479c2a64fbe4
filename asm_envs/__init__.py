"""asm-envs: tilted-board scraping environments for learning sensor feedback models.

Importing the package registers the Gymnasium ids below; it builds no model,
imports no torch and starts no renderer (the env modules load on ``gym.make``)::

    import gymnasium as gym
    import asm_envs

    gym.register_envs(asm_envs)  # optional; keeps linters from flagging the import
    env = gym.make("asm_envs/TiltBoardScraping-v2")

or, with no prior import: ``gym.make("asm_envs:asm_envs/TiltBoardScraping-v2")``.

Ids
---
``asm_envs/TiltBoardScraping-v2``
    The whole skill (primitives 1, 2, 3); roll coupling in primitives 2 and 3.
``asm_envs/TiltBoardScrapingPrim2-v2``, ``asm_envs/TiltBoardScrapingPrim3-v2``
    One primitive per episode, starting where the previous ones leave the robot.
``asm_envs/TiltBoardScrapingEpisodic-v2``
    One-step episodes; the action is the coupling-term weights over the phase kernels.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

_STEP_ENV = "asm_envs.envs.scraping:TiltBoardScrapingEnv"
#: Every env id: its entry point (a string, so nothing loads before ``gym.make``) and the
#: constructor kwargs that make the variant. One row per variant.
_ENTRY: dict[str, tuple[str, dict]] = {
    "asm_envs/TiltBoardScraping-v2": (_STEP_ENV, {}),
    "asm_envs/TiltBoardScrapingPrim2-v2": (_STEP_ENV, {"episode_primitives": (2,)}),
    "asm_envs/TiltBoardScrapingPrim3-v2": (_STEP_ENV, {"episode_primitives": (3,)}),
    "asm_envs/TiltBoardScrapingEpisodic-v2": (
        "asm_envs.envs.episodic:TiltBoardScrapingEpisodicEnv", {}),
}
ENV_IDS = tuple(_ENTRY)


def _register_all() -> None:
    for env_id, (entry_point, kwargs) in _ENTRY.items():
        if env_id not in registry:  # importlib.reload must not raise
            # Episodes end by themselves (termination at skill completion), so no TimeLimit.
            register(id=env_id, entry_point=entry_point, kwargs=kwargs)


_register_all()

__all__ = ["ENV_IDS", "__version__"]
