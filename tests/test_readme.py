"""The README runs: its code blocks execute and every command, path and name in it exists.

What is checked, for ``README.md`` at the repository root:

- **Python blocks** (fenced ``python`` / ``py``): each block runs on its own, in a fresh
  interpreter started from the repository root with ``MUJOCO_GL=egl``. The block is compiled
  under the file name ``README.md`` with its README line numbers, so a traceback points at
  the README line that failed.
- **Shortening.** Episodes are cut short without touching the block's text and without any
  switch the README would have to show: the small runner below (:data:`RUNNER`) replaces
  ``gymnasium.make`` by a wrapper that adds ``max_episode_steps`` (the smaller of the
  block's own value and :data:`MAX_EPISODE_STEPS`), so every ``while not done`` loop over a
  made env ends after that many steps through ``truncated``. The budget reaches the runner
  through the variable ``README_TEST_MAX_EPISODE_STEPS``, which only this file sets
  (0 runs the blocks unshortened).
- **Commands**: every ``asm-envs ...`` (or ``python -m asm_envs ...``) command, in code
  blocks and in inline code anywhere (headings and tables included): the subcommand (and,
  for ``bench`` and ``rl``, its kind) exists, its ``--help`` exits 0, and every flag of the
  command is an option in that ``--help`` output, with a value where the option takes one,
  within its choices where it has some, and with the options ``--help`` marks required.
  Inline code that is only flags (``--report``, ``--family ffnn --out ...``) must be
  options of a command named in the same section. Every subcommand and kind exits 0 on
  ``--help`` (the README says every command explains itself with it). A ``scripts/*.py``
  path the text names must exist.
- **Make**: every ``make TARGET`` (bash blocks and inline code) names a Makefile target.
- **Library names**: every inline ``asm_envs.x.y`` / ``feedback_models.x.y`` resolves by
  import and attribute access, every inline call ``name(...)`` names a function of the
  packages, and every inline ``keyword=value`` is a keyword of an env constructor.
- **Paths**: every ``asm_envs/ feedback_models/ scripts/ tests/ docs/ ...`` path in the text
  exists (paths under ``runs/`` are outputs and are not checked; a first folder that does
  not exist, such as a planned ``baselines/``, is not checked either), and so does every
  top-level ``NAME.md`` it cites; every ``asm_envs/Name-vN`` is a registered env id.

The last tests run the extractors on small synthetic READMEs, to show that a broken import,
an unknown flag, a bad choice, an unknown subcommand, an unknown make target and an unknown name
are caught, and that the shortening ends an endless episode loop.
"""

from __future__ import annotations

import ast
import functools
import importlib
import inspect
import math
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MAKEFILE = ROOT / "Makefile"
PACKAGES = ("asm_envs", "feedback_models")
#: Episode budget of the Python blocks (the quickstart's full episode is about 985 steps).
MAX_EPISODE_STEPS = 300
BLOCK_TIMEOUT_S = 120
HELP_TIMEOUT_S = 60

#: Runs one README block, read from stdin: ``python -c RUNNER FIRST_LINE``.
RUNNER = r"""
import os, sys
cap = int(os.environ.get("README_TEST_MAX_EPISODE_STEPS", "0"))
if cap > 0:
    import functools
    import gymnasium
    import gymnasium.envs.registration as registration

    _make = gymnasium.make

    @functools.wraps(_make)
    def make(*args, max_episode_steps=None, **kwargs):
        steps = cap if max_episode_steps is None else min(cap, max_episode_steps)
        return _make(*args, max_episode_steps=steps, **kwargs)

    gymnasium.make = registration.make = make
first_line = int(sys.argv[1])
code = compile("\n" * (first_line - 1) + sys.stdin.read(), "README.md", "exec")
sys.argv = ["README.md"]
exec(code, {"__name__": "__main__", "__builtins__": __builtins__})
"""


# --------------------------------------------------------------------------- extraction


@dataclass(frozen=True)
class Block:
    """A fenced code block: its info string's language, its code, its first code line."""

    lang: str
    code: str
    line: int


@dataclass(frozen=True)
class Span:
    """An inline code span (or one logical line of a code block) and where it stands."""

    text: str
    line: int
    section: int  # index into the list of sections


