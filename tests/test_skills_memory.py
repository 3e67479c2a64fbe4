"""SkillMemory: fitting from simulated demos, plan continuity, expected traces, targets, files."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from asm_envs.demos import collect_demos, unroll_plan
from asm_envs.dmp import quat_angle
from asm_envs.errors import DataError
from asm_envs.sim import ScrapingSim
from asm_envs.skills import SkillMemory, load_default_skill

N_FIT = 3  # small but real: 3 nominal demos + 3 unrolls (~5 s)


@pytest.fixture(scope="module")
def sim():
    return ScrapingSim()


@pytest.fixture(scope="module")
def fitted(sim):
    demos = collect_demos((0.0,), n_demos=N_FIT, seed=3, mode="nominal", progress=False,
                          sim=sim)
    skill = SkillMemory.fit(demos)
    unrolls = unroll_plan(skill, N_FIT, seed=3, sim=sim)
    skill.fit_expected_traces(unrolls)
    return skill, demos, unrolls


@pytest.fixture(scope="module")
def default():
    return load_default_skill()


def test_primitive_durations_are_whole_tactile_periods(fitted):
    skill, demos, _ = fitted
    for i, prim in enumerate(skill.primitives):
        assert prim.n_steps % skill.tactile_every == 0
        assert prim.tau == pytest.approx(prim.n_steps * skill.dt, abs=1e-12)
        assert prim.pos.tau == prim.quat.tau == prim.tau
        # tau is the mean demo duration up to the rounding to 10 ms
        mean = np.mean([(d.primitive_slice(i).stop - d.primitive_slice(i).start - 1) * skill.dt
                        for d in demos])
        assert abs(prim.tau - mean) <= 0.5 * skill.tactile_dt + 1e-9
        # one canonical system for position, orientation and sensor DMPs
        assert prim.pos.cs is prim.quat.cs is prim.sensor.cs


def test_plan_is_continuous_and_starts_at_the_demo_start(fitted):
    skill, demos, _ = fitted
    plan = skill.plan()
    s = skill.primitive_starts()
    assert plan.n_steps == s[3] + 1
    assert plan.boundaries == (s[1], s[2])
    start = np.mean([d.pose[0, :3] for d in demos], axis=0)
    np.testing.assert_allclose(plan.poses[0, :3], start, atol=1e-12)
    # continuity: no step is much larger than the typical step around it
    dp = np.linalg.norm(np.diff(plan.poses[:, :3], axis=0), axis=1)
    for b in plan.boundaries:
        assert dp[b - 1] < 1.5 * max(dp[b - 3], dp[b + 1]) + 1e-9
    dq = quat_angle(plan.poses[1:, 3:], plan.poses[:-1, 3:])
    assert dq.max() < np.radians(0.2)  # < 60 deg/s anywhere
    for b in plan.boundaries:
        assert dq[b - 1] < 1.5 * max(dq[b - 3], dq[b + 1]) + 1e-9
    np.testing.assert_allclose(np.linalg.norm(plan.poses[:, 3:], axis=1), 1.0, atol=1e-12)


def test_plan_reproduces_the_mean_demo(fitted):
    """Each primitive's end matches the demos' mean segment end (the DMP goal)."""
    skill, demos, _ = fitted
    plan = skill.plan()
    s = skill.primitive_starts()
    for i in range(3):
        ends = np.mean([d.pose[d.primitive_slice(i).stop - 1, :3] for d in demos], axis=0)
        got = plan.poses[min(s[i + 1], plan.n_steps - 1), :3]
        np.testing.assert_allclose(got, ends, atol=1.5e-3)
    # stroke along y of about 65 mm in primitive 3
    stroke = plan.poses[-1, 1] - plan.poses[s[2], 1]
    assert 0.055 < stroke < 0.075


def test_expected_traces_fit_the_unrolls(fitted):
    skill, _, unrolls = fitted
    s = skill.primitive_starts()
    for i in (1, 2, 3):
        e = skill.expected_tactile(i)
        m = skill.primitives[i - 1].n_steps // skill.tactile_every + 1
        assert e.shape == (m, 38) and e.dtype == np.float64
        j0 = s[i - 1] // skill.tactile_every
        mean = np.mean([u.tactile[j0:j0 + m] for u in unrolls], axis=0)
        rms = np.sqrt(np.mean((mean - e) ** 2))
        excursion = np.max(np.abs(mean - mean[0]))
        # The 25-basis sensor DMP follows the mean trace to a few percent of its largest
        # excursion. Not of its RMS excursion: primitive 1 ends with the contact's onset, a
        # step of some 500 counts that no 25 kernels follow exactly, so on -v2 its residual
        # (4.1 counts RMS, 0.8 % of the step) sits in its last fifth (9 counts there, under
        # 0.4 elsewhere) while the trace's RMS excursion is only 38 counts.
        assert rms < 15.0 and rms < 0.05 * excursion, (i, rms, excursion)
    with pytest.raises(ValueError, match="read-only"):
        skill.expected_tactile(2)[0, 0] = 1.0


def test_fit_expected_traces_rejects_foreign_unrolls(fitted, sim):
    skill, demos, _ = fitted
    other = SkillMemory.fit(demos[:2])
    with pytest.raises(ValueError, match="plan_boundaries"):
        other.fit_expected_traces([demos[0]])


def test_phase_closed_form(default):
    for i, prim in enumerate(default.primitives, start=1):
        t = np.linspace(0.0, prim.tau, 7)
        p, u = default.phase(i, t)
        w = 12.5 / prim.tau
        np.testing.assert_allclose(p, (1 + w * t) * np.exp(-w * t), rtol=1e-14)
        np.testing.assert_allclose(u, -prim.tau * w * w * t * np.exp(-w * t), atol=1e-14)
    with pytest.raises(ValueError, match="primitive=4"):
        default.phase(4, 0.0)


@pytest.mark.parametrize("dims", ["orientation", "position"])
def test_coupling_target_inverts_a_coupled_rollout(default, dims):
    """C_target of a rollout with a known coupling returns that coupling (round trip)."""
    prim = default.primitives[1]
    n = prim.n_steps + 1
    _, p, u = prim.canonical.rollout(n, default.dt, prim.tau)
    C = np.zeros((n, 3))
    # a smooth coupling that vanishes at the start (so Nemec & Ude sees the nominal start)
    C[:, 1] = 20.0 * u * np.sin(3.0 * p)
    C[:, 0] = -8.0 * u * p
    if dims == "position":
        C *= 1e-2
    plan = default.plan()
    s = default.primitive_starts()
    pose = np.empty((n, 7))
    tq = prim.quat.rollout(n, default.dt, Q0=plan.poses[s[1], 3:],
                           coupling=C if dims == "orientation" else None)
    tp = prim.pos.rollout(n, default.dt, y0=plan.poses[s[1], :3],
                          coupling=C if dims == "position" else None)
    pose[:, :3], pose[:, 3:] = tp.y, tq.Q
    got = default.coupling_target(pose, 2, dims=dims)
    assert got.shape == (n, 3)
    scale = np.abs(C).max()
    np.testing.assert_allclose(got[:-2], C[:-2], atol=1e-6 * scale)
    with pytest.raises(ValueError, match="dims="):
        default.coupling_target(pose, 2, dims="roll")
    with pytest.raises(ValueError, match=r"\(n, 7\)"):
        default.coupling_target(pose[:, :3], 2)


def test_save_load_round_trip(fitted, tmp_path):
    skill, _, _ = fitted
    path = tmp_path / "skill.npz"
    skill.save(path)
    back = SkillMemory.load(path)
    assert back.digest() == skill.digest()
    np.testing.assert_array_equal(back.plan().poses, skill.plan().poses)
    for i in (1, 2, 3):
        np.testing.assert_array_equal(back.expected_tactile(i), skill.expected_tactile(i))
    assert back.metadata == json.loads(json.dumps(skill.metadata))
    # saving again gives the same digest (content, not zip time stamps)
    skill.save(tmp_path / "again.npz")
    assert SkillMemory.load(tmp_path / "again.npz").digest() == skill.digest()
    with zipfile.ZipFile(path) as z:  # no pickled objects in the file
        assert all(n.endswith(".npy") for n in z.namelist())


def test_the_file_layer_reads_plain_arrays(default, tmp_path):
    """skills.io knows arrays, not skills: what it reads back is to_arrays()."""
    from asm_envs.skills.io import read_skill_file

    default.save(tmp_path / "s.npz")
    arrays = read_skill_file(tmp_path / "s.npz")
    mine = default.to_arrays()
    assert sorted(arrays) == sorted(mine)
    for k in mine:
        np.testing.assert_array_equal(arrays[k], mine[k])
    assert all(isinstance(a, np.ndarray) for a in arrays.values())


def test_digest_changes_with_content(default):
    d0 = default.digest()
    default.primitives[0].pos.weights[0, 0] += 1e-9
    try:
        assert default.digest() != d0
    finally:
        default.primitives[0].pos.weights[0, 0] -= 1e-9


def test_load_rejects_unknown_version_and_foreign_files(default, tmp_path):
    good = tmp_path / "good.npz"
    default.save(good)
    with np.load(good) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["version"] = np.array(99)
    bad = tmp_path / "future.npz"
    np.savez(bad, **arrays)
    with pytest.raises(DataError, match=r"future\.npz: version: is not supported.*got 99"):
        SkillMemory.load(bad)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match="other.npz"):
        SkillMemory.load(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz"):
        SkillMemory.load(junk)


def test_skill_without_traces(fitted):
    _, demos, _ = fitted
    bare = SkillMemory.fit(demos)
    assert not bare.has_expected_traces
    with pytest.raises(ValueError, match="fit_expected_traces"):
        bare.expected_tactile(2)
    with pytest.raises(ValueError, match="empty"):
        SkillMemory.fit([])
