"""Tactile informativeness: the tilt reaches the electrodes through contact mechanics."""

from __future__ import annotations

import numpy as np
import pytest

from asm_envs.demos import Demo, collect_demos, nominal_trajectory, run_episode
from asm_envs.sim import ScrapingSim

SETTINGS = (0.0, 2.5, 5.0, 7.5, 10.0)
N_DEMOS = 15


def _feature(d: Demo) -> np.ndarray:
    """Time-averaged electrode counts over primitives 2-3."""
    lo = d.tactile_slice(1).start
    hi = d.tactile_slice(2).stop
    return d.tactile[lo:hi].mean(axis=0)


def _ridge_loo_r2(x: np.ndarray, y: np.ndarray, lam: float) -> float:
    """Leave-one-demo-out R^2 of ridge regression on standardised features."""
    n = len(y)
    pred = np.empty(n)
    for i in range(n):
        m = np.arange(n) != i
        mu, sd = x[m].mean(0), x[m].std(0) + 1e-9
        a = (x[m] - mu) / sd
        ym = y[m].mean()
        w = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ (y[m] - ym))
        pred[i] = ((x[i] - mu) / sd) @ w + ym
    return 1.0 - float(((pred - y) ** 2).sum() / ((y - y.mean()) ** 2).sum())


@pytest.fixture(scope="module")
def data():
    sim = ScrapingSim()
    plan = nominal_trajectory(sim.geometry, sim.dt)
    # expected traces: the nominal plan unrolled at 0 deg with z force control (paper step 2)
    expected = [run_episode(sim, plan, roll_deg=0.0, seed=1000 + i) for i in range(N_DEMOS)]
    corrected = collect_demos(SETTINGS, n_demos=N_DEMOS, seed=3, mode="corrected",
                              plan=plan, progress=False, sim=sim)
    return expected, corrected


@pytest.mark.slow
def test_ridge_from_tactile_deviation_predicts_tilt(data) -> None:
    expected, corrected = data
    s_exp = np.mean([_feature(d) for d in expected], axis=0)
    x = np.array([_feature(d) for d in corrected]) - s_exp
    y = np.array([d.roll_deg for d in corrected])
    r2 = _ridge_loo_r2(x, y, lam=10.0)
    assert r2 >= 0.9, r2


@pytest.mark.slow
def test_zero_tilt_deviation_is_small_against_the_tilt_signal(data) -> None:
    """At 0 deg a corrected demo differs from the nominal unrolls only by its protocol.

    The corrected demos run the roll-torque loop, the unrolls do not (as on the real robot,
    whose trial shows a constant offset that the protocol may cause), so even at 0 deg the
    torsion the fingertips feel changes slightly; it must stay far below what a tilt does.
    """
    expected, corrected = data
    f_exp = np.array([_feature(d) for d in expected])
    mean, sd = f_exp.mean(0), f_exp.std(0, ddof=1)
    dev = {s: np.array([_feature(d) for d in corrected if d.roll_deg == s]) - mean
           for s in SETTINGS}
    rms = {s: float(np.sqrt(np.mean(v**2))) for s, v in dev.items()}
    assert rms[0.0] <= 0.25 * rms[10.0], rms
    # the deviation grows with the tilt
    assert rms[2.5] < rms[5.0] < rms[7.5] < rms[10.0], rms
    # ... and at 10 deg the most affected channels leave the unrolls' noise band in every demo
    band = 3.0 * sd * np.sqrt(1.0 + 1.0 / N_DEMOS)  # one new demo vs the mean of N
    outside10 = (np.abs(dev[10.0]) > band).sum(axis=1)
    assert np.all(outside10 >= 2), outside10