_FENCE = re.compile(r"^( {0,3})(`{3,}|~{3,})\s*([\w+-]*)[^\n]*$")


def fenced_blocks(text: str) -> list[Block]:
    """Every fenced code block of a Markdown text."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, lang, start = m.group(2), m.group(3).lower(), i + 1
        j = start
        while j < len(lines) and not re.match(rf"^ {{0,3}}{fence[0]}{{{len(fence)},}}\s*$",
                                              lines[j]):
            j += 1
        blocks.append(Block(lang, "\n".join(lines[start:j]) + "\n", start + 1))
        i = j + 1
    return blocks


def _blank_fences(text: str) -> str:
    """The text with every fenced block's lines emptied (line numbers kept)."""
    lines = text.splitlines()
    for b in fenced_blocks(text):
        n = b.code.count("\n")
        for k in range(b.line - 2, b.line + n):  # the fences and the code
            if 0 <= k < len(lines):
                lines[k] = ""
    return "\n".join(lines)


def sections(text: str) -> list[tuple[int, str]]:
    """``(first line, text)`` of each section: a heading and the body up to the next one."""
    out, start, buf = [], 1, []
    for n, line in enumerate(_blank_fences(text).splitlines(), 1):
        if re.match(r"^#{1,6} ", line) and buf:
            out.append((start, "\n".join(buf)))
            start, buf = n, []
        buf.append(line)
    out.append((start, "\n".join(buf)))
    return out


def _section_of(line: int, secs: list[tuple[int, str]]) -> int:
    return max(i for i, (start, _) in enumerate(secs) if start <= line)


def inline_spans(text: str) -> list[Span]:
    """Every inline code span outside fenced blocks (one may run over a line break)."""
    prose, secs, spans = _blank_fences(text), sections(text), []
    for m in re.finditer(r"(?<!`)(`+)(?!`)(.+?)(?<!`)\1(?!`)", prose, re.DOTALL):
        body = m.group(2)
        if "\n\n" in body:  # a code span never crosses a paragraph
            continue
        line = prose.count("\n", 0, m.start()) + 1
        spans.append(Span(" ".join(body.split()), line, _section_of(line, secs)))
    return spans


def block_lines(text: str, langs: tuple[str, ...]) -> list[Span]:
    """Each logical line (``\\`` continuations joined) of the fenced blocks in ``langs``."""
    secs, out = sections(text), []
    for b in fenced_blocks(text):
        if b.lang not in langs:
            continue
        buf, first = "", None
        for k, line in enumerate(b.code.splitlines()):
            first = b.line + k if first is None else first
            line = re.sub(r"^\s*\$\s+", "", line) if b.lang == "console" else line
            if line.rstrip().endswith("\\"):
                buf += line.rstrip()[:-1] + " "
                continue
            out.append(Span(" ".join((buf + line).split()), first, _section_of(first, secs)))
            buf, first = "", None
    return out


SHELL_LANGS = ("bash", "sh", "shell", "console", "")


def command_spans(text: str) -> list[Span]:
    """Inline code spans and shell-block lines: where commands can stand."""
    return inline_spans(text) + block_lines(text, SHELL_LANGS)


@dataclass(frozen=True)
class Command:
    #: e.g. "asm-envs fit-skill" or "asm-envs bench sim"; "" for a flags-only fragment
    script: str
    args: tuple[str, ...]
    where: str
    #: For a flags-only fragment (``--report``): the commands of its section, one of which
    #: must take it. Empty for a whole command.
    candidates: tuple[str, ...] = ()

    @property
    def complete(self) -> bool:
        return bool(self.script)


_OPERATOR = re.compile(r"^(?:&&|\|\||[|;&]|[0-9]?>>?.*|<.*|#.*)$")
#: ``asm-envs ...`` or ``python -m asm_envs ...``: group 1 is what follows the command.
_SCRIPT_CMD = re.compile(r"(?:^|[\s/])(?:asm-envs|python3?\s+-m\s+asm_envs)(?=\s|$)(.*)$")


