"""SkillStepper reproduces the DMP core's discretisation step by step."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asm_envs.dmp import quat_from_rotvec
from asm_envs.skills import SkillStepper, _kernel, load_default_skill

SKILL = load_default_skill()
#: Both integrator paths where numba exists, else the Python one only.
COMPILED = (True, False) if _kernel.enabled() else (False,)


def _run(stepper, C):
    Y, V, Q, W, A, AR = [], [], [], [], [], []
    for k in range(C.shape[0] - 1):
        y, v, q, w = stepper.state()
        Y.append(y), V.append(v), Q.append(q), W.append(w)
        stepper.step(*C[k])
        A.append(stepper.acc_pos), AR.append(stepper.acc_rot)
    y, v, q, w = stepper.state()
    Y.append(y), V.append(v), Q.append(q), W.append(w)
    return [np.array(x) for x in (Y, V, Q, W, A, AR)]


@pytest.mark.parametrize("numba", ["1", "0"])
def test_zero_coupling_reproduces_the_plan(monkeypatch, numba):
    monkeypatch.setenv("ASM_ENVS_DMP_NUMBA", numba)
    skill = load_default_skill()  # fresh: plan() is cached per instance
    plan = skill.plan()
    stepper = SkillStepper(skill)
    assert stepper.compiled == (numba == "1" and _kernel.enabled())
    poses = []
    while not stepper.done:
        poses.append(stepper.pose())
        stepper.step()
    poses.append(stepper.pose())
    np.testing.assert_allclose(np.array(poses), plan.poses, rtol=0, atol=1e-10)
    with pytest.raises(RuntimeError, match="reset"):
        stepper.step()
    stepper.reset()
    assert stepper.primitive == 1 and stepper.k == 0 and not stepper.done


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), primitive=st.sampled_from([1, 2, 3]),
       scale=st.floats(0.0, 30.0))
def test_coupled_steps_equal_core_rollout(seed, primitive, scale):
    """Any coupling sequence and start state: stepper == rollout(coupling=array) to 1e-10."""
    rng = np.random.default_rng(seed)
    prim = SKILL.primitives[primitive - 1]
    n = prim.n_steps + 1
    C = rng.normal(size=(n, 6)) * np.r_[np.full(3, 0.02 * scale), np.full(3, scale)]
    y0 = prim.pos.y0 + rng.normal(scale=0.01, size=3)
    dy0, ddy0 = rng.normal(scale=0.02, size=3), rng.normal(scale=0.1, size=3)
    Q0 = quat_from_rotvec(rng.normal(scale=0.2, size=3))
    w0, dw0 = rng.normal(scale=0.1, size=3), rng.normal(scale=0.5, size=3)
    runs = []
    for compiled in COMPILED:
        stepper = SkillStepper(SKILL, compiled=compiled)
        stepper.reset(primitive, (y0, dy0, ddy0, Q0, w0, dw0))
        runs.append(_run(stepper, C))
    old = os.environ.get("ASM_ENVS_DMP_NUMBA")
    try:
        for numba in ("1", "0"):  # the core's compiled and pure-Python paths
            os.environ["ASM_ENVS_DMP_NUMBA"] = numba
            tp = prim.pos.rollout(n, SKILL.dt, y0=y0, dy0=dy0, ddy0=ddy0, coupling=C[:, :3])
            tq = prim.quat.rollout(n, SKILL.dt, Q0=Q0, omega0=w0, domega0=dw0,
                                   coupling=C[:, 3:])
            tol = dict(rtol=0, atol=1e-10)
            for Y, V, Q, W, A, AR in runs:
                _compare(Y, V, Q, W, A, AR, tp, tq, tol)
    finally:
        if old is None:
            os.environ.pop("ASM_ENVS_DMP_NUMBA", None)
        else:
            os.environ["ASM_ENVS_DMP_NUMBA"] = old


def _compare(Y, V, Q, W, A, AR, tp, tq, tol):
    np.testing.assert_allclose(Y, tp.y, **tol)
    np.testing.assert_allclose(V, tp.dy, **tol)
    np.testing.assert_allclose(Q, tq.Q, **tol)
    np.testing.assert_allclose(W, tq.omega, **tol)
    # accelerations are O(C / tau^2); compare relative to their scale
    np.testing.assert_allclose(A, tp.ddy[:-1], rtol=0, atol=1e-10 * max(1, np.abs(A).max()))
    np.testing.assert_allclose(AR, tq.domega[:-1], rtol=0,
                               atol=1e-10 * max(1, np.abs(AR).max()))


@pytest.mark.parametrize("compiled", COMPILED)
def test_hand_over_uses_the_end_state(compiled):
    """The next primitive starts where the coupled one ended, goal by Nemec & Ude."""
    stepper = SkillStepper(SKILL, compiled=compiled)
    stepper.reset(2)
    n = stepper.n_steps
    for _ in range(n - 1):
        stepper.step(0.0, 0.0, 0.0, 0.0, 20.0, 0.0)
    y, v, q, w = stepper.state()
    stepper.step(0.0, 0.0, 0.0, 0.0, 20.0, 0.0)
    assert stepper.primitive == 3 and stepper.k == 0
    # state after the last step = Euler step from the one before
    y3, v3, q3, w3 = stepper.state()
    np.testing.assert_allclose(y3, y + SKILL.dt * v, atol=1e-15)
    # the evolving goal starts off the nominal goal (it absorbs the held correction)
    prim3 = SKILL.primitives[2]
    assert not np.allclose(stepper._qg[0], prim3.quat.goal, atol=1e-6)


def test_compiled_and_python_paths_agree():
    if len(COMPILED) < 2:
        pytest.skip("numba not available")
    rng = np.random.default_rng(5)
    C = rng.normal(size=(SKILL.primitive_starts()[3], 6)) * [0.01] * 3 + [0, 0, 0, 5, 5, 5]
    out = []
    for compiled in COMPILED:
        st_ = SkillStepper(SKILL, compiled=compiled)
        poses = []
        for c in C:
            poses.append(st_.pose())
            st_.step(*c)
        out.append(np.array(poses))
        assert st_.done
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)


def test_phase_and_validation():
    stepper = SkillStepper(SKILL)
    assert stepper.phase() == (1.0, 0.0)
    stepper.step()
    p, u = stepper.phase()
    assert p < 1.0 and u < 0.0
    with pytest.raises(ValueError, match="primitive=0"):
        stepper.reset(0)
