"""The simulator's numba kernels give the numpy path's results bit for bit.

numba is optional: without it only the numpy path runs and these comparisons are skipped.
Each comparison runs the same episode (or the same inputs) through both paths and asks
for exact equality: tactile counts, pad and edge loads, fingertip loads, paint cells,
metrics and the filter and drift state of the electronics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from asm_envs.demos import nominal_trajectory
from asm_envs.sim import ScrapingSim, _kernel
from asm_envs.sim.paint import PaintGrid
from asm_envs.sim.tactile import BioTacArray, default_pad_layout

needs_numba = pytest.mark.skipif(not _kernel.enabled(), reason="numba not installed or off")


def _episode(sim: ScrapingSim, roll_deg: float, pitch_deg: float, seed: int,
             compliance: bool) -> dict[str, list]:
    """Run the teacher's nominal plan; record every quantity the 100 Hz pass produces."""
    plan = nominal_trajectory(sim.geometry, sim.dt)
    b1 = plan.boundaries[0]
    sim.reset(roll_deg=roll_deg, pitch_deg=pitch_deg, seed=seed)
    rec: dict[str, list] = {k: [] for k in ("tactile", "loads", "shear", "torque", "metrics",
                                            "filtered", "drift", "mask", "unstable")}
    for k in range(plan.n_steps):
        sim.step(plan(k), force_control=k >= b1, roll_compliance=compliance and k >= b1)
        if sim.new_tactile:
            rec["tactile"].append(sim.tactile.copy())
            rec["loads"].append(np.r_[sim.pad_forces.ravel(), sim.edge_forces])
            rec["shear"].append(sim.fingertip_forces.copy())
            rec["torque"].append(sim.fingertip_torques.copy())
            rec["metrics"].append(list(sim.metrics().values()))
            rec["filtered"].append(sim.tactile_model._filtered.copy())
            rec["drift"].append(sim.tactile_model._drift.copy())
            rec["unstable"].append(sim.sim_unstable)
    rec["mask"].append(sim.paint.mask.copy())
    return rec


@needs_numba
@pytest.mark.parametrize(("roll_deg", "pitch_deg", "seed", "compliance"),
                         [(7.5, 0.0, 1, True), (-12.0, 3.0, 2, False)])
def test_compiled_simulator_matches_numpy_bit_for_bit(roll_deg, pitch_deg, seed, compliance):
    fast = ScrapingSim(compiled=True)
    slow = ScrapingSim(compiled=False)
    assert fast.compiled and fast.tactile_model.compiled and fast.paint.compiled
    assert not (slow.compiled or slow.tactile_model.compiled or slow.paint.compiled)
    a = _episode(fast, roll_deg, pitch_deg, seed, compliance)
    b = _episode(slow, roll_deg, pitch_deg, seed, compliance)
    assert len(a["tactile"]) == len(b["tactile"]) > 100
    for key in a:
        np.testing.assert_array_equal(np.array(a[key]), np.array(b[key]), err_msg=key)
    # the episode exercised what the kernels compute: contacts, paint, a moving filter
    assert np.array(a["loads"]).max() > 0.1
    assert a["metrics"][-1][0] > 0.3  # paint removed
    assert not a["mask"][0].all()


@needs_numba
def test_tactile_kernel_matches_numpy_on_random_loads():
    pos, nrm = default_pad_layout(4, 3)
    fast = BioTacArray(pos, nrm, compiled=True)
    slow = BioTacArray(pos, nrm, compiled=False)
    for model in (fast, slow):
        model.reset(np.random.default_rng(5))
    rng = np.random.default_rng(0)
    out = np.empty(fast.n_channels, dtype=np.int32)
    for i in range(300):
        # from no contact to forces that close (and saturate) the film
        scale = 10.0 ** rng.uniform(-3, 1.5)
        f = np.abs(rng.normal(0, scale, (2, fast.n_pads))) * (rng.random((2, fast.n_pads)) < 0.7)
        t = rng.normal(0, scale, (2, 3))
        q = rng.normal(0, 0.01 * scale, (2, 3))
        got = fast.sample(f, t, q, out=out) if i % 2 else fast.sample(f, t, q)
        want = slow.sample(f, t, q)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(fast._filtered, slow._filtered)
        np.testing.assert_array_equal(fast._drift, slow._drift)
    assert (want == 0).sum() + (want == 4095).sum() < want.size  # not all clipped
    # the same random stream afterwards
    assert fast._rng.random() == slow._rng.random()


