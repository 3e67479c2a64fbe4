"""Test-wide settings and the helpers that several test files share.

Settings: headless rendering (``MUJOCO_GL=egl`` unless set).

Fixtures
--------
gl_context
    Skips the test where no OpenGL context can be made (checked in a subprocess).
x_display
    ``DISPLAY`` of a private Xvfb server; skips only where Xvfb cannot be started.
fitted_dmps
    Position and quaternion DMPs fitted to a smooth demonstration.
fitted_model
    A small fitted PCA-RBF feedback model, by seed.
"""

from __future__ import annotations

import copy
import functools
import os
import select
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

if TYPE_CHECKING:
    from feedback_models import SupervisedSet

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


# ---------------------------------------------------------------- fitted objects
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
    return copy.deepcopy(_fit_model(seed))  # a private copy: a test may change its weights


@functools.cache
def _fit_model(seed: int) -> Any:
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


# ------------------------------------------------- synthetic feedback-model data
# Plain functions, not fixtures: the data depend on arguments, and module-level
# constants of the feedback-model tests (e.g. their kernels) are built from them.
# Test files import them with ``from conftest import ...``.
# The 2nd-order canonical system (eq. CanonicalSystem) with tau = 1: critically damped,
# p(t) = (1 + w t) exp(-w t), w = a_u / 2 = 12.5, and u = tau * dp/dt.
OMEGA = 12.5
T_END = 0.6  # p(0.6) ~ 4e-3: the primitive is essentially over


def canonical(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, u) of the analytic canonical system at times t (tau = 1)."""
    e = np.exp(-OMEGA * t)
    return (1.0 + OMEGA * t) * e, -(OMEGA**2) * t * e


def make_kernels(n: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """DMP-style test kernels: centres equally spaced in time, widths from neighbour spacing.

    These stand in for ``asm_envs.dmp.CanonicalSystem``'s kernels, which the tests
    compare against separately when that module exists.
    """
    c, _ = canonical(np.linspace(0.0, 0.5, n))
    d = np.abs(np.diff(c))
    h = 1.0 / np.r_[d, d[-1]] ** 2
    return c, h


def phase_samples(n: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Random times along a primitive and their (t, p, u)."""
    t = rng.uniform(0.0, T_END, n)
    p, u = canonical(t)
    return t, p, u


def ambiguous_task(n: int, rng: np.random.Generator, D: int = 8) -> SupervisedSet:
    """The paper's argument for PMNN, as data: the same dS maps to different C at
    different phases.

    ``C = u (a(t) - kappa) (v . dS)`` with ``a(t) = cos(2 pi t / T)`` and ``kappa``
    chosen so that ``E[u (a - kappa)] = 0``. ``dS`` is independent of the phase, so
    the best phase-blind predictor ``E[C | dS]`` is 0 and any FFNN on dS alone scores
    NMSE ~ 1, while the target is exactly of the phase-modulated form.
    """
    t, p, u = phase_samples(n, rng)
    x = rng.normal(size=(n, D))
    v = np.linspace(1.0, -1.0, D)
    a = np.cos(2 * np.pi * t / T_END)
    # kappa from the exact time average (uniform t), not the sample, for a clean task.
    tt = np.linspace(0.0, T_END, 200001)
    _, uu = canonical(tt)
    kappa = np.mean(uu * np.cos(2 * np.pi * tt / T_END)) / np.mean(uu)
    C = (u * (a - kappa) * (x @ v))[:, None]
    from feedback_models import SupervisedSet  # torch only where the data are needed

    return SupervisedSet(x, p, u, C)


def split(s: SupervisedSet, fractions: tuple[float, float] = (0.8, 0.1)):
    """Contiguous train / val / test split of an i.i.d. set."""
    n = s.n
    a = int(fractions[0] * n)
    b = a + int(fractions[1] * n)
    return s.subset(slice(0, a)), s.subset(slice(a, b)), s.subset(slice(b, n))


def random_set(n: int, rng: np.random.Generator, D: int = 6, M: int = 2,
               c_offset: float = 3.0) -> SupervisedSet:
    """Unstructured data with a non-zero target mean (so a bias-ful de-normalisation
    would show up as C != 0 at u = 0)."""
    from feedback_models import SupervisedSet

    _, p, u = phase_samples(n, rng)
    return SupervisedSet(rng.normal(size=(n, D)) * 5 + 1, p, u,
                         c_offset + rng.normal(size=(n, M)))


