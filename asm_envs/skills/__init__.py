"""Associative skill memory: per-primitive DMPs plus expected sensor traces.

Public API
----------
SkillMemory, PrimitiveSkill
    The learned skill (:mod:`.memory`): fit, plan, expected tactile traces, phase,
    coupling-term targets, save/load/digest.
build_skill, unroll_plan
    Pipeline steps 1-4 in simulation (:mod:`.build`).
load_default_skill, default_skill_path
    The shipped default skill (``asm_envs/data/default_skill.npz``).
SkillStepper
    Online, step-by-step integration of the skill's DMPs with a coupling term
    (:mod:`.stepper`), as the Gymnasium envs use it.
"""

from asm_envs.skills.build import (
    DEFAULT_SKILL_FILE,
    build_skill,
    default_skill_path,
    load_default_skill,
    unroll_plan,
)
from asm_envs.skills.memory import N_ELECTRODES, N_PRIMITIVES, PrimitiveSkill, SkillMemory
from asm_envs.skills.stepper import SkillStepper

__all__ = [
    "DEFAULT_SKILL_FILE",
    "N_ELECTRODES",
    "N_PRIMITIVES",
    "PrimitiveSkill",
    "SkillMemory",
    "SkillStepper",
    "build_skill",
    "default_skill_path",
    "load_default_skill",
    "unroll_plan",
]
