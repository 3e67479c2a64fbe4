"""The examples of ``docs/architecture.md``, section "How to add...", run as they stand.

Each ``###`` subsection (an env variant, a feedback-model family, an RL baseline, a
subcommand, a sensor) is one test: its fenced ``python`` blocks run in order, as one
program, in a fresh interpreter started in a temporary directory with the repository on
``sys.path`` and ``MUJOCO_GL=egl``. The program is compiled under the file name
``docs/architecture.md`` with the document's line numbers, so a traceback points at the
line that failed. The section must name, for each kind, the file to write and the line
that registers it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
SECTION = "## How to add"
KINDS = ("An env variant", "A feedback-model family", "An RL baseline", "A subcommand",
         "A sensor")
TIMEOUT_S = 600

#: Runs the program read from stdin as ``docs/architecture.md`` (line numbers kept), in the
#: real ``__main__`` module as a script runs, so that what it defines is that module's
#: (the subcommand example registers ``"__main__"`` as its module).
RUNNER = ("import sys; src = sys.stdin.read(); "
          "exec(compile(src, sys.argv[1], 'exec'), sys.modules['__main__'].__dict__)")


def subsections(text: str) -> dict[str, tuple[str, list[tuple[int, str]]]]:
    """``{title: (prose, [(first line, code), ...])}`` of the "How to add" section.

    Line numbers are 1-based lines of ``text`` where each block's code starts.
    """
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(SECTION)), None)
    if start is None:
        return {}
    out: dict[str, tuple[str, list[tuple[int, str]]]] = {}
    title, prose, blocks = None, [], []
    code: list[str] | None = None
    first = 0
    for i in range(start + 1, len(lines)):
        line = lines[i]
        if code is None and line.startswith("## "):
            break
        if code is None and line.startswith("### "):
            if title is not None:
                out[title] = ("\n".join(prose), blocks)
            title, prose, blocks = line[4:].strip(), [], []
        elif code is None and re.fullmatch(r"```(python|py)\s*", line):
            code, first = [], i + 2
        elif code is not None and line.strip() == "```":
            blocks.append((first, "\n".join(code)))
            code = None
        elif code is not None:
            code.append(line)
        else:
            prose.append(line)
    if title is not None:
        out[title] = ("\n".join(prose), blocks)
    return out


def program(blocks: list[tuple[int, str]]) -> str:
    """The blocks as one program whose line numbers are the document's."""
    src: list[str] = []
    for first, code in blocks:
        src += [""] * (first - 1 - len(src))
        src += code.splitlines()
    return "\n".join(src) + "\n"


SECTIONS = subsections(DOC.read_text(encoding="utf-8"))


def test_the_section_covers_every_kind_and_names_the_file_and_the_line():
    assert tuple(SECTIONS) == KINDS
    for title, (prose, blocks) in SECTIONS.items():
        assert blocks, f"{title}: no python example"
        assert "one line" in prose.lower(), f"{title}: does not name the line to register"
        assert re.search(r"one file|no file|one module", prose.lower()), (
            f"{title}: does not name the file to write")


@pytest.mark.parametrize("title", KINDS)
def test_the_examples_run(title, tmp_path):
    _, blocks = SECTIONS[title]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, "-c", RUNNER, "docs/architecture.md"],
                       input=program(blocks), cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=TIMEOUT_S)
    assert r.returncode == 0, f"{title}:\n{r.stderr[-4000:]}"
    assert r.stdout.strip(), f"{title}: the example printed nothing"


def test_the_extractor_keeps_line_numbers():
    text = ("# T\n\n## How to add...\n\n### A\n\none file, one line\n\n```python\n"
            "x = 1\n```\n\n```python\nraise ValueError(x)\n```\n\n## Next\n\n"
            "```python\nnot run\n```\n")
    found = subsections(text)
    assert list(found) == ["A"]
    src = program(found["A"][1])
    # lines 10 and 14 of the text (1-based)
    assert src.splitlines()[9] == "x = 1" and src.splitlines()[13] == "raise ValueError(x)"
    with pytest.raises(ValueError) as exc:
        exec(compile(src, "doc.md", "exec"), {})
    assert exc.traceback[-1].lineno + 1 == 14  # pytest counts from 0