@functools.cache
def nested_subcommands() -> dict[str, tuple[str, ...]]:
    """Subcommands with kinds of their own (``bench sim``): their module's ``KINDS``."""
    from asm_envs.cli.registry import SUBCOMMANDS

    out = {}
    for sub in SUBCOMMANDS:
        kinds = getattr(importlib.import_module(f"asm_envs.cli.{sub.module}"), "KINDS", None)
        if kinds:
            out[sub.name] = tuple(kinds)
    return out


def command_key(tokens: list[str]) -> tuple[str, list[str]]:
    """``["bench", "sim", "--out", "x"]`` -> ``("asm-envs bench sim", ["--out", "x"])``."""
    if not tokens or _is_flag(tokens[0]):
        return "asm-envs", tokens
    key, rest = ["asm-envs", tokens[0]], tokens[1:]
    if tokens[0] in nested_subcommands() and rest and not _is_flag(rest[0]):
        key.append(rest[0])
        rest = rest[1:]
    return " ".join(key), rest


def _shell_tokens(s: str) -> list[str]:
    try:
        tokens = shlex.split(s, comments=True)
    except ValueError:
        tokens = s.split()
    out = []
    for tok in tokens:
        if _OPERATOR.match(tok):
            break
        out.append(tok)
    return out


def script_commands(text: str) -> list[Command]:
    """Every ``asm-envs ...`` command, and every flags-only inline fragment."""
    cmds, per_section = [], section_scripts(text)
    for span in command_spans(text):
        where = f"README.md:{span.line}"
        for part in re.split(r"&&|\|\||;|\|", span.text):
            part = part.strip()
            m = _SCRIPT_CMD.search(part)
            if m:
                key, rest = command_key(_shell_tokens(m.group(1)))
                cmds.append(Command(key, tuple(rest), where))
            elif part.startswith("--"):
                cmds.append(Command("", tuple(_shell_tokens(part)), where,
                                    tuple(per_section[span.section])))
    return cmds


def section_scripts(text: str) -> list[list[str]]:
    """The commands named in each section (in order, no repeats)."""
    out = []
    for _, body in sections(text):
        keys = [command_key(m.group(1).split())[0] for m in re.finditer(
            r"(?:asm-envs|python3?\s+-m\s+asm_envs)((?:\s+[\w-]+){0,2})", body)]
        out.append(list(dict.fromkeys(k for k in keys if k != "asm-envs")))
    return out


def script_paths(text: str) -> list[tuple[str, int]]:
    """Every ``scripts/*.py`` path anywhere in the text, with its line."""
    return [(m.group(0), text.count("\n", 0, m.start()) + 1)
            for m in re.finditer(r"(?<![\w/.-])scripts/[\w./-]+\.py\b", text)]


# --------------------------------------------------------------------------- --help parsing


@dataclass(frozen=True)
class Option:
    key: str  # the option's longest name, one per option
    min: int
    max: float
    choices: frozenset[str] | None = None


@dataclass
class ScriptCLI:
    script: str
    options: dict[str, Option] = field(default_factory=dict)
    required: set[str] = field(default_factory=set)
    positionals: int = 0


def _arity(rest: str) -> tuple[int, float]:
    tokens = rest.split()
    if not tokens:
        return 0, 0
    if "..." in rest:  # nargs '+' ("X [X ...]"), '*' ("[X ...]"), REMAINDER ("...")
        return len(tokens[: next(i for i, t in enumerate(tokens) if "[" in t or "..." in t)]), \
            math.inf
    if re.fullmatch(r"\[\S+\]", rest):  # nargs '?'
        return 0, 1
    return len(tokens), len(tokens)


