"""Tests of the real trial as supervised pairs (:mod:`asm_envs.datasets.real_pairs`).

Properties: the coupling-term extraction inverts a rollout of our own quaternion DMP
driven by a known coupling term, in both conventions (the authors' ``tau = 2 T`` with
their published forcing term, and ours through :func:`real_coupling_target`); the real
trial's roll coupling term is finite and of the order of the authors' published spread;
the pairs are the trial's ``dS`` in the simulator's channel order, on the electrode
updates, with our phase, for both shipped trials (the second one, hand 208 at about +6.25
deg, in the same layout), whose larger tilt gives the larger real roll correction.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from asm_envs.calibration import (
    CHANNEL_NAMES,
    authors_forcing,
    authors_phase,
    expected_traces,
    load_real_trial,
)
from asm_envs.calibration.dataset_stats import PUBLISHED_C_ROLL_STD, SIM_CHANNEL_NAMES
from asm_envs.calibration.real_trial import DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.real_pairs import (
    CONVENTIONS,
    authors_smooth_orientation,
    channel_permutation,
    coupling_residual,
    real_coupling_target,
    real_pairs,
    relative_rotation,
)
from asm_envs.dmp import CanonicalSystem, QuaternionDMP, quat_euler_derivatives

DT = 1.0 / 300.0


@pytest.fixture(scope="module")
def trial():
    return load_real_trial()


@pytest.fixture(scope="module", params=[DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH],
                ids=["setting2", "hand208"])
def shipped(request):
    """Each shipped real trial: the extraction must not assume the first one's layout."""
    return load_real_trial(request.param)


