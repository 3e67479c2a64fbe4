"""Raw demonstrations of the scraping task: the scripted teacher, the episode runner, records.

Public API
----------
nominal_trajectory, DemonstratorConfig, RollTeacher
    The scripted teacher (:mod:`.demonstrator`): its three-stage nominal trajectory and
    its push on the hand's roll in corrected demos.
run_episode, collect_demo, collect_demos, segment_demo
    Execute a plan in the simulator and record it (:mod:`.collect`).
Demo, METRIC_NAMES
    One recorded demonstration (:mod:`.records`).
build_skill, unroll_plan
    Pipeline steps 1-4: fit the skill to the teacher's nominal demos and unroll its plan
    for the expected sensor traces (:mod:`.skill_build`).
session_expected_skill, demo_expected_skill
    A session's own ``S_expected`` for the skill's plan (step 4 in the session's
    simulator), for the ``dS`` of a demo or an episode run in that session
    (:mod:`.skill_build`).
Plan, PlanLike
    Re-exported from :mod:`asm_envs.skills.plan`, where they are defined.

The supervised pairs, the HDF5 dataset format and the dataset collection built from these
demos are one floor up, in :mod:`asm_envs.datasets`.
"""

from asm_envs.demos.collect import collect_demo, collect_demos, run_episode, segment_demo
from asm_envs.demos.demonstrator import DemonstratorConfig, RollTeacher, nominal_trajectory
from asm_envs.demos.records import METRIC_NAMES, Demo
from asm_envs.demos.skill_build import (
    build_skill,
    demo_expected_skill,
    session_expected_skill,
    unroll_plan,
)
from asm_envs.skills.plan import Plan, PlanLike

__all__ = [
    "METRIC_NAMES",
    "Demo",
    "DemonstratorConfig",
    "Plan",
    "PlanLike",
    "RollTeacher",
    "build_skill",
    "collect_demo",
    "collect_demos",
    "demo_expected_skill",
    "nominal_trajectory",
    "run_episode",
    "segment_demo",
    "session_expected_skill",
    "unroll_plan",
]