def parse_help(script: str, help_text: str) -> ScriptCLI:
    """The options (arity, choices), required options and positionals of an argparse help."""
    cli = ScriptCLI(script)
    usage = help_text.split("\n\n", 1)[0]
    while True:
        stripped = re.sub(r"\[[^\[\]]*\]", "", usage)
        if stripped == usage:
            break
        usage = stripped
    section = None
    for line in help_text.splitlines():
        if not line.strip():
            section = None
            continue
        if re.match(r"^\S.*:$", line):
            section = line[:-1].strip()
            continue
        if section is None:
            continue
        m = re.match(r"^ {2}(\S.*?)(?: {2,}.*)?$", line)
        if not m:
            continue
        invocation = m.group(1)
        if not invocation.startswith("-"):
            if section == "positional arguments":
                cli.positionals += 1
            continue
        parts = re.split(r",\s+(?=-)", invocation)
        names = [p.split()[0] for p in parts]
        key = max(names, key=len)
        rest = parts[-1][len(names[-1]):].strip()
        lo, hi = _arity(rest)
        choice = re.search(r"\{([^{}]*)\}", rest)
        choices = frozenset(choice.group(1).split(",")) if choice else None
        for name in names:
            cli.options[name] = Option(key, lo, hi, choices)
            if re.search(rf"(?<![\w\[-]){re.escape(name)}(?![\w-])", usage):
                cli.required.add(key)
    return cli


_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _is_flag(tok: str) -> bool:
    return tok.startswith("-") and tok != "-" and not _NUMBER.match(tok)


def command_problems(cmd: Command, cli: ScriptCLI) -> list[str]:
    """What is wrong with a command's arguments, given its script's ``--help``."""
    problems, seen, positionals, i, args = [], set(), 0, 0, cmd.args
    name = f"{cmd.where}: `{' '.join((cmd.script,) + args)}`" if cmd.complete \
        else f"{cmd.where}: `{' '.join(args)}`"
    while i < len(args):
        tok = args[i]
        i += 1
        if not _is_flag(tok):
            positionals += 1
            if cmd.complete and positionals > cli.positionals:
                problems.append(f"{name}: unexpected argument {tok!r}")
            continue
        flag, eq, value = tok.partition("=")
        opt = cli.options.get(flag)
        if opt is None:
            problems.append(f"{name}: {flag} is not an option in {cli.script} --help")
            while i < len(args) and not _is_flag(args[i]):
                i += 1
            continue
        seen.add(opt.key)
        values = [value] if eq else []
        while len(values) < opt.max and i < len(args) and not _is_flag(args[i]):
            values.append(args[i])
            i += 1
        if cmd.complete and len(values) < opt.min:
            problems.append(f"{name}: {flag} expects {opt.min} value(s), got {len(values)}")
        if opt.choices is not None:
            problems += [f"{name}: {flag} {v!r} is not one of {sorted(opt.choices)}"
                         for v in values if v not in opt.choices]
    if cmd.complete and "--help" not in seen:
        problems += [f"{name}: misses the required option {req}"
                     for req in sorted(cli.required - seen)]
    return problems


@functools.cache
def script_help(command: str) -> subprocess.CompletedProcess:
    """``COMMAND --help`` (``asm-envs SUB [KIND]``, run as ``python -m asm_envs``) from the
    repository root (cached per command)."""
    words = command.split()[1:]
    return subprocess.run([sys.executable, "-m", "asm_envs", *words, "--help"], cwd=ROOT,
                          env=_env(), capture_output=True, text=True, timeout=HELP_TIMEOUT_S)


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl", **extra)
    env.pop("PYTHONSTARTUP", None)
    return env


def script_problems(text: str) -> list[str]:
    """Every problem of the script commands and script paths of a README text."""
    problems = [f"README.md:{line}: {path} does not exist" for path, line in script_paths(text)
                if not (ROOT / path).is_file()]
    cmds = script_commands(text)
    named = {c.script for c in cmds} | {s for c in cmds for s in c.candidates}
    scripts = sorted(s for s in named if s)
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(script_help, scripts))
    clis = {}
    for script in scripts:
        res = script_help(script)
        if res.returncode != 0:
            problems.append(f"{script} --help exits {res.returncode}: {res.stderr[-2000:]}")
        else:
            clis[script] = parse_help(script, res.stdout)
    for cmd in cmds:
        if cmd.complete:
            if cmd.script in clis:
                problems += command_problems(cmd, clis[cmd.script])
            continue
        # A fragment must fit one script of its section.
        fits = [command_problems(cmd, clis[s]) for s in cmd.candidates if s in clis]
        if not fits:
            problems.append(f"{cmd.where}: `{' '.join(cmd.args)}`: its section names no "
                            "command whose option it could be")
        elif all(fits):
            problems += [f"{p} (nor of {', '.join(cmd.candidates)})" if len(fits) > 1 else p
                         for p in fits[0]]
    return problems