def _known_coupling(n: int, seed: int) -> np.ndarray:
    """A smooth coupling term (rad) that starts at 0, with a random amplitude per axis."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)
    amp = rng.uniform(2.0, 12.0, size=3) * rng.choice([-1.0, 1.0], size=3)
    shape = np.sin(np.pi * s) ** 2 + 0.5 * np.sin(3 * np.pi * s) * s
    return shape[:, None] * amp[None, :]


@pytest.mark.parametrize("prim_index", [2, 3])
def test_authors_convention_extraction_recovers_known_coupling(trial, prim_index):
    prim = trial.primitive(prim_index)
    nom = prim.nominal["orientation"]
    n, T = prim.n_rows, prim.duration
    x, v = authors_phase(n, T, DT)
    f = authors_forcing(nom.w, x, v)
    C_known = _known_coupling(n, seed=prim_index)
    # Our quaternion DMP at tau = 2 T with the authors' forcing term is their system.
    traj = QuaternionDMP().rollout(n, DT, Q0=prim.quaternion[0], goal=nom.goal, tau=2 * T,
                                   coupling=f + C_known)
    C = coupling_residual(traj.Q, traj.omega, traj.domega, DT, 2 * T, nom.goal) - f
    np.testing.assert_allclose(C, C_known, atol=1e-7)
    # the same trajectory read at the wrong time constant does not give it back
    C_wrong = coupling_residual(traj.Q, traj.omega, traj.domega, DT, T, nom.goal) - f
    assert np.max(np.abs(C_wrong - C_known)) > 1.0


@pytest.mark.parametrize("prim_index", [2, 3])
def test_our_convention_extraction_recovers_known_coupling(trial, prim_index):
    prim = trial.primitive(prim_index)
    nom = prim.nominal["orientation"]
    n, T = prim.n_rows, prim.duration
    x, v = authors_phase(n, T, DT)
    Q0 = prim.quaternion[0]
    # The published nominal motion from rest, then its forcing term in our convention.
    q_nom = QuaternionDMP().rollout(n, DT, Q0=Q0, goal=nom.goal, tau=2 * T,
                                    coupling=authors_forcing(nom.w, x, v))
    f_ours = coupling_residual(q_nom.Q, q_nom.omega, q_nom.domega, DT, T, nom.goal)
    C_known = _known_coupling(n, seed=10 + prim_index)
    demo = QuaternionDMP().rollout(n, DT, Q0=Q0, goal=nom.goal, tau=T,
                                   coupling=f_ours + C_known)
    fake = dataclasses.replace(prim, quaternion=demo.Q)
    ct = real_coupling_target(fake, convention="ours", smoothing="none")
    assert ct.tau == pytest.approx(T)
    np.testing.assert_allclose(ct.Q_nominal, q_nom.Q, atol=1e-9)
    # the last two accelerations of a finite-difference derivative are extrapolated
    np.testing.assert_allclose(ct.C[:-2], C_known[:-2], atol=1e-6)


#: RMS of the real trial's roll coupling term over the authors' published std of it (their
#: ``var_ground_truth``, :data:`PUBLISHED_C_ROLL_STD`), per (convention, primitive), as
#: measured by this code at commit d714b9c: a regression pin around an independent scale.
C_ROLL_RATIO_PIN = {("ours", 2): 0.224, ("ours", 3): 1.001,
                    ("authors", 2): 0.277, ("authors", 3): 1.227}
#: The band spans a factor of 2 (sqrt 2 either side), so a factor-2 error falls outside.
C_ROLL_RATIO_BAND = np.sqrt(2.0)


def test_real_roll_coupling_is_finite_and_of_the_published_order(trial):
    assert {conv for conv, _ in C_ROLL_RATIO_PIN} == set(CONVENTIONS)
    for (conv, i), pinned in C_ROLL_RATIO_PIN.items():
        ct = real_coupling_target(trial.primitive(i), convention=conv)
        assert ct.C.shape == (trial.primitive(i).n_rows, 3)
        assert np.all(np.isfinite(ct.C))
        rms = float(np.sqrt(np.mean(ct.roll ** 2)))
        # One trial at the lowest tilt (2.5 deg) against the spread over all four settings
        # (2.5-10 deg): of that order, and within sqrt 2 of what was measured, so that a
        # unit error (1/57 for degrees), a wrong tau^2 scale (1/4) or a factor 2 fails.
        ratio = rms / PUBLISHED_C_ROLL_STD[i]
        assert pinned / C_ROLL_RATIO_BAND < ratio < pinned * C_ROLL_RATIO_BAND, (conv, i, ratio)
        assert np.std(ct.roll) > 0.1


def test_smoothing_of_a_constant_rate_rotation_keeps_its_rate():
    n = 900
    rate = np.array([0.0, 0.05, 0.02])  # rad/s
    t = np.arange(n) * DT
    from asm_envs.dmp import quat_exp, quat_mul

    q0 = np.array([0.0246, -0.031, 0.884, 0.4658])
    q0 /= np.linalg.norm(q0)
    Q = quat_mul(quat_exp(0.5 * t[:, None] * rate[None, :]), q0)
    Qs, omega, domega = authors_smooth_orientation(Q, DT)
    # The filter starts from rest at both ends (as MATLAB's filtfilt does), so a ramp is
    # kept only 1 s (about 7 time constants at 1.5 Hz) away from them.
    inner = slice(300, n - 300)
    np.testing.assert_allclose(omega[inner], np.broadcast_to(rate, omega[inner].shape),
                               atol=5e-4)
    assert np.max(np.abs(domega[inner])) < 1e-3
    assert np.degrees(np.max(np.abs(relative_rotation(Qs[inner], Q[inner])))) < 1e-2


def test_channel_permutation_follows_the_finger_maps():
    perm = channel_permutation("rf_first")
    assert sorted(perm.tolist()) == list(range(38))
    assert [CHANNEL_NAMES[k] for k in perm] == list(SIM_CHANNEL_NAMES)
    assert CHANNEL_NAMES[perm[0]] == "RF1" and CHANNEL_NAMES[perm[19]] == "LF1"
    np.testing.assert_array_equal(channel_permutation("lf_first"), np.arange(38))
    with pytest.raises(ValueError, match="finger_map"):
        channel_permutation("left")


def test_real_pairs_are_the_trials_ds_on_the_electrode_updates(shipped):
    trial = shipped
    pairs = real_pairs(trial)
    traces = {e.primitive: e for e in expected_traces(trial)}
    perm = channel_permutation("rf_first")
    for i in (2, 3):
        prim = trial.primitive(i)
        pp = pairs[i]
        rows = prim.update_rows
        assert pp.dS.shape == (len(rows), 38)
        np.testing.assert_array_equal(pp.dS, traces[i].ds[rows][:, perm])
        np.testing.assert_allclose(pp.t, rows * DT)
        p, u = CanonicalSystem().phase(pp.t, prim.duration)
        np.testing.assert_allclose(pp.p, p)
        np.testing.assert_allclose(pp.u, u)
        assert pp.p[0] == 1.0 and np.all(np.diff(pp.p) < 0) and np.all(pp.u <= 0)
        ct = real_coupling_target(prim)
        np.testing.assert_allclose(pp.C_target[:, ROLL_AXIS], ct.roll[rows])
        for conv in CONVENTIONS:
            assert np.all(np.isfinite(real_pairs(trial, convention=conv,
                                                 primitives=(i,))[i].C_target))
    swapped = real_pairs(trial, finger_map="lf_first")
    np.testing.assert_array_equal(swapped[2].dS[:, :19], pairs[2].dS[:, 19:])


@pytest.mark.parametrize("prim_index", [2, 3])
def test_our_extraction_replays_the_demo_exactly(shipped, prim_index):
    prim = shipped.primitive(prim_index)
    ct = real_coupling_target(prim)
    replay = QuaternionDMP().rollout(prim.n_rows, DT, Q0=ct.Q[0], goal=ct.goal, tau=ct.tau,
                                     omega0=ct.omega[0], domega0=ct.domega[0],
                                     coupling=ct.forcing + ct.C)
    assert np.max(np.abs(relative_rotation(replay.Q, ct.Q))) < 1e-9
    w, _ = quat_euler_derivatives(ct.Q, DT)
    np.testing.assert_allclose(ct.omega, w)


def test_the_larger_tilt_gives_the_larger_real_roll_correction(trial):
    # The hand-208 trial (about +6.25 deg) was corrected further than setting 2 (+2.5
    # deg): its roll relative to the nominal plan and its roll coupling term are larger
    # in both primitives, so the extraction reads the same axis on both files.
    other = load_real_trial(HAND208_TRIAL_PATH)
    for i in (2, 3):
        low, high = (real_coupling_target(t.primitive(i)) for t in (trial, other))
        assert high.roll.mean() > low.roll.mean() > 0
        assert high.roll_deviation_deg.mean() > low.roll_deviation_deg.mean() > 0


def test_bad_arguments_are_rejected(trial):
    with pytest.raises(ValueError, match="convention"):
        real_coupling_target(trial.primitive(2), convention="mine")
    with pytest.raises(ValueError, match="smoothing"):
        real_coupling_target(trial.primitive(2), smoothing="heavy")
    with pytest.raises(ValueError, match="index"):
        real_pairs(trial, primitives=(4,))
