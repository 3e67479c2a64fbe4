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

Version history
---------------
* v0: initial release (asm-envs 0.1).
* v0, asm-envs 0.2 (unreleased): the tactile calibration against the authors' real
  trial changes what the observations carry, at the same ids. The pinch now runs along
  the stroke/roll axis, so a board's roll twists the tool in the grasp; the electrode
  model gains torsion, a signed shear and a thin-film response, with gains, filter,
  noise and drift fitted to the real trial's statistics (``asm-envs fit-tactile``);
  the teacher's plan starts at the hand's rest pose, which removes primitive 1's
  0.19 m swing from the default skill. Old datasets and skills are stale.
* v1 (unreleased): issue 21's recalibration against both real robot trials. The
  blade sits 6 mm toward finger 0 (RF) in the adapter and the edge slides on the
  board with friction 0.02; the electrode model responds mainly to the contact's
  shear and torsion, the left sensor passes 0.23 of the right one's drive, and no
  electrode saturates within +-10 deg. RF6 now rises and leads, as on the robot.
  Observations, the default skill and every dataset of v0 are stale. New kwargs:
  ``randomize_sessions`` and ``session_expected_unrolls``.
* v2 (unreleased): issue 30, the robot's own grasp. The pinch runs across the stroke
  (world x) with RF at world -x and the fingers along the logged approach axis, 33.6
  deg below horizontal; the blade is centred and leaves the adapter along the
  approach; the edge friction is 0.3, inside its published range. The tactile model
  reads the contact loads averaged over each 100 Hz period, and the electrode model is
  refitted on this grasp with matched fingers and every knob inside its sourced range
  (:data:`asm_envs.sim.knob_ranges.TACTILE_KNOB_RANGES`).
  Observations, the default skill and every dataset of v1 are stale; the v1 ids are
  gone (``asm_envs.sim.scene.V1_GRASP`` and ``asm_envs.sim.tactile.V1_TACTILE`` rebuild
  the v1 simulator for ablations).
* v0, issue 21 (unreleased): the ``randomize_sessions`` keyword (session-level
  randomisation of the sensor and the grasp, :mod:`asm_envs.sim.session`); off by
  default, where every observation is as before. With it, ``dS`` is the deviation
  from the session's own ``S_expected`` (``session_expected_unrolls``, default 3).
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

_STEP_ENV = "asm_envs.envs.scraping:TiltBoardScrapingEnv"
_EPISODIC_ENV = "asm_envs.envs.episodic:TiltBoardScrapingEpisodicEnv"
#: The vector entry points (``gym.make_vec(id, n, vectorization_mode="vector_entry_point")``:
#: ``n`` envs in one process, ``asm_envs.envs.vector``), by entry point.
_VECTOR = {_STEP_ENV: "asm_envs.envs.vector:make_scraping_vector_env",
           _EPISODIC_ENV: "asm_envs.envs.vector:make_episodic_vector_env"}
#: Every env id: its entry point (a string, so nothing loads before ``gym.make``) and the
#: constructor kwargs that make the variant. One row per variant.
_ENTRY: dict[str, tuple[str, dict]] = {
    "asm_envs/TiltBoardScraping-v2": (_STEP_ENV, {}),
    "asm_envs/TiltBoardScrapingPrim2-v2": (_STEP_ENV, {"episode_primitives": (2,)}),
    "asm_envs/TiltBoardScrapingPrim3-v2": (_STEP_ENV, {"episode_primitives": (3,)}),
    "asm_envs/TiltBoardScrapingEpisodic-v2": (_EPISODIC_ENV, {}),
}
ENV_IDS = tuple(_ENTRY)


def _register_all() -> None:
    for env_id, (entry_point, kwargs) in _ENTRY.items():
        if env_id not in registry:  # importlib.reload must not raise
            # Episodes end by themselves (termination at skill completion), so no TimeLimit.
            register(id=env_id, entry_point=entry_point, kwargs=kwargs,
                     vector_entry_point=_VECTOR[entry_point])


_register_all()

__all__ = ["ENV_IDS", "__version__"]
