"""The import graph of ``asm_envs``: each folder is one floor and imports only run down.

Every module of the package is parsed (``ast``, nothing is imported) and every import in
it -- at module level, inside functions, under ``if TYPE_CHECKING:`` -- is checked against
the floor order below (the one ``docs/architecture.md``, section "Floors", describes).
A module may import modules of its own floor or of a lower one, never of a higher one,
and the package never imports the torch side (``feedback_models``, ``baselines``, torch).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "asm_envs"
PACKAGE_DIR = Path(__file__).resolve().parents[1] / PACKAGE

#: Floors, lowest first. The key is the first name below ``asm_envs`` (a subpackage or a
#: top-level module); ``""`` is the package's own ``__init__`` (it registers the env ids as
#: strings and imports nothing of the package).
FLOORS: tuple[tuple[str, ...], ...] = (
    # shared helpers and constants: checks, errors, atomic writes, safe reads, locks, and
    # the execution layer (run_jobs: serial, process pool, Ray imported lazily)
    ("", "_checks", "atomic", "constants", "errors", "safe_io", "output_lock", "parallel"),
    ("dmp",),  # DMP core: canonical system, position and quaternion DMPs
    ("sim",),  # MuJoCo scene, controllers, tactile model, paint
    ("calibration",),  # real trial and tactile statistics (plain arrays)
    ("skills",),  # skill memory: per-primitive DMPs + S_expected, Plan, stepper
    ("demos",),  # scripted teacher, episode runner, Demo records, build_skill
    ("envs",),  # Gymnasium envs and the reference policies
    ("datasets",),  # supervised pairs, HDF5 format, collection, data card, Minari
    ("evaluation",),  # closed-loop evaluation of any policy
    ("dm_control",),  # dm_env interface over the Gymnasium task
)
FLOOR_OF = {name: level for level, names in enumerate(FLOORS) for name in names}
#: Top-level distributions ``asm_envs`` must never import, at any floor.
FORBIDDEN = ("feedback_models", "baselines", "torch")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def _imports(module: str, path: Path) -> list[tuple[str, int]]:
    """Absolute names of every module ``module`` imports, with line numbers."""
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.extend((alias.name, node.lineno) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, node.lineno))
            # ``from asm_envs import dmp`` imports the subpackage asm_envs.dmp
            if target == PACKAGE:
                out.extend((f"{PACKAGE}.{alias.name}", node.lineno) for alias in node.names)
    return out


def _floor_key(module: str) -> str:
    """``asm_envs.skills.memory`` -> ``skills``; ``asm_envs`` -> ``""``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _is_submodule_or_attr(name: str) -> bool:
    """True for ``asm_envs.X`` names that are modules (not attributes of the root)."""
    key = _floor_key(name)
    return (PACKAGE_DIR / key).is_dir() or (PACKAGE_DIR / f"{key}.py").is_file()


def import_violations(modules: dict[str, Path]) -> list[str]:
    bad = []
    for module, path in modules.items():
        own = _floor_key(module)
        if own not in FLOOR_OF:
            bad.append(f"{module}: {own!r} has no floor in FLOORS; give it one")
            continue
        for target, line in _imports(module, path):
            top = target.split(".")[0]
            if top in FORBIDDEN:
                bad.append(f"{module}:{line} imports {target} (asm_envs never imports {top})")
                continue
            if top != PACKAGE or target == PACKAGE:
                continue
            if not _is_submodule_or_attr(target):
                continue  # ``from asm_envs import ENV_IDS``: the root, checked above
            key = _floor_key(target)
            if key not in FLOOR_OF:
                bad.append(f"{module}:{line} imports {target}, which has no floor")
            elif FLOOR_OF[key] > FLOOR_OF[own]:
                bad.append(f"{module}:{line} imports {target}: floor {key!r} "
                           f"({FLOOR_OF[key]}) is above {own or PACKAGE!r} ({FLOOR_OF[own]})")
    return bad


def test_every_module_has_a_floor_and_imports_only_down():
    modules = _modules()
    assert len(modules) > 30, f"found only {len(modules)} modules under {PACKAGE_DIR}"
    bad = import_violations(modules)
    assert not bad, "imports that run up the floors:\n" + "\n".join(bad)


def test_every_floor_is_present():
    present = {_floor_key(m) for m in _modules()}
    assert present == set(FLOOR_OF), sorted(present ^ set(FLOOR_OF))


def test_demos_keep_only_the_raw_demonstrations():
    demos = {p.stem for p in (PACKAGE_DIR / "demos").glob("*.py")}
    assert demos == {"__init__", "collect", "demonstrator", "records", "skill_build", "timing"}


@pytest.mark.parametrize("code, expected", [
    ("from asm_envs.demos.demonstrator import Plan", "floor 'demos'"),
    ("def f():\n    from asm_envs.datasets import load_dataset", "floor 'datasets'"),
    ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from asm_envs.envs import X",
     "floor 'envs'"),
    ("from ..datasets import hdf5", "floor 'datasets'"),
    ("import torch", "never imports torch"),
    ("from feedback_models.policy import x", "never imports feedback_models"),
])
def test_the_checker_catches_an_upward_import(tmp_path, code, expected):
    fake = tmp_path / "memory.py"
    fake.write_text(code + "\n", encoding="utf-8")
    # the snippet stands in for asm_envs/skills/memory.py
    bad = import_violations({"asm_envs.skills.memory": fake})
    assert any(expected in b for b in bad), bad


#: Top-level floors of the repository, lowest first: a distribution may import its own
#: floor or a lower one. ``baselines`` (the RL baselines) is the top floor.
TOP_FLOORS: tuple[str, ...] = ("asm_envs", "feedback_models", "baselines")


def _top_imports(path: Path) -> list[tuple[str, int]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.extend((a.name.split(".")[0], node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.append((node.module.split(".")[0], node.lineno))
    return out


def test_top_level_floors_import_only_down():
    root = PACKAGE_DIR.parent
    bad = []
    for level, top in enumerate(TOP_FLOORS):
        files = sorted((root / top).rglob("*.py"))
        if top != "baselines":
            assert files, f"no modules under {top}/"
        for path in files:
            for name, line in _top_imports(path):
                if name in TOP_FLOORS and TOP_FLOORS.index(name) > level:
                    bad.append(f"{path.relative_to(root)}:{line} imports {name}, a higher "
                               f"floor than {top}")
    assert not bad, "\n".join(bad)