# --------------------------------------------------------------------------- make


def make_targets(makefile_text: str) -> set[str]:
    """The targets of a Makefile's rules."""
    targets = set()
    for line in makefile_text.splitlines():
        m = re.match(r"^([^\s#:=][^:=#]*?)\s*::?(?!=)", line)
        if m:
            targets.update(m.group(1).split())
    return targets


def make_problems(text: str, makefile_text: str) -> list[str]:
    targets, problems = make_targets(makefile_text), []
    for span in command_spans(text):
        for part in re.split(r"&&|\|\||;|\|", span.text):
            tokens = _shell_tokens(part.strip())
            if not tokens or tokens[0] != "make":
                continue
            problems += [f"README.md:{span.line}: `make {t}`: no such target in the Makefile"
                         for t in tokens[1:] if not t.startswith("-") and "=" not in t
                         and t not in targets]
    return problems


# --------------------------------------------------------------------------- library names


def resolve(ref: str) -> object:
    """The object a dotted name stands for: the longest importable module, then attributes."""
    parts = ref.split(".")
    for i in range(len(parts), 0, -1):
        module = ".".join(parts[:i])
        try:
            obj = importlib.import_module(module)
        except ModuleNotFoundError as e:  # this module does not exist: try its parent
            if e.name and (module == e.name or module.startswith(e.name + ".")) and i > 1:
                continue
            raise
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(ref)


def library_refs(text: str) -> list[Span]:
    pattern = rf"(?:{'|'.join(PACKAGES)})(?:\.[A-Za-z_]\w*)+"
    return [s for s in inline_spans(text) if re.fullmatch(pattern, s.text)]


def library_problems(text: str) -> list[str]:
    problems = []
    for span in library_refs(text):
        try:
            resolve(span.text)
        except Exception as e:  # noqa: BLE001 -- any failure is a broken README name
            problems.append(f"README.md:{span.line}: `{span.text}`: {type(e).__name__}: {e}")
    return problems


@functools.lru_cache(maxsize=1)
def package_functions() -> frozenset[str]:
    """Every function and method name defined in the packages' sources (parsed, not run)."""
    names = set()
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    names.add(node.name)
    return frozenset(names)


def call_problems(text: str) -> list[str]:
    """Inline calls ``name(...)`` must name a function (or class) of the packages."""
    problems = []
    for span in inline_spans(text):
        m = re.fullmatch(r"([a-z_]\w*)\(.*\)", span.text)
        if m and m.group(1) not in package_functions():
            problems.append(f"README.md:{span.line}: `{span.text}`: no function "
                            f"{m.group(1)!r} in {', '.join(PACKAGES)}")
    return problems


def env_keywords() -> set[str]:
    """The keywords of the env constructors (and of ``gymnasium.make``)."""
    import gymnasium

    from asm_envs.envs import TiltBoardScrapingEnv, TiltBoardScrapingEpisodicEnv

    names = set()
    for fn in (TiltBoardScrapingEnv.__init__, TiltBoardScrapingEpisodicEnv.__init__,
               gymnasium.make):
        names |= {p.name for p in inspect.signature(fn).parameters.values()
                  if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name != "self"}
    return names


def keyword_problems(text: str, keywords: set[str]) -> list[str]:
    """Inline ``keyword=value`` (lower case: not an environment variable) must be a kwarg."""
    spans = [s for s in inline_spans(text) if re.fullmatch(r"[a-z_]\w*=(?!=)\S.*", s.text)]
    return [f"README.md:{s.line}: `{s.text}`: {s.text.split('=')[0]!r} is no keyword of the "
            "env constructors" for s in spans if s.text.split("=")[0] not in keywords]


_ENV_ID = re.compile(r"(?<![\w/.-])asm_envs/[\w-]+-v\d+\b")


def env_id_problems(text: str) -> list[str]:
    """Every ``asm_envs/Name-vN`` in the text must be a registered Gymnasium id."""
    import gymnasium

    import asm_envs  # noqa: F401 -- registers the ids

    return [f"README.md:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)} is not a "
            "registered env id" for m in _ENV_ID.finditer(text)
            if m.group(0) not in gymnasium.registry]


