"""The import graph of the project: floors, no circles, no import hidden in a function.

Every module is parsed (``ast``, nothing is imported). Three rules:

* **Floors.** Each folder of ``asm_envs`` is one floor, and every import -- at module
  level, inside functions, under ``if TYPE_CHECKING:`` -- runs down the order below (the
  one ``docs/architecture.md``, section "Floors", describes); the package never imports
  the torch side (``feedback_models``, ``baselines``, torch). The distributions
  themselves are floors too: ``asm_envs`` < ``feedback_models`` < ``baselines``.
* **No circle.** Over every module of the three distributions, the graph of all their
  imports of each other (module level, in functions and type-only ones) has no cycle.
* **No import hidden in a function.** A module of the two libraries, ``asm_envs`` and
  ``feedback_models``, imports another project module inside a function only if
  :data:`LAZY_IMPORTS` lists the pair with its reason; that is how a circle used to be
  dodged. (Third-party imports in functions -- torch, matplotlib, numba, ray, ... -- are
  not checked; ``baselines``, the top floor, imports its heavy methods lazily and is
  held to the circle rule only.)
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

PACKAGE = "asm_envs"
PACKAGE_DIR = Path(__file__).resolve().parents[1] / PACKAGE

#: Floors, lowest first. The key is the first name below ``asm_envs`` (a subpackage or a
#: top-level module); ``""`` is the package's own ``__init__`` (it registers the env ids as
#: strings and imports nothing of the package).
FLOORS: tuple[tuple[str, ...], ...] = (
    # shared helpers and constants: checks, errors, atomic writes, safe reads, locks
    ("", "_checks", "atomic", "constants", "errors", "safe_io", "output_lock"),
    ("parallel",),  # the execution layer (run_jobs: serial, process pool, Ray imported lazily)
    ("dmp",),  # DMP core: canonical system, position and quaternion DMPs
    ("sim",),  # MuJoCo scene, controllers, tactile model, paint
    ("calibration",),  # real trial and tactile statistics (plain arrays)
    ("skills",),  # skill memory: per-primitive DMPs + S_expected, Plan, stepper
    ("demos",),  # scripted teacher, episode runner, Demo records, build_skill
    ("envs",),  # Gymnasium envs and the reference policies
    ("datasets",),  # supervised pairs, HDF5 format, collection, data card, Minari
    ("evaluation",),  # closed-loop evaluation of any policy
    ("dm_control",),  # dm_env interface over the Gymnasium task
    ("studies",),  # calibration, tactile fit, ablation, soak, drift, speed benchmarks
    # the ``asm-envs`` command: parses options and calls the floors below, feedback_models
    # and baselines; the top floor of the whole project (``python -m asm_envs`` runs it)
    ("cli", "__main__"),
)
#: The command's floor keys: they sit above ``feedback_models`` and ``baselines`` too.
COMMAND_KEYS = ("cli", "__main__")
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
            if top in FORBIDDEN and own not in COMMAND_KEYS:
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


def _command_files(root: Path) -> list[Path]:
    return sorted((root / PACKAGE / "cli").rglob("*.py")) + [root / PACKAGE / "__main__.py"]


def _imports_the_command(path: Path) -> list[int]:
    """Lines where ``path`` imports the ``asm_envs.cli`` room."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            lines += [node.lineno for a in node.names if a.name.startswith(f"{PACKAGE}.cli")]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            if (node.module == f"{PACKAGE}.cli" or node.module.startswith(f"{PACKAGE}.cli.")
                    or (node.module == PACKAGE and any(a.name == "cli" for a in node.names))):
                lines.append(node.lineno)
    return lines


def test_top_level_floors_import_only_down():
    """asm_envs < feedback_models < baselines < the ``asm_envs.cli`` room."""
    root = PACKAGE_DIR.parent
    command = set(_command_files(root))
    bad = []
    for level, top in enumerate(TOP_FLOORS):
        files = sorted((root / top).rglob("*.py"))
        if top != "baselines":
            assert files, f"no modules under {top}/"
        for path in files:
            if path in command:
                continue
            for name, line in _top_imports(path):
                if name in TOP_FLOORS and TOP_FLOORS.index(name) > level:
                    bad.append(f"{path.relative_to(root)}:{line} imports {name}, a higher "
                               f"floor than {top}")
            bad += [f"{path.relative_to(root)}:{line} imports asm_envs.cli, the top floor"
                    for line in _imports_the_command(path)]
    assert not bad, "\n".join(bad)