# ------------------------------------------------------------ synthetic dataset records
def make_demo_record(rng: np.random.Generator, roll_deg: float, setting_index: int,
                     trial: int) -> Any:
    """A small, schema-valid :class:`~asm_envs.datasets.DemoRecord` of random numbers:
    90 pose samples, 30 tactile samples, 5-11 pairs per primitive."""
    from asm_envs.datasets.hdf5 import DemoRecord, PrimitivePairs, demo_id_for
    from asm_envs.demos.records import METRIC_NAMES

    n, m = 90, 30
    prims = {}
    for i in (1, 2, 3):
        k = int(rng.integers(5, 12))
        t = np.arange(k) * 0.01
        prims[i] = PrimitivePairs(t=t, p=np.exp(-t), u=-t * np.exp(-t),
                                  dS=rng.normal(size=(k, 38)),
                                  C_target=rng.normal(size=(k, 3)))
    pose = rng.normal(size=(n, 7))
    pose[:, 3:] /= np.linalg.norm(pose[:, 3:], axis=1, keepdims=True)  # unit quaternions
    raw = {
        "t_pose": np.arange(n) / 300.0,
        "pose": pose,
        "t_tactile": np.arange(m) / 100.0,
        "tactile": rng.integers(0, 4096, size=(m, 38)).astype(np.int32),
        "segments": np.array([0, 30, 60, n]),
        "metrics": rng.random((n, len(METRIC_NAMES))),
    }
    return DemoRecord(demo_id_for(setting_index, trial), roll_deg, trial, setting_index,
                      int(rng.integers(1e9)), raw, prims)


@pytest.fixture(scope="module")
def demos_and_pmnn(tmp_path_factory):
    """A synthetic demo dataset and a PMNN bundle trained on random pairs (the RL tests'
    stand-in for the pipeline's dataset and PMNN: seconds instead of minutes)."""
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from asm_envs.datasets.hdf5 import write_dataset
    from feedback_models.data import SupervisedSet
    from feedback_models.pmnn import PMNN
    from feedback_models.policy import CouplingPolicy
    from feedback_models.training import TrainingConfig

    root = tmp_path_factory.mktemp("demos")
    rng = np.random.default_rng(0)
    demos = [make_demo_record(rng, t, i, k) for i, t in enumerate((2.5, 5.0)) for k in range(3)]
    write_dataset(root / "dataset.h5", demos, {"settings_deg": [2.5, 5.0], "seed": 0})
    models = {}
    for prim in (2, 3):
        ds, p, u = rng.normal(0, 30, (200, 38)), rng.uniform(0, 1, 200), -rng.uniform(0, 2, 200)
        s = SupervisedSet(ds, p, u, (ds[:, :3].sum(1) * 0.02 * u)[:, None])
        m = PMNN(hidden=(8,), training=TrainingConfig(max_steps=30, eval_every=10), seed=prim)
        m.fit(s, s)
        models[prim] = m
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    bundle = CouplingPolicy(models, env).save(root / "bundle")
    env.close()
    return root / "dataset.h5", bundle


# ------------------------------------------------- the authors' real trial, plain numpy
# An independent route from the authors' file to dS, for the tests that check statistics
# of the real trial: np.load, the authors' DMP loop written out, and a few array
# operations. It shares no code with asm_envs.calibration, so a statistic that agrees with
# it is right for the file, not only unchanged since it was first measured.
REAL_DT = 1.0 / 300.0  # the trial's row period [s]


def authors_unroll_direct(w: np.ndarray, start: np.ndarray, goal: np.ndarray, n: int,
                          dt: float) -> np.ndarray:
    """The authors' reset_state / set_goal / run loop, one dimension at a time, written out.

    Euler of the ODEs in their variables, in their update order; the recorded value of
    each row is the state before that row's update (their trace lags the Euler step by one).

    Parameters
    ----------
    w : ndarray, shape (D, N)
        Forcing-term weights.
    start, goal : ndarray, shape (D,)
        Start and goal of each dimension.
    n : int
        Rows to unroll; the duration is ``(n - 1) dt``.
    dt : float
        Row period [s].

    Returns
    -------
    ndarray, shape (n, D)
    """
    a_z, b_z, a_g, a_v, b_v = 25.0, 25.0 / 4, 25.0 / 2, 25.0, 25.0 / 4
    n_rfs = w.shape[1]
    tt = np.arange(n_rfs) / (n_rfs - 1) * 0.5
    c = (1 + a_z / 2 * tt) * np.exp(-a_z / 2 * tt)
    D = (np.diff(c) * 0.55) ** 2
    D = 1.0 / np.append(D, D[-1])
    tau = 0.5 / ((n - 1) * dt)
    out = np.empty((n, w.shape[0]))
    for d in range(w.shape[0]):
        y, yd, z, x, v = start[d], 0.0, 0.0, 1.0, 0.0
        g, G = start[d], goal[d]
        for k in range(n):
            out[k, d] = y
            psi = np.exp(-0.5 * (x - c) ** 2 * D)
            f = np.sum(v * w[d] * psi) / np.sum(psi + 1e-10)
            y = yd * dt + y
            zd = (a_z * (b_z * (g - y) - z) + f) * tau
            yd = z * tau
            z = zd * dt + z
            vd = a_v * (b_v * (0 - x) - v) * tau
            xd = v * tau
            x = xd * dt + x
            v = vd * dt + v
            g = a_g * (G - g) * tau * dt + g
    return out