@needs_numba
def test_tactile_kernel_rejects_bad_shapes():
    pos, nrm = default_pad_layout(4, 3)
    model = BioTacArray(pos, nrm, compiled=True)
    model.reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match="must be"):
        model.sample(np.zeros((2, 5)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="int32"):
        model.sample(np.zeros((2, 12)), np.zeros((2, 3)), np.zeros((2, 3)),
                     out=np.zeros(38, dtype=np.int64))


@needs_numba
def test_paint_kernel_matches_python_loop():
    rng = np.random.default_rng(3)
    fast, slow = PaintGrid(compiled=True), PaintGrid(compiled=False)
    prev = None
    y = -0.04
    for _ in range(100):
        # a jittery stroke along +y, partly off the strip across it
        y += rng.uniform(0.0, 0.0012)
        pts = np.c_[np.linspace(-0.008, 0.008, 7) + rng.normal(0, 0.002, 7),
                    y + rng.normal(0, 0.0005, 7)]
        loaded = rng.random(7) < 0.4
        assert fast.scrape(pts, loaded, 0.0008, prev) == slow.scrape(pts, loaded, 0.0008, prev)
        np.testing.assert_array_equal(fast.mask, slow.mask)
        prev = pts
    assert 0.2 < fast.fraction_removed < 1.0
    # a non-finite loaded point takes the Python path, which raises as it always has
    bad = pts.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError):
        fast.scrape(bad, np.ones(7, dtype=bool), 0.0008)
    np.testing.assert_array_equal(fast.mask, slow.mask)


@needs_numba
def test_load_averaging_kernels_match_the_numpy_period_means():
    """accumulate_loads + average_loads over a period equal the numpy path's sums and mean,
    bit for bit, on random contact lists (the whole-episode test above covers simulated
    ones)."""
    rng = np.random.default_rng(5)
    n_f, n_pads, n_edge, n_geom = 2, 10, 7, 40
    n_roles = n_f * n_pads + n_edge
    role_lut = rng.integers(-1, n_roles, n_geom)
    finger_ids = np.array([3, 5])
    force_adr, torque_adr = np.array([0, 6]), np.array([3, 9])
    weight = 9.81 * 0.02
    sums = [np.zeros((n_f, n_pads)), np.zeros((n_f, 3)), np.zeros((n_f, 3))]
    ref = [np.zeros((n_f, n_pads)), np.zeros((n_f, 3)), np.zeros((n_f, 3))]
    loads, shear, torque = np.zeros(n_roles), np.zeros((n_f, 3)), np.zeros((n_f, 3))
    k = 3
    for step in range(k):
        ncon = int(rng.integers(0, 30))
        geom = rng.integers(0, n_geom, (ncon, 2))
        adr = rng.integers(0, 90, ncon)
        efc = rng.random(90) * 10.0 ** rng.uniform(-3, 1, 90)
        xmat, sensor = rng.normal(size=(8, 9)), rng.normal(size=12)
        # the numpy path of ScrapingSim._numpy_loads
        role = np.maximum(role_lut[geom[:, 0]], role_lut[geom[:, 1]])
        keep = role >= 0
        want = np.bincount(role[keep], weights=efc[adr[keep]], minlength=n_roles)
        want_shear = np.stack([xmat[b, 6:9] * weight - sensor[a:a + 3]
                               for b, a in zip(finger_ids, force_adr, strict=True)])
        want_torque = np.stack([-sensor[a:a + 3] for a in torque_adr])
        if step < k - 1:  # a step between samples: added to the sums
            _kernel.accumulate_loads(geom, adr, efc, role_lut, loads, xmat, sensor, finger_ids,
                                     force_adr, torque_adr, weight, shear, torque, *sums)
            np.testing.assert_array_equal(loads, want)
            ref[0] += want[: n_f * n_pads].reshape(n_f, n_pads)
            ref[1] += want_shear
            ref[2] += want_torque
            for got, exp in zip(sums, ref, strict=True):
                np.testing.assert_array_equal(got, exp)
        else:  # the sample's step: its own loads, then the period's mean
            loads[:] = want
            shear[:] = want_shear
            torque[:] = want_torque
            _kernel.average_loads(loads, shear, torque, *sums, float(k))
            np.testing.assert_array_equal(
                loads[: n_f * n_pads],
                ((ref[0] + want[: n_f * n_pads].reshape(n_f, n_pads)) / k).ravel())
            np.testing.assert_array_equal(shear, (ref[1] + want_shear) / k)
            np.testing.assert_array_equal(torque, (ref[2] + want_torque) / k)
            np.testing.assert_array_equal(loads[n_f * n_pads:], want[n_f * n_pads:])
            assert all(not a.any() for a in sums)  # reset for the next period


