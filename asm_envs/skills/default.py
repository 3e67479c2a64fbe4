"""The shipped default skill (``asm_envs/data/default_skill.npz``): its path and loader.

Regenerate the file with ``asm-envs fit-skill`` (which runs
:func:`asm_envs.demos.build_skill`, pipeline steps 1-4).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from asm_envs.skills.memory import SkillMemory

__all__ = ["DEFAULT_SKILL_FILE", "default_skill_path", "load_default_skill"]

DEFAULT_SKILL_FILE = "default_skill.npz"


def default_skill_path() -> Path:
    """Path of the shipped default skill file (package data)."""
    return Path(str(resources.files("asm_envs") / "data" / DEFAULT_SKILL_FILE))


def load_default_skill() -> SkillMemory:
    """Load the shipped default skill (regenerate it with ``asm-envs fit-skill``)."""
    path = default_skill_path()
    if not path.exists():
        raise FileNotFoundError(f"default skill file {str(path)!r} is missing; regenerate it "
                                "with: asm-envs fit-skill --out " + str(path))
    return SkillMemory.load(path)
