"""Corrected demos -> supervised pairs, on the real simulator and the shipped skill."""

from __future__ import annotations

import numpy as np
import pytest

from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import ROLL_AXIS, load_dataset
from asm_envs.datasets.pairs import extract_pairs, primitive_bounds, smooth_pose
from asm_envs.demos.collect import collect_demo
from asm_envs.dmp import quat_angle, quat_euler_derivatives
from asm_envs.skills import load_default_skill

SETTINGS = (2.5, 10.0)


@pytest.fixture(scope="module")
def skill():
    return load_default_skill()


@pytest.fixture(scope="module")
def dataset(skill, tmp_path_factory):
    out = tmp_path_factory.mktemp("corrected")
    path = collect_dataset(out, settings_deg=SETTINGS, demos_per_setting=3, seed=11,
                           skill=skill, progress=False)
    return load_dataset(path)


@pytest.fixture(scope="module")
def demo10(skill):
    return collect_demo(10.0, 0, seed=3, mode="corrected", plan=skill.plan())


def test_replaying_c_target_reproduces_the_demonstrated_orientation(skill, demo10):
    dt = skill.dt
    pose = smooth_pose(demo10.pose, dt, 10.0)
    for prim, (start, stop) in zip((1, 2, 3), primitive_bounds(demo10), strict=True):
        seg = pose[start:stop]
        C = skill.coupling_target(seg, prim)
        omega, domega = quat_euler_derivatives(seg[:, 3:], dt)
        dmp = skill.primitives[prim - 1].quat
        traj = dmp.rollout(len(seg), dt, Q0=seg[0, 3:], omega0=omega[0], domega0=domega[0],
                           tau=skill.primitives[prim - 1].tau, coupling=C)
        err_smooth = np.degrees(quat_angle(traj.Q, seg[:, 3:])).max()
        err_raw = np.degrees(quat_angle(traj.Q, demo10.pose[start:stop, 3:])).max()
        assert err_smooth < 0.5, (prim, err_smooth)
        assert err_raw < 0.5, (prim, err_raw)


def test_pairs_are_phase_aligned_and_start_at_rest_phase(skill, demo10):
    pairs = extract_pairs(demo10, skill)
    for prim in (1, 2, 3):
        pp = pairs[prim]
        assert pp.t[0] == 0.0 and pp.p[0] == pytest.approx(1.0) and pp.u[0] == 0.0
        np.testing.assert_allclose(np.diff(pp.t), skill.tactile_dt, atol=1e-12)
        p, u = skill.phase(prim, pp.t)
        np.testing.assert_array_equal(pp.p, p)
        np.testing.assert_array_equal(pp.u, u)
        # dS is the recorded counts minus the expected trace at the same instant.
        start = primitive_bounds(demo10)[prim - 1][0] // 3
        expected = skill.expected_tactile(prim)[: len(pp.t)]
        # the same subtraction up to the order of operations (1e-9 counts, far below the
        # 1-count ADC step)
        np.testing.assert_allclose(pp.dS, demo10.tactile[start:start + len(pp.t)] - expected,
                                   rtol=1e-12, atol=1e-9)


def test_dataset_holds_every_demo_with_pairs(dataset):
    assert len(dataset) == len(SETTINGS) * 3 and dataset.n_folds == 3
    assert dataset.settings_deg == list(SETTINGS)
    for prim in (2, 3):
        rows = dataset.primitive(prim)
        assert rows.dS.shape[1] == 38 and rows.C.shape[1] == 3
        assert np.all(np.isfinite(rows.dS)) and np.all(np.isfinite(rows.C))
    assert dataset.metadata["skill_digest"] == load_default_skill().digest()
    assert dataset.metadata["pair_rate_hz"] == pytest.approx(100.0)


def test_roll_correction_grows_with_the_tilt(dataset):
    # The teacher turns the roll further on a steeper board: the mean roll coupling term
    # of primitive 3 (holding alignment) must order with the setting.
    means = {}
    for roll in SETTINGS:
        idx = [j for j, d in enumerate(dataset.demos) if d.roll_deg == roll]
        rows = dataset.primitive(3)
        means[roll] = rows.C[np.isin(rows.demo, idx), ROLL_AXIS].mean()
    assert means[10.0] > 2.0 * means[2.5] > 0.0


def test_same_seed_gives_identical_pairs(skill, tmp_path):
    kw = dict(settings_deg=(7.5,), demos_per_setting=1, seed=21, skill=skill, progress=False)
    a = load_dataset(collect_dataset(tmp_path / "a", **kw)).demos[0]
    b = load_dataset(collect_dataset(tmp_path / "b", **kw)).demos[0]
    for prim in (1, 2, 3):
        for name in ("t", "p", "u", "dS", "C_target"):
            x, y = getattr(a.primitives[prim], name), getattr(b.primitives[prim], name)
            assert x.tobytes() == y.tobytes()
    for key in a.raw:
        assert a.raw[key].tobytes() == b.raw[key].tobytes()