@needs_numba
def test_control_targets_kernel_matches_the_python_step_arithmetic():
    """control_targets is quat_to_zxy and the two PI updates of ScrapingSim.step's Python
    path, bit for bit, through saturation, the off path and unnormalised quaternions."""
    from asm_envs.sim.controllers import (
        ForceControlConfig,
        PIForceController,
        PIRollTorqueController,
        RollControlConfig,
    )
    from asm_envs.sim.simulator import quat_to_zxy

    rng = np.random.default_rng(11)
    dt = 1.0 / 300.0
    py = [PIForceController(ForceControlConfig(), dt), PIRollTorqueController(RollControlConfig(),
                                                                              dt)]
    state = np.zeros((2, 4))
    params = np.stack([c.params for c in py])
    home, z_ff = np.array([0.01, -0.03, 0.09]), 0.0123
    ctrl = np.zeros(8)
    saturated = off = 0
    for i in range(400):
        pose = np.r_[rng.normal(0, 0.05, 3), rng.normal(size=4) * rng.uniform(0.5, 1.5)]
        fz = rng.normal(0, 400.0 if i % 7 == 0 else 1.0)
        tau = rng.normal(0, 2.0 if i % 5 == 0 else 0.05)
        f_on, r_on = bool(rng.random() < 0.8), bool(rng.random() < 0.7)
        assert _kernel.control_targets(pose, home, z_ff, params, state, fz, tau, f_on, r_on,
                                       ctrl)
        x, y, z, qw, qx, qy, qz = pose.tolist()
        n2 = qw * qw + qx * qx + qy * qy + qz * qz
        if abs(n2 - 1.0) > 1e-12:
            inv = 1.0 / math.sqrt(n2)
            qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
        yaw, pitch, roll = quat_to_zxy(qw, qx, qy, qz)
        z += py[0].update(fz, f_on)
        roll += py[1].update(tau, r_on)
        want = [x - home[0], y - home[1], z - home[2] + z_ff, yaw, pitch, roll]
        assert ctrl[:6].tolist() == want, i
        for c, row in zip(py, state, strict=True):
            assert row.tolist() == [c.meas, c.integral, c.offset, float(c.active)], i
        saturated += sum(abs(c.offset) == c.limit for c in py)
        off += not f_on
    assert saturated > 5 and off > 20  # both branches ran
    bad = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    before = ctrl.copy()
    assert not _kernel.control_targets(bad, home, z_ff, params, state, 0.0, 0.0, True, True,
                                       ctrl)
    np.testing.assert_array_equal(ctrl, before)  # nothing written for a bad pose


def test_pairwise_sum_is_numpys_order():
    # the kernel's summation (compiled when numba is there), against np.sum
    rng = np.random.default_rng(1)
    for n in (1, 5, 7, 8, 9, 16, 17, 127, 128, 129, 300, 1000):
        a = rng.random(n) * 10.0 ** rng.uniform(-6, 3, n)
        assert _kernel._pairwise_sum(a, 0, n) == float(a.sum())
        b = np.r_[np.ones(4), a]
        assert _kernel._pairwise_sum(b, 4, n) == float(b[4:].sum())


def test_switch_off_gives_numpy_paths(monkeypatch):
    monkeypatch.setenv("ASM_ENVS_DMP_NUMBA", "0")
    sim = ScrapingSim()
    assert not (sim.compiled or sim.tactile_model.compiled or sim.paint.compiled)
    with pytest.raises(ValueError, match="numba"):
        ScrapingSim(compiled=True)


def test_record_into_matches_the_properties():
    sim = ScrapingSim()
    plan = nominal_trajectory(sim.geometry, sim.dt)
    sim.reset(roll_deg=5.0, seed=0)
    for k in range(plan.boundaries[0] + 60):
        sim.step(plan(k), force_control=k >= plan.boundaries[0], roll_compliance=False)
    pose, wrench, metrics = np.empty(7), np.empty(6), np.empty(6)
    sim.record_into(pose, wrench, metrics)
    np.testing.assert_array_equal(pose, sim.pose)
    np.testing.assert_array_equal(wrench, sim.wrench)
    want = [sim.paint_fraction, sim.flat_contact_fraction, sim.misalignment_deg,
            sim.normal_force, sim.contact_force_z, sim.tool_slip_mm]
    np.testing.assert_array_equal(metrics, want)
    assert sim.normal_force > 0.1