def path_problems(text: str) -> list[str]:
    """Repository paths named anywhere in the text must exist (outputs under runs/ aside)."""
    problems = []
    for m in re.finditer(r"(?<![\w/.:-])([A-Za-z_][\w.-]*)/[\w./-]*", text):
        path = m.group(0).rstrip(".,;:")
        first = m.group(1)
        if first == "runs" or not (ROOT / first).is_dir() or _ENV_ID.fullmatch(path):
            continue
        if not (ROOT / path).exists():
            line = text.count("\n", 0, m.start()) + 1
            problems.append(f"README.md:{line}: {path} does not exist")
    for m in re.finditer(r"(?<![\w/.-])[A-Za-z][\w-]*\.md\b", text):  # top-level documents
        if not (ROOT / m.group(0)).is_file():
            line = text.count("\n", 0, m.start()) + 1
            problems.append(f"README.md:{line}: {m.group(0)} does not exist")
    return problems


# --------------------------------------------------------------------------- running blocks


def python_blocks(text: str) -> list[Block]:
    return [b for b in fenced_blocks(text) if b.lang in ("python", "py")]


def run_block(block: Block, max_episode_steps: int = MAX_EPISODE_STEPS,
              timeout: float = BLOCK_TIMEOUT_S) -> subprocess.CompletedProcess:
    """Run one Python block in a fresh interpreter from the repository root (see RUNNER)."""
    return subprocess.run(
        [sys.executable, "-c", RUNNER, str(block.line)], input=block.code, cwd=ROOT,
        env=_env(README_TEST_MAX_EPISODE_STEPS=str(max_episode_steps)),
        capture_output=True, text=True, timeout=timeout)


# --------------------------------------------------------------------------- the README

TEXT = README.read_text()


def test_readme_has_python_blocks():
    assert python_blocks(TEXT), "README.md has no Python code block"


@pytest.mark.parametrize("block", python_blocks(TEXT), ids=lambda b: f"README.md:{b.line}")
def test_python_block_runs(block):
    res = run_block(block)
    assert res.returncode == 0, f"README.md block at line {block.line} fails:\n{res.stderr}"


def test_script_commands_and_flags():
    assert script_commands(TEXT), "README.md names no `asm-envs ...` command"
    problems = script_problems(TEXT)
    assert not problems, "\n".join(problems)


def test_every_subcommand_explains_itself_with_help():
    from asm_envs.cli.registry import SUBCOMMANDS

    scripts = ["asm-envs"] + [f"asm-envs {sub.name}" for sub in SUBCOMMANDS]
    scripts += [f"asm-envs {name} {kind}" for name, kinds in nested_subcommands().items()
                for kind in kinds]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(zip(scripts, pool.map(script_help, scripts), strict=True))
    failed = {s: r.stderr[-1000:] for s, r in results.items() if r.returncode != 0
              or "usage:" not in r.stdout}
    assert not failed, failed


def test_make_targets_exist():
    problems = make_problems(TEXT, MAKEFILE.read_text())
    assert not problems, "\n".join(problems)


def test_library_names_resolve():
    assert library_refs(TEXT), "README.md names no library entry point"
    problems = library_problems(TEXT) + call_problems(TEXT) + env_id_problems(TEXT)
    assert not problems, "\n".join(problems)


def test_env_keywords_exist():
    problems = keyword_problems(TEXT, env_keywords())
    assert not problems, "\n".join(problems)


def test_repository_paths_exist():
    problems = path_problems(TEXT)
    assert not problems, "\n".join(problems)


# --------------------------------------------------------------------------- the checkers

SYNTHETIC = """# demo

## Use

```python
from asm_envs.demos import load_dataset
```

```bash
make demo
make no-such-target
```

Run `asm-envs fit-skill --no-such-flag 3` or `asm-envs no-such-command`, scripts/no_such_script.py,
then `asm-envs train-policy --family not_a_family --out x`; also
`asm-envs rl benchmark --out x`, and `python -m asm_envs fit-skill --seed`.
`asm_envs.datasets.no_such_name`, `asm_envs.no_such_module.thing`, `not_a_function(k)`.
See `--no-such-fragment`, `obs_mode="dict"` and `no_such_kwarg=1`; `tests/no_such_test.py`,
DESIGN.md.
Ids: `asm_envs/TiltBoardScraping-v2`, `asm_envs/NoSuchEnv-v0`.
"""