def test_the_checker_catches_an_import_of_the_command(tmp_path):
    fake = tmp_path / "x.py"
    for code in ("from asm_envs.cli.main import main", "import asm_envs.cli",
                 "from asm_envs import cli"):
        fake.write_text(code + "\n", encoding="utf-8")
        assert _imports_the_command(fake) == [1], code
    fake.write_text("from asm_envs.client import x\n", encoding="utf-8")
    assert _imports_the_command(fake) == []


# ----------------------------------------------------------------- circles and lazy imports
#: The distributions whose modules may import each other; a module's name is its path.
PROJECT: tuple[str, ...] = TOP_FLOORS
#: The libraries held to the no-import-in-a-function rule.
LIBRARIES: tuple[str, ...] = ("asm_envs", "feedback_models")

#: The allowed imports of a project module inside a function, ``(importer, imported):
#: reason``. None of them closes a circle (the circle test covers them too); each is lazy
#: because it is costly or optional and used on one path only.
LAZY_IMPORTS: dict[tuple[str, str], str] = {
    ("asm_envs.evaluation.policies", "asm_envs.envs.policies"):
        "keeps `import asm_envs.evaluation` (worker processes, result records) free of the "
        "MuJoCo env stack; only the built-in policies need it",
    ("asm_envs.envs.scraping", "asm_envs.envs.policies"):
        "the oracle lead-in only; policies imports only the task below scraping",
    ("asm_envs.envs.rendering", "asm_envs.envs.tactile_panel"):
        "the tactile render panel only, on its first frame",
    ("asm_envs.envs.rendering", "asm_envs.envs._window"):
        "render_mode='human' only: it needs glfw and a display",
    ("feedback_models.phase", "asm_envs.dmp"):
        "the default phase kernels only: the DMP core pulls in scipy.signal and numba "
        "(about 2 s cold), which `import feedback_models` does not need otherwise",
}


class ImportSite:
    """One import statement's project targets: where it is and whether it runs in a function."""

    def __init__(self, targets: list[str], line: int, kind: str) -> None:
        self.targets = targets
        self.line = line
        self.kind = kind  # "module", "function" or "type" (under if TYPE_CHECKING)


