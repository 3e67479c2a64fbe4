"""Associative skill memory: per-primitive DMPs plus expected sensor traces.

Public API
----------
SkillMemory, PrimitiveSkill
    The learned skill (:mod:`.memory`): fit, plan, expected tactile traces, phase,
    coupling-term targets, save/load/digest.
Plan, PlanLike
    Desired TCP poses at the control rate (:mod:`.plan`), as :meth:`SkillMemory.plan`
    returns them and :func:`asm_envs.demos.run_episode` executes them.
load_default_skill, default_skill_path
    The shipped default skill (``asm_envs/data/default_skill.npz``, :mod:`.default`).
SkillStepper
    Online, step-by-step integration of the skill's DMPs with a coupling term
    (:mod:`.stepper`), as the Gymnasium envs use it.

Fitting the skill from the teacher's demos in simulation (pipeline steps 1-4) runs the
simulator and the teacher, so it lives one floor up: :func:`asm_envs.demos.build_skill`
and :func:`asm_envs.demos.unroll_plan`.
"""

from asm_envs.constants import N_TACTILE_CHANNELS
from asm_envs.skills.default import DEFAULT_SKILL_FILE, default_skill_path, load_default_skill
from asm_envs.skills.memory import N_PRIMITIVES, PrimitiveSkill, SkillMemory
from asm_envs.skills.plan import Plan, PlanLike
from asm_envs.skills.stepper import SkillStepper

__all__ = [
    "DEFAULT_SKILL_FILE",
    "N_PRIMITIVES",
    "N_TACTILE_CHANNELS",
    "Plan",
    "PlanLike",
    "PrimitiveSkill",
    "SkillMemory",
    "SkillStepper",
    "default_skill_path",
    "load_default_skill",
]
