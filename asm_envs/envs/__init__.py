"""Gymnasium envs of the tilted-board scraping task (registered in :mod:`asm_envs`).

Public API
----------
TiltBoardScrapingEnv
    Step-wise env: coupling-term actions at 100 Hz (ids ``asm_envs/TiltBoardScraping-v2``,
    ``...Prim2-v2``, ``...Prim3-v2``).
TiltBoardScrapingEpisodicEnv
    One-step episodic variant (``asm_envs/TiltBoardScrapingEpisodic-v2``).
ScrapingTask, task_of
    The task without MuJoCo: spaces, observation and action units, reward, success
    (``env.unwrapped.task``; :func:`task_of` finds an env's).
NominalPolicy, OraclePolicy, make_policy
    Reference policies.
"""

from asm_envs.envs.config import TiltDistribution
from asm_envs.envs.episodic import TiltBoardScrapingEpisodicEnv  # noqa: F401
from asm_envs.envs.policies import NominalPolicy, OraclePolicy, make_policy
from asm_envs.envs.scraping import TiltBoardScrapingEnv
from asm_envs.envs.task import ScrapingTask, task_of

__all__ = [
    "NominalPolicy",
    "OraclePolicy",
    "ScrapingTask",
    "TiltBoardScrapingEnv",
    "TiltBoardScrapingEpisodicEnv",
    "TiltDistribution",
    "make_policy",
    "task_of",
]