def _project_modules(root: Path, tops: tuple[str, ...] = PROJECT) -> dict[str, Path]:
    out = {}
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return ((isinstance(t, ast.Name) and t.id == "TYPE_CHECKING")
            or (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"))


def _known(name: str, modules: dict[str, Path] | set[str]) -> str | None:
    """The longest prefix of ``name`` that is a known module (``a.b.f`` -> ``a.b``)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_sites(module: str, path: Path, modules: dict[str, Path] | set[str]
                 ) -> Iterator[ImportSite]:
    """Every import of ``module`` (at ``path``) that names a module in ``modules``.

    ``from pkg import name`` counts as an import of ``pkg.name`` when that is a module
    (Python imports the submodule, not the package's attribute), else of ``pkg``.
    """
    is_package = path.name == "__init__.py"

    def targets(node: ast.Import | ast.ImportFrom) -> list[str]:
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            subs = [f"{target}.{a.name}" for a in node.names]
            names = [sub if sub in modules else target for sub in subs]
        found = {_known(n, modules) for n in names}
        return sorted(t for t in found if t is not None and t != module)

    def visit(node: ast.AST, kind: str) -> Iterator[ImportSite]:
        for child in ast.iter_child_nodes(node):
            k = kind
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                k = "function"
            elif isinstance(child, ast.If) and kind == "module" and _is_type_checking(child):
                k = "type"
            if isinstance(child, ast.Import | ast.ImportFrom):
                found = targets(child)
                if found:
                    yield ImportSite(found, child.lineno, k)
            yield from visit(child, k)

    yield from visit(ast.parse(path.read_text(encoding="utf-8"), str(path)), "module")


def import_cycles(modules: dict[str, Path]) -> list[list[str]]:
    """The circles of the import graph (strongly connected components, Tarjan), each as
    its modules in import order."""
    graph = {m: sorted({t for site in import_sites(m, p, modules) for t in site.targets})
             for m, p in modules.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(comp[::-1])

    for v in graph:
        if v not in index:
            strong(v)
    return cycles


def lazy_import_violations(importers: dict[str, Path], known: dict[str, Path] | set[str],
                           allowed: dict[tuple[str, str], str]) -> list[str]:
    """Imports, inside a function, of a ``known`` module that ``allowed`` does not list."""
    bad = []
    for module, path in importers.items():
        for site in import_sites(module, path, known):
            if site.kind != "function":
                continue
            for target in site.targets:
                if (module, target) not in allowed:
                    bad.append(f"{module}:{site.line} imports {target} inside a function; "
                               "import it at module level (break the circle, if that is why "
                               "it is here) or list it in LAZY_IMPORTS with its reason")
    return bad


def _root() -> Path:
    return PACKAGE_DIR.parent


def test_the_project_import_graph_has_no_circle():
    modules = _project_modules(_root())
    cycles = import_cycles(modules)
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c + c[:1]) for c in cycles)


def test_no_library_module_imports_a_project_module_inside_a_function():
    modules = _project_modules(_root())
    # the command room imports its logic inside ``run`` on purpose (``asm-envs --help``
    # loads nothing heavy), so it is held to the circle rule only, as baselines is
    libraries = {m: p for m, p in modules.items() if m.split(".")[0] in LIBRARIES
                 and _floor_key(m) not in COMMAND_KEYS}
    bad = lazy_import_violations(libraries, modules, LAZY_IMPORTS)
    assert not bad, "\n".join(bad)


def test_every_listed_lazy_import_still_exists():
    modules = _project_modules(_root())
    present = {(m, t) for m, p in modules.items() for site in import_sites(m, p, modules)
               if site.kind == "function" for t in site.targets}
    stale = sorted(set(LAZY_IMPORTS) - present)
    assert not stale, f"LAZY_IMPORTS lists imports that are gone; remove them: {stale}"


KNOWN = {"asm_envs.skills.memory", "asm_envs.skills.io", "asm_envs.skills.plan",
         "asm_envs.dmp", "asm_envs.dmp.batch"}


@pytest.mark.parametrize("code, target", [
    ("def save(self):\n    from asm_envs.skills.io import write_skill_file",
     "asm_envs.skills.io"),
    ("def f():\n    from . import plan", "asm_envs.skills.plan"),
    ("class A:\n    def load(cls):\n        import asm_envs.dmp.batch", "asm_envs.dmp.batch"),
    ("def f():\n    from asm_envs.dmp import DMP", "asm_envs.dmp"),
    ("g = lambda: __import__('x')\nh = lambda: [__import__('y')]\n"
     "def f():\n    def g():\n        from asm_envs.dmp.batch import rollout_batch",
     "asm_envs.dmp.batch"),
])
def test_the_checker_catches_an_import_inside_a_function(tmp_path, code, target):
    fake = tmp_path / "memory.py"
    fake.write_text(code + "\n", encoding="utf-8")
    # the snippet stands in for asm_envs/skills/memory.py
    importer = {"asm_envs.skills.memory": fake}
    bad = lazy_import_violations(importer, KNOWN, {})
    assert len(bad) == 1 and f"imports {target} inside a function" in bad[0], bad
    assert not lazy_import_violations(importer, KNOWN,
                                      {("asm_envs.skills.memory", target): "a reason"})


def test_module_level_and_third_party_imports_are_not_lazy_ones(tmp_path):
    fake = tmp_path / "memory.py"
    fake.write_text("from asm_envs.skills.io import read_skill_file\n"
                    "def plot():\n    import matplotlib\n    import torch\n",
                    encoding="utf-8")
    assert not lazy_import_violations({"asm_envs.skills.memory": fake}, KNOWN, {})


def test_the_checker_catches_a_circle_through_a_function(tmp_path):
    a = tmp_path / "a.py"
    b = tmp_path / "b.py"
    a.write_text("from pkg.b import g\n", encoding="utf-8")
    b.write_text("def g():\n    from pkg.a import f\n", encoding="utf-8")
    assert import_cycles({"pkg.a": a, "pkg.b": b}) == [["pkg.a", "pkg.b"]]
    b.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import a\n",
                 encoding="utf-8")
    init = tmp_path / "__init__.py"
    init.write_text("", encoding="utf-8")
    assert import_cycles({"pkg": init, "pkg.a": a, "pkg.b": b}) == [["pkg.a", "pkg.b"]]
    b.write_text("def g():\n    pass\n", encoding="utf-8")
    assert import_cycles({"pkg.a": a, "pkg.b": b}) == []
