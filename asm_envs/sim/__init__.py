"""MuJoCo scraping simulation: scene, controllers, tactile sensors and paint, facade.

The tactile sensor is chosen by the type of ``SimConfig.tactile``
(:mod:`asm_envs.sim.sensor`): the BioTac model (``TactileConfig``, the default) or the
trivial force sensor (``ForceSensorConfig``). :mod:`asm_envs.sim.session` draws a session
(electrode gains and resting values, finger sensitivity, grip, the tool's place in the
grasp) around a ``SimConfig`` (``sample_session``).

Importing this package builds no model and starts no renderer.
"""

from asm_envs.sim.controllers import (
    ForceControlConfig,
    PIForceController,
    PIRollTorqueController,
    RollControlConfig,
)
from asm_envs.sim.force_sensor import ForceSensorConfig
from asm_envs.sim.scene import SceneConfig, board_quat, build_scene, build_spec, set_board_tilt
from asm_envs.sim.sensor import TactileSensor, build_sensor, register_sensor
from asm_envs.sim.session import (
    NO_SESSION_RANDOMIZATION,
    SessionRandomization,
    sample_session,
    session_values,
)
from asm_envs.sim.simulator import Geometry, ScrapingSim, SimConfig, quat_to_zxy, zxy_to_quat
from asm_envs.sim.tactile import TactileConfig

__all__ = [
    "NO_SESSION_RANDOMIZATION",
    "ForceControlConfig",
    "ForceSensorConfig",
    "Geometry",
    "PIForceController",
    "PIRollTorqueController",
    "RollControlConfig",
    "SceneConfig",
    "ScrapingSim",
    "SessionRandomization",
    "SimConfig",
    "TactileConfig",
    "TactileSensor",
    "board_quat",
    "build_scene",
    "build_sensor",
    "build_spec",
    "quat_to_zxy",
    "register_sensor",
    "sample_session",
    "session_values",
    "set_board_tilt",
    "zxy_to_quat",
]
