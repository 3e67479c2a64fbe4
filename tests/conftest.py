"""Test-wide settings and the helpers that several test files share.

Settings: headless rendering (``MUJOCO_GL=egl`` unless set).

Fixtures
--------
gl_context
    Skips the test where no OpenGL context can be made (checked in a subprocess).
x_display
    ``DISPLAY`` of a private Xvfb server; skips only where Xvfb cannot be started.
load_script
    Import a file of ``scripts/`` as a module.
fitted_dmps
    Position and quaternion DMPs fitted to a smooth demonstration.
fitted_model
    A small fitted PCA-RBF feedback model, by seed.
"""

from __future__ import annotations

import functools
import os
import select
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

# Must be set before mujoco creates a GL context; the Makefile sets it too.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

ROOT = Path(__file__).resolve().parents[1]

# ---------------------------------------------------------------- rendering
_GL_PROBE = """
import mujoco
ctx = mujoco.GLContext(16, 16)  # the backend of MUJOCO_GL (egl, osmesa or glfw)
ctx.make_current()
ctx.free()
"""


@functools.cache
def gl_context_error() -> str | None:
    """Why no OpenGL context can be made on this machine, or None if one can.

    The probe runs in a subprocess, so that a crashing GL driver cannot take the test
    session down, and creates nothing but the context: a failure after that is a
    rendering bug and fails its test.

    Returns
    -------
    str or None
        The probe's error, or None if the context was made.
    """
    try:
        res = subprocess.run([sys.executable, "-c", _GL_PROBE], capture_output=True, text=True,
                             timeout=120, env=dict(os.environ))
    except subprocess.TimeoutExpired:
        return "creating an OpenGL context timed out"
    if res.returncode == 0:
        return None
    tail = " ".join(res.stderr.strip().splitlines()[-3:])
    return f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r}): {tail}"


@pytest.fixture(scope="session")
def gl_context() -> None:
    """Skip the test where no OpenGL context can be made (see :func:`gl_context_error`)."""
    err = gl_context_error()
    if err is not None:
        pytest.skip(err)


@pytest.fixture(scope="session")
def xvfb_server() -> Iterator[str]:
    """A private Xvfb server on a free display, for the session.

    Yields
    ------
    str
        Its display name (``":N"``; Xvfb picks the first free N itself).
    """
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb cannot be started: not installed (apt-get install xvfb, or "
                    ".ci/sysdeps.sh)")
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(write_fd), "-screen", "0", "1280x1024x24",
                             "-nolisten", "tcp"], pass_fds=(write_fd,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    os.close(write_fd)
    number = b""
    try:
        while not number.endswith(b"\n") and select.select([read_fd], [], [], 30)[0]:
            chunk = os.read(read_fd, 16)
            if not chunk:  # Xvfb exited
                break
            number += chunk
    finally:
        os.close(read_fd)
    if not number.strip().isdigit():
        proc.kill()
        _, err = proc.communicate(timeout=10)
        pytest.skip(f"Xvfb cannot be started: {err.decode(errors='replace').strip()[-300:]}")
    try:
        yield f":{int(number)}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def x_display(xvfb_server: str, monkeypatch: pytest.MonkeyPatch) -> str:
    """Point ``DISPLAY`` at the session's Xvfb server for one test (``WAYLAND_DISPLAY`` unset).

    Returns
    -------
    str
        The display name.
    """
    monkeypatch.setenv("DISPLAY", xvfb_server)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    return xvfb_server


# ---------------------------------------------------------------- scripts, fitted objects
@pytest.fixture(scope="session")
def load_script() -> Callable[[str], ModuleType]:
    """Import a file of ``scripts/`` as a module, so a test can call its ``main(argv)``.

    Returns
    -------
    callable
        ``load_script(name) -> module`` of ``scripts/{name}.py``.
    """
    from script_loader import load_script as loader  # the one implementation

    return loader


@pytest.fixture
def fitted_dmps() -> tuple[Any, Any, float]:
    """Position and quaternion DMPs fitted to a smooth 2 s demonstration.

    Returns
    -------
    (DMP, QuaternionDMP, float)
        The 3-D position DMP, the quaternion DMP and the time step [s].
    """
    from asm_envs.dmp import DMP, QuaternionDMP, quat_from_rotvec

    T, dt = 601, 1 / 300
    s = np.linspace(0, 1, T)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = np.stack([0.05 * mj, (s * (1 - s)) ** 3 * 2, -0.087 * mj], axis=1)
    Q = quat_from_rotvec(np.radians([4.0, -2.0, 3.0]) * mj[:, None])
    return DMP(3).fit(y, dt), QuaternionDMP().fit(Q, dt), dt


def _fitted_model(seed: int = 0) -> Any:
    from feedback_models import PCARBF, SupervisedSet

    rng = np.random.default_rng(seed)
    n = 1500
    t = rng.uniform(0, 1, n)
    p = (1 + 12.5 * t) * np.exp(-12.5 * t)
    u = -156.25 * t * np.exp(-12.5 * t)
    dS = rng.normal(0, 5, (n, 38))
    C = (dS[:, :1] * 0.8 + 3.0) * u[:, None]
    data = SupervisedSet(dS, p, u, C)
    model = PCARBF()
    model.fit(data, data)
    return model


@pytest.fixture(scope="session")
def fitted_model() -> Callable[..., Any]:
    """A small PCA-RBF feedback model fitted to synthetic data, by seed.

    Returns
    -------
    callable
        ``fitted_model(seed=0) -> PCARBF``: the coupling term is linear in the first
        electrode's ``dS`` and vanishes with the phase velocity ``u``.
    """
    return _fitted_model
