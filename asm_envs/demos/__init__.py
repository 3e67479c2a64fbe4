"""Scripted demonstrations of the scraping task (:func:`collect_demos`, :class:`Demo`)."""

from asm_envs.demos.collect import collect_demo, collect_demos, run_episode, segment_demo
from asm_envs.demos.demonstrator import DemonstratorConfig, Plan, RollTeacher, nominal_trajectory
from asm_envs.demos.records import METRIC_NAMES, Demo

__all__ = [
    "METRIC_NAMES",
    "Demo",
    "DemonstratorConfig",
    "Plan",
    "RollTeacher",
    "collect_demo",
    "collect_demos",
    "nominal_trajectory",
    "run_episode",
    "segment_demo",
]