@functools.cache
def plain_real_trial(path: Path, prim: int) -> dict[str, np.ndarray]:
    """One primitive of a real trial file, straight from the file, in plain numpy.

    Channels in the file's order (LF1-19, then RF1-19). ``S_actual`` is the counts minus
    the mean of primitive 1's first 5 rows (the authors' offset), ``S_expected`` the
    authors' loop over the file's sensor DMPs (``sense_R_LF``, ``sense_R_RF``), and the
    100 Hz updates are the first row and every row where some channel changes.

    Parameters
    ----------
    path : Path
        A real trial ``.npz`` (``asm_envs/data/real_robot/``).
    prim : {1, 2, 3}
        The primitive.

    Returns
    -------
    dict
        ``counts`` (n_rows, 38) raw counts, ``ds_rows`` (n_rows, 38) ``dS`` on the 300 Hz
        rows, ``updates`` the row index of each update, ``ds`` and ``raw``: ``dS`` and the
        counts at the updates (k, 38).
    """
    with np.load(path, allow_pickle=False) as z:
        f = {k: z[k] for k in z.files}
    counts = np.hstack([f[f"prim{prim}/sense_LF"], f[f"prim{prim}/sense_RF"]]).astype(float)
    offset = np.hstack([f["prim1/sense_LF"][:5], f["prim1/sense_RF"][:5]]).mean(axis=0)
    n = len(counts)
    expected = np.hstack([
        authors_unroll_direct(f[f"nominal_dmp/{m}/prim{prim}/w"],
                              f[f"nominal_dmp/{m}/prim{prim}/start"].ravel(),
                              f[f"nominal_dmp/{m}/prim{prim}/goal"].ravel(), n, REAL_DT)
        for m in ("sense_R_LF", "sense_R_RF")])
    ds_rows = counts - offset - expected
    updates = np.flatnonzero(np.r_[True, np.any(np.diff(counts, axis=0) != 0, axis=1)])
    out = {"counts": counts, "ds_rows": ds_rows, "updates": updates,
           "ds": ds_rows[updates], "raw": counts[updates]}
    for a in out.values():
        a.setflags(write=False)  # cached: shared by every test that asks
    return out


def press_on_board(sim: Any, roll_deg: float, hold_steps: int = 450,
                   pitch_deg: float = 0.0) -> None:
    """Descend rigidly (no roll compliance) onto the board and hold 1 N with force control.

    Parameters
    ----------
    sim : asm_envs.sim.ScrapingSim
        The simulator; reset here at the given tilt, seed 0.
    roll_deg, pitch_deg : float
        The board's tilt [deg].
    hold_steps : int
        300 Hz control steps held at 1 N after the 2.6 s descent.
    """
    from asm_envs.demos.demonstrator import minimum_jerk

    sim.reset(roll_deg=roll_deg, pitch_deg=pitch_deg, seed=0)
    home = sim.geometry.home_pos
    n = 780
    for k in range(n):
        z = home[2] + (-0.0005 - home[2]) * float(minimum_jerk(np.array((k + 1) / n)))
        sim.step(np.r_[home[0], home[1], z, 1.0, 0, 0, 0], force_control=False,
                 roll_compliance=False)
    pose = np.r_[home[0], home[1], -0.0005, 1.0, 0, 0, 0]
    for _ in range(hold_steps):
        sim.step(pose, force_control=True, roll_compliance=False)


@functools.cache
def zero_action_episode_steps(env_id: str, seed: int = 0, roll_deg: float | None = None
                              ) -> int:
    """Env steps of one zero-action episode of ``env_id`` through Gymnasium, measured (an
    episode's length follows the default skill, so tests measure it rather than write it
    down). Cached per argument set."""
    import gymnasium as gym

    import asm_envs  # noqa: F401  (registers the ids)

    env = gym.make(env_id)
    env.reset(seed=seed, options=None if roll_deg is None else {"roll_deg": roll_deg})
    steps, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        steps, done = steps + 1, term or trunc
    env.close()
    return steps
