"""The authors' real trial as package data: loader, S_expected reconstruction, DMP convention."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from conftest import authors_unroll_direct, plain_real_trial

from asm_envs.calibration import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_PATH,
    MODALITIES,
    authors_basis,
    authors_phase,
    expected_traces,
    load_real_trial,
    unroll_sensor_dmp,
)

N_ROWS = (777, 1122, 1087)
N_UPDATES = (259, 374, 362)
DT = 1.0 / 300.0


@pytest.fixture(scope="module")
def raw() -> dict[str, np.ndarray]:
    with np.load(DEFAULT_TRIAL_PATH, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def trial():
    return load_real_trial()


@pytest.fixture(scope="module")
def traces(trial):
    return expected_traces(trial)


def _save(path, data: dict[str, np.ndarray]) -> str:
    np.savez(path, **data)
    return str(path)


# ------------------------------------------------------------------ loader
def test_channel_names():
    assert len(CHANNEL_NAMES) == 38 and len(set(CHANNEL_NAMES)) == 38
    assert CHANNEL_NAMES[:19] == tuple(f"LF{k}" for k in range(1, 20))
    assert CHANNEL_NAMES[19:] == tuple(f"RF{k}" for k in range(1, 20))


def test_loader_shapes_and_round_trip(trial, raw):
    assert trial.channel_names == CHANNEL_NAMES
    assert [p.index for p in trial.primitives] == [1, 2, 3]
    assert trial.dt == pytest.approx(DT)
    for p, n, m in zip(trial.primitives, N_ROWS, N_UPDATES, strict=True):
        i = p.index
        assert p.n_rows == n and p.duration == pytest.approx((n - 1) * DT)
        assert p.update_rows.shape == (m,) and p.update_rows[0] == 0
        assert p.tactile.shape == p.tactile_offset_removed.shape == (m, 38)
        assert p.tactile.dtype == np.float64
        # channel order: LF electrodes 1-19, then RF electrodes 1-19
        np.testing.assert_array_equal(p.tactile[:, :19], raw[f"prim{i}/sense_LF"][p.update_rows])
        np.testing.assert_array_equal(p.tactile[:, 19:], raw[f"prim{i}/sense_RF"][p.update_rows])
        np.testing.assert_array_equal(p.tactile_rows(offset_removed=False),
                                      np.hstack([raw[f"prim{i}/sense_LF"],
                                                 raw[f"prim{i}/sense_RF"]]))
        np.testing.assert_allclose(p.tactile_offset_removed, p.tactile - trial.offset)
        ori, pos = raw[f"prim{i}/orientation"], raw[f"prim{i}/position"]
        for got, want in ((p.quaternion, ori[:, :4]), (p.angular_velocity, ori[:, 4:7]),
                          (p.angular_acceleration, ori[:, 7:]), (p.position, pos[:, :3]),
                          (p.velocity, pos[:, 3:6]), (p.acceleration, pos[:, 6:]),
                          (p.proprio, raw[f"prim{i}/sense_proprio"])):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_allclose(np.linalg.norm(p.quaternion, axis=1), 1.0, atol=1e-3)
        assert p.t.shape == (n,) and p.update_times[-1] < p.t[-1] + DT
        assert tuple(p.nominal) == MODALITIES
        for mod, nd in p.nominal.items():
            base = f"nominal_dmp/{mod}/prim{i}/"
            np.testing.assert_array_equal(nd.w, raw[base + "w"])
            assert nd.tau == raw[base + "tau"].item() and nd.canonical_sys_order == 2
            s_key = "start_local" if mod == "position" else "start"
            np.testing.assert_array_equal(nd.start, raw[base + s_key][:, 0])
        assert p.nominal["sense_R_LF"].w.shape == (19, 25)
        assert p.nominal["orientation"].start.shape == (4,)
        assert p.nominal["position"].frames["T_global_to_local_H"].shape == (4, 4)
        assert not p.nominal["sense_R_RF"].frames


def test_updates_are_every_third_row_except_the_jitter_in_primitive_3(trial):
    for p in trial.primitives[:2]:
        np.testing.assert_array_equal(p.update_rows, np.arange(0, p.n_rows, 3))
    runs = np.diff(np.append(trial.primitive(3).update_rows, trial.primitive(3).n_rows))
    assert set(runs.tolist()) <= {2, 3, 4} and np.mean(runs == 3) > 0.95


def test_offset_is_the_authors(trial, raw):
    first5 = np.hstack([raw["prim1/sense_LF"][:5], raw["prim1/sense_RF"][:5]]).mean(axis=0)
    np.testing.assert_allclose(trial.offset, first5)
    # the sensor DMPs were fitted on offset-removed traces: primitive 1 starts near 0
    assert np.all(np.abs(trial.primitive(1).nominal["sense_R_LF"].start) < 3.0)
    assert np.all(np.abs(trial.primitive(1).nominal["sense_R_RF"].start) < 3.0)


def test_trial_is_immutable(trial):
    p = trial.primitive(2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.n_rows = 3
    with pytest.raises(ValueError):
        p.tactile[0, 0] = 1.0
    with pytest.raises(ValueError):
        p.nominal["sense_R_LF"].w[0, 0] = 1.0
    with pytest.raises(TypeError):
        p.nominal["x"] = p.nominal["position"]
    with pytest.raises(ValueError, match="index"):
        trial.primitive(4)


def test_bad_path(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_real_trial(missing)
    text = tmp_path / "text.npz"
    text.write_text("not an archive")
    with pytest.raises(ValueError, match="npz"):
        load_real_trial(text)


@pytest.mark.parametrize("key", ["prim2/sense_RF", "nominal_dmp/sense_R_LF/prim3/goal",
                                 "nominal_dmp/position/prim1/T_local_to_global_H"])
def test_missing_field(tmp_path, raw, key):
    data = {k: v for k, v in raw.items() if k != key}
    with pytest.raises(ValueError, match=f"missing field '{key}'"):
        load_real_trial(_save(tmp_path / "t.npz", data))


def test_bad_shape_nonfinite_and_broken_hold(tmp_path, raw):
    key = "nominal_dmp/sense_R_LF/prim1/w"
    data = dict(raw, **{key: raw[key][:, :24]})
    with pytest.raises(ValueError, match=f"'{key}' must have shape \\(19, 25\\)"):
        load_real_trial(_save(tmp_path / "a.npz", data))

    key = "prim3/position"
    bad = raw[key].copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match=f"'{key}' must be finite"):
        load_real_trial(_save(tmp_path / "b.npz", dict(raw, **{key: bad})))

    key = "prim2/orientation"
    with pytest.raises(ValueError, match=f"'{key}' has 1121 rows"):
        load_real_trial(_save(tmp_path / "c.npz", dict(raw, **{key: raw[key][:-1]})))

    noisy = np.random.default_rng(0).integers(-500, 500, raw["prim1/sense_LF"].shape)
    with pytest.raises(ValueError, match="prim1/sense_LF"):
        load_real_trial(_save(tmp_path / "d.npz",
                              dict(raw, **{"prim1/sense_LF": noisy.astype(np.int16)})))


def test_import_floor():
    code = ("import sys, asm_envs.calibration; "
            "bad = [m for m in sys.modules if m.split('.')[:2] in "
            "(['asm_envs','sim'], ['asm_envs','skills'], ['asm_envs','demos'], "
            "['asm_envs','envs'])]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------ the authors' DMP
def test_basis_matches_the_authors():
    c, h = authors_basis()
    tt = np.linspace(0.0, 0.5, 25)
    want_c = (1 + 12.5 * tt) * np.exp(-12.5 * tt)
    np.testing.assert_allclose(c, want_c, rtol=1e-14)
    want_D = 1.0 / (np.diff(want_c) * 0.55) ** 2
    np.testing.assert_allclose(h, 0.5 * np.append(want_D, want_D[-1]), rtol=1e-12)
    assert c[-1] == pytest.approx(7.25 * np.exp(-6.25))


def test_phase_is_the_authors_euler_not_the_closed_form():
    x, v = authors_phase(600, 2.0)
    h = DT * 0.25
    assert x[1] == 1.0 and v[1] == pytest.approx(-h * 25 * 6.25)
    t = np.arange(600) * DT
    exact = (1 + 6.25 / 2.0 * t) * np.exp(-6.25 / 2.0 * t)
    assert 1e-4 < np.max(np.abs(x - exact)) < 1e-2


@pytest.mark.parametrize("seed", [0, 1])
def test_core_rollout_equals_direct_integration(seed):
    rng = np.random.default_rng(seed)
    D, n = 3, 400 + 100 * seed
    w = rng.normal(0.0, 300.0, (D, 25))
    start, goal = rng.normal(0.0, 50.0, D), rng.normal(0.0, 50.0, D)
    want = authors_unroll_direct(w, start, goal, n, DT)
    got = unroll_sensor_dmp(w, start, goal, n, DT)
    scale = np.max(np.abs(want))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * scale)
    # the authors' recorded trace is the Euler trajectory delayed by one sample
    undelayed = unroll_sensor_dmp(w, start, goal, n, DT, duration=(n - 1) * DT,
                                  hold_first_sample=False)
    np.testing.assert_allclose(got[1:], undelayed[:-1], rtol=0, atol=1e-10 * scale)
    np.testing.assert_array_equal(got[0], start)


def test_real_sensor_dmp_equals_direct_integration(trial):
    p = trial.primitive(1)
    nd = p.nominal["sense_R_RF"]
    want = authors_unroll_direct(nd.w, nd.start, nd.goal, p.n_rows, DT)
    got = unroll_sensor_dmp(nd.w, nd.start, nd.goal, p.n_rows, DT)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))


# ------------------------------------------------------------------ S_expected vs the trial
def _top_correlations(tr, k=6):
    sa = tr.s_actual
    excursion = sa.max(axis=0) - sa.min(axis=0)
    top = np.argsort(-excursion)[:k]
    return top, np.array([np.corrcoef(sa[:, j], tr.s_expected[:, j])[0, 1] for j in top])


def test_expected_traces_shapes(trial, traces):
    assert [t.primitive for t in traces] == [1, 2, 3]
    for p, tr in zip(trial.primitives, traces, strict=True):
        assert tr.s_expected.shape == tr.s_actual.shape == tr.ds.shape == (p.n_rows, 38)
        np.testing.assert_allclose(tr.ds, tr.s_actual - tr.s_expected)
        np.testing.assert_array_equal(tr.s_actual, p.tactile_rows())
        low = tr.at_update_rate()
        assert low.ds.shape == (len(p.update_rows), 38)
        np.testing.assert_array_equal(low.s_actual, p.tactile_offset_removed)
    # unrolled from start: primitive 1's dS starts at ~0 counts on every channel
    assert np.max(np.abs(traces[0].ds[0])) < 3.0


def test_primitive1_expected_traces_correlate(traces):
    top, r = _top_correlations(traces[0])
    print("prim1 top-6", [CHANNEL_NAMES[j] for j in top], np.round(r, 4))
    assert np.all(r >= 0.95), dict(zip([CHANNEL_NAMES[j] for j in top], r, strict=True))


#: Regression pin, not a published value: the RMS of dS [counts] on the 300 Hz rows of
#: primitives 2 / 3, measured by this code when the trial was added (commit 52f782d,
#: ``expected_traces``) and quoted in the README ("about 17 and 22 counts RMS"). The
#: authors publish no such number; the independent check is
#: :func:`test_deviation_equals_plain_numpy_from_the_authors_file`.
DS_RMS_PIN = {2: (16.0, 18.0), 3: (21.0, 23.0)}


def test_primitives_2_3_deviation_size_regression_pin(traces):
    """Primitives 2-3 are the corrected, force-controlled ones: dS is mostly a constant
    offset over each primitive, so per-channel correlation is not a meaningful target
    there; what is asserted is the size of dS, against :data:`DS_RMS_PIN`."""
    rms = {}
    for tr in traces[1:]:
        top, r = _top_correlations(tr)
        rms[tr.primitive] = float(np.sqrt(np.mean(tr.ds ** 2)))
        const = float(np.sum(tr.ds.mean(axis=0) ** 2) * len(tr.ds) / np.sum(tr.ds ** 2))
        print(f"prim{tr.primitive} top-6", [CHANNEL_NAMES[j] for j in top], np.round(r, 4),
              f"rms {rms[tr.primitive]:.2f}, constant share {const:.3f}")
        assert const > 0.85
    for prim, (low, high) in DS_RMS_PIN.items():
        assert low < rms[prim] < high, (prim, rms[prim])


@pytest.mark.parametrize("prim", [1, 2, 3])
def test_deviation_equals_plain_numpy_from_the_authors_file(traces, prim):
    """dS against an independent route from the file (``conftest.plain_real_trial``: the
    authors' loop written out, their offset, np.load), row for row and at the updates."""
    plain = plain_real_trial(DEFAULT_TRIAL_PATH, prim)
    tr = traces[prim - 1]
    scale = np.max(np.abs(plain["ds_rows"]))
    np.testing.assert_allclose(tr.ds, plain["ds_rows"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_array_equal(tr.update_rows, plain["updates"])
    want = np.sqrt(np.mean(plain["ds_rows"] ** 2))
    assert np.sqrt(np.mean(tr.ds ** 2)) == pytest.approx(want, rel=1e-9)
