"""MuJoCo scraping simulation: scene, controllers, tactile sensors and paint, facade.

The tactile sensor is chosen by the type of ``SimConfig.tactile``
(:mod:`asm_envs.sim.sensor`): the BioTac model (``TactileConfig``, the default) or the
trivial force sensor (``ForceSensorConfig``).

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
from asm_envs.sim.simulator import Geometry, ScrapingSim, SimConfig, quat_to_zxy, zxy_to_quat
from asm_envs.sim.tactile import TactileConfig

__all__ = [
    "ForceControlConfig",
    "ForceSensorConfig",
    "Geometry",
    "PIForceController",
    "PIRollTorqueController",
    "RollControlConfig",
    "SceneConfig",
    "ScrapingSim",
    "SimConfig",
    "TactileConfig",
    "TactileSensor",
    "board_quat",
    "build_scene",
    "build_sensor",
    "build_spec",
    "quat_to_zxy",
    "register_sensor",
    "set_board_tilt",
    "zxy_to_quat",
]
