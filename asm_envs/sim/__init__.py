"""MuJoCo scraping simulation: scene, controllers, tactile and paint models, facade.

Importing this package builds no model and starts no renderer.
"""

from asm_envs.sim.controllers import (
    ForceControlConfig,
    PIForceController,
    PIRollTorqueController,
    RollControlConfig,
)
from asm_envs.sim.scene import SceneConfig, board_quat, build_scene, build_spec, set_board_tilt
from asm_envs.sim.simulator import Geometry, ScrapingSim, SimConfig, quat_to_zxy, zxy_to_quat

__all__ = [
    "ForceControlConfig",
    "Geometry",
    "PIForceController",
    "PIRollTorqueController",
    "RollControlConfig",
    "SceneConfig",
    "ScrapingSim",
    "SimConfig",
    "board_quat",
    "build_scene",
    "build_spec",
    "quat_to_zxy",
    "set_board_tilt",
    "zxy_to_quat",
]