def test_checkers_catch_a_broken_readme():
    blocks = python_blocks(SYNTHETIC)
    assert [b.line for b in blocks] == [6]
    res = run_block(blocks[0])
    assert res.returncode != 0
    assert "ImportError" in res.stderr and 'File "README.md", line 6' in res.stderr

    problems = "\n".join(script_problems(SYNTHETIC))
    assert "--no-such-flag is not an option in asm-envs fit-skill --help" in problems
    assert "asm-envs no-such-command --help exits 2" in problems
    assert "scripts/no_such_script.py does not exist" in problems
    assert "'not_a_family' is not one of" in problems
    assert "misses the required option --preset" in problems  # rl benchmark's --preset
    assert "--seed expects 1 value(s), got 0" in problems
    assert "--no-such-fragment is not an option" in problems
    assert "--family ffnn" not in problems

    assert make_problems(SYNTHETIC, MAKEFILE.read_text()) == [
        "README.md:11: `make no-such-target`: no such target in the Makefile"]

    names = "\n".join(library_problems(SYNTHETIC) + call_problems(SYNTHETIC))
    assert "`asm_envs.datasets.no_such_name`: AttributeError" in names
    assert "`asm_envs.no_such_module.thing`: AttributeError" in names
    assert "'not_a_function'" in names
    assert env_id_problems(SYNTHETIC) == [
        "README.md:20: asm_envs/NoSuchEnv-v0 is not a registered env id"]
    assert keyword_problems(SYNTHETIC, {"obs_mode"}) == [
        "README.md:18: `no_such_kwarg=1`: 'no_such_kwarg' is no keyword of the env "
        "constructors"]
    # (scripts/ is gone, so the path check skips it; the command check flags it above)
    assert path_problems(SYNTHETIC) == ["README.md:18: tests/no_such_test.py does not exist",
                                        "README.md:19: DESIGN.md does not exist"]


def test_checkers_pass_a_good_readme():
    good = """## Steps (`asm-envs train-policy --family pmnn_100 --out runs/p`)

The same with `--family ffnn --out runs/f`; `make test-fast`; `asm-envs bench sim --help`
and `asm-envs fit-skill --out skill.npz
--seed 3` (a span over a line break).
"""
    assert len(script_commands(good)) == 4
    assert script_problems(good) == []
    assert make_problems(good, MAKEFILE.read_text()) == []


def test_parse_help_arity_and_required():
    cli = parse_help("x.py", """usage: x.py [-h] --out DIR [--tilts DEG [DEG ...]] [--opt [DEG ...]]
            [--mode {a,b}] [--flag]

options:
  -h, --help            show this help message and exit
  --out DIR             output
  --tilts DEG [DEG ...]
                        tilts
  --opt [DEG ...]       optional
  --mode {a,b}          mode
  --flag                a flag

Examples
  --not-an-option       in the epilog
""")
    assert cli.required == {"--out"}
    assert (cli.options["--tilts"].min, cli.options["--tilts"].max) == (1, math.inf)
    assert (cli.options["--opt"].min, cli.options["--opt"].max) == (0, math.inf)
    assert cli.options["--mode"].choices == {"a", "b"}
    assert (cli.options["--flag"].min, cli.options["--flag"].max) == (0, 0)
    assert cli.options["-h"].key == "--help"
    assert "--not-an-option" not in cli.options


def test_shortening_ends_an_endless_episode_loop():
    block = Block("python", """import gymnasium as gym
import asm_envs
env = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", lead_in="nominal")
obs, info = env.reset(seed=0)
n, done = 0, False
while not done:
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0)
    n, done = n + 1, terminated or truncated
assert (n, truncated) == (7, True), (n, truncated)
""", 1)
    res = run_block(block, max_episode_steps=7)
    assert res.returncode == 0, res.stderr
