"""Tactile calibration statistics: the real trial, synthetic data, the comparison command.

Properties: the real trial's statistics equal the same statistics computed in plain numpy
from the authors' file, and stay at the values first measured (regression pins); on
synthetic data of known structure the statistics return the known values; simulated demo
records map onto recordings row for row with the pairs; ``asm-envs calibrate``
runs end to end on a tiny simulated dataset and the data card prints the same table; a
missing dataset is a clear error; the tactile fit's objective and knobs
(``asm-envs fit-tactile``, :mod:`asm_envs.studies.tactile_objective`).
"""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import plain_real_trial

from asm_envs.calibration import CHANNEL_NAMES, DEFAULT_TRIAL_PATH
from asm_envs.calibration.dataset_stats import (
    PUBLISHED_C_ROLL_STD,
    SIM_CHANNEL_NAMES,
    compare,
    format_comparison,
    real_recording,
    real_statistics,
    recordings_from_demo_records,
    simulated_statistics,
)
from asm_envs.calibration.tactile_stats import TactileRecording, tactile_statistics
from asm_envs.cli import main
from asm_envs.studies.calibrate import run_calibration


# ---------------------------------------------------------------------------- real trial
@pytest.fixture(scope="module")
def real():
    return real_statistics()


#: Regression pins, not published values: the real trial's statistics as this code
#: measured them (``real_statistics``, the real column of ``asm-envs calibrate``'s
#: table) when the table was added, commit fecebeb; the authors publish none of them.
#: Per primitive ``(rms, top_share, pc1_share, white_noise)`` with their tolerances, and
#: the primitive-1 loading's largest excursion [counts]. The independent check is
#: :func:`test_real_trial_statistics_equal_plain_numpy_from_the_authors_file`.
REAL_STATS_PIN = {2: (17.1, 0.94, 0.94, 0.62), 3: (22.1, 0.96, 0.92, 0.70)}
REAL_STATS_PIN_TOL = (0.2, 0.01, 0.01, 0.02)
REAL_MAX_EXCURSION_PIN = (444.0, 2.0)
STAT_KEYS = ("rms", "top_share", "pc1_share", "white_noise")


def test_real_trial_statistics_regression_pin(real):
    for prim, values in REAL_STATS_PIN.items():
        row = real["primitives"][prim]
        for key, want, tol in zip(STAT_KEYS, values, REAL_STATS_PIN_TOL, strict=True):
            assert row[key] == pytest.approx(want, abs=tol), (prim, key)
    value, tol = REAL_MAX_EXCURSION_PIN
    assert real["loading"]["max_excursion"] == pytest.approx(value, abs=tol)
    # The real RF6 electrode dominates both primitives, rising.
    for prim in REAL_STATS_PIN:
        strongest = real["primitives"][prim]["strongest"][0]
        assert strongest["name"] == "RF6" and strongest["sign"] == 1


@pytest.mark.parametrize("prim", [2, 3])
def test_real_trial_statistics_equal_plain_numpy_from_the_authors_file(real, prim):
    """Each statistic's definition (module docstring of ``tactile_stats``) applied in a
    few lines of numpy to ``dS`` rebuilt from the file by ``conftest.plain_real_trial``
    (no ``asm_envs.calibration`` code): the statistics are right for the file."""
    plain = plain_real_trial(DEFAULT_TRIAL_PATH, prim)
    ds, raw = plain["ds"], plain["raw"]
    power = np.sum(ds ** 2, axis=0)
    centred = ds - ds.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False) ** 2
    want = {
        "rms": np.sqrt(np.mean(ds ** 2)),
        "top_share": np.sort(power)[::-1][:6].sum() / power.sum(),
        "pc1_share": sv[0] / sv.sum(),
        "white_noise": np.median(np.std(np.diff(raw, axis=0), axis=0)) / np.sqrt(2),
    }
    row = real["primitives"][prim]
    for key in STAT_KEYS:
        assert row[key] == pytest.approx(want[key], rel=1e-6), key
    strongest = int(np.argmax(power))  # the file's order: LF1-19, then RF1-19
    assert row["strongest"][0]["name"] == f"{'LR'[strongest // 19]}F{strongest % 19 + 1}"
    assert row["strongest"][0]["sign"] == np.sign(ds[:, strongest].mean())


def test_real_trial_loading_equals_plain_numpy_from_the_authors_file(real):
    """The largest primitive-1 excursion from the raw counts of the file's 100 Hz updates,
    zeroed at the mean of the first 5."""
    raw1 = plain_real_trial(DEFAULT_TRIAL_PATH, 1)["raw"]
    zeroed = raw1 - raw1[:5].mean(axis=0)
    assert real["loading"]["max_excursion"] == pytest.approx(np.max(np.abs(zeroed)), rel=1e-9)


def test_real_recording_has_primitives_1_to_3_at_100_hz():
    rec = real_recording()
    assert sorted(rec.dS) == sorted(rec.raw) == [1, 2, 3]
    assert rec.c_roll == {}
    for i in (1, 2, 3):
        assert rec.dS[i].shape == rec.raw[i].shape and rec.dS[i].shape[1] == 38


def test_channel_name_maps():
    assert SIM_CHANNEL_NAMES[:19] == tuple(f"RF{k}" for k in range(1, 20))
    assert SIM_CHANNEL_NAMES[19:] == tuple(f"LF{k}" for k in range(1, 20))
    assert sorted(SIM_CHANNEL_NAMES) == sorted(CHANNEL_NAMES)


# ---------------------------------------------------------------------------- synthetic
N_CH, K, SIGMA = 38, 4000, 0.5
SIGNAL_CH = (3, 10, 30)


def _synthetic(seed: int, amp: float = 20.0, sigma: float = SIGMA):
    """A rank-one signal on 3 channels plus white noise of std ``sigma`` on all of them."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, K)
    a = amp * np.sin(2 * np.pi * t)  # slow: it hardly changes between two samples
    v = np.zeros(N_CH)
    v[list(SIGNAL_CH)] = (1.0, -0.5, 0.5)
    clean = np.outer(a, v)
    x = clean + sigma * rng.normal(size=(K, N_CH))
    return x, a, v


def test_rank_one_signal_with_white_noise_gives_the_known_statistics():
    x, a, v = _synthetic(0)
    rec = TactileRecording(dS={2: x}, raw={2: x + 100.0})
    stats = tactile_statistics([rec], pooled=[rec], primitives=(2,), n_top=3)
    row = stats["primitives"][2]
    sig = np.mean(a**2) * np.sum(v**2)  # mean power of the signal per sample
    assert row["white_noise"] == pytest.approx(SIGMA, rel=0.05)
    assert row["rms"] == pytest.approx(math.sqrt((sig + N_CH * SIGMA**2) / N_CH), rel=0.02)
    want_top = (sig + 3 * SIGMA**2) / (sig + N_CH * SIGMA**2)
    assert row["top_share"] == pytest.approx(want_top, abs=0.01)
    sig_var = np.var(a) * np.sum(v**2)
    want_pc1 = (sig_var + SIGMA**2) / (sig_var + N_CH * SIGMA**2)
    assert row["pc1_share"] == pytest.approx(want_pc1, abs=0.01)
    # 1 % of the variance is ~2.3 noise directions' worth here, so 99 % needs many dims ...
    assert row["dims_one_demo"] > 20
    # ... and 90 % only the signal's one.
    s90 = tactile_statistics([rec], pooled=[rec], primitives=(2,), variance=0.9)
    assert s90["primitives"][2]["dims_one_demo"] == 1 == s90["primitives"][2]["dims_pooled"]
    assert {e["channel"] for e in row["strongest"]} == set(SIGNAL_CH)
    signs = {e["channel"]: e["sign"] for e in row["strongest"]}
    mean_sign = np.sign(x.mean(axis=0))
    assert all(signs[c] == mean_sign[c] for c in SIGNAL_CH)


def test_noise_free_rank_two_signal_needs_two_dims_pooled_and_one_per_demo():
    x1, _, _ = _synthetic(1, sigma=0.0)
    x2 = np.roll(x1, 5, axis=1)  # the same signal on other channels: a second direction
    r1 = TactileRecording(dS={2: x1}, raw={2: x1})
    r2 = TactileRecording(dS={2: x2}, raw={2: x2})
    stats = tactile_statistics([r1, r2], pooled=[r1, r2], primitives=(2,))
    row = stats["primitives"][2]
    assert row["dims_one_demo"] == 1 and row["dims_one_demo_range"] == [1, 1]
    assert row["pc1_share"] == pytest.approx(1.0)
    assert row["dims_pooled"] == 2
    assert row["white_noise"] < 0.05  # a slow signal has almost no white part


def test_primitive_1_loading_of_known_steps():
    rng = np.random.default_rng(3)
    raw1 = 0.1 * rng.normal(size=(200, N_CH)) + 50.0
    steps = np.zeros(N_CH)
    steps[:6] = (300.0, 200.0, 150.0, 120.0, -110.0, 100.0)
    raw1[100:] += steps
    rec = TactileRecording(dS={2: raw1}, raw={1: raw1, 2: raw1})
    load = tactile_statistics([rec], primitives=(2,))["loading"]
    assert load["max_excursion"] == pytest.approx(300.0, abs=0.5)
    assert load["rising_share"] == pytest.approx(5 / 6)


# ---------------------------------------------------------------------------- records
def _record(seed: int, roll: float, lengths=(30, 40, 50)):
    """A duck-typed demo record: pose at 300 Hz, tactile at 100 Hz, pairs per primitive."""
    rng = np.random.default_rng(seed)
    m = sum(lengths)
    tactile = rng.integers(1000, 1100, size=(m, 38))
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    prims = {}
    for i in (1, 2, 3):
        sl = slice(bounds[i - 1], bounds[i])
        prims[i] = SimpleNamespace(dS=tactile[sl] - 1000.0 + 0.5,
                                   C_target=rng.normal(size=(lengths[i - 1], 3)))
    raw = {"t_pose": np.arange(3 * m) / 300.0, "t_tactile": np.arange(m) / 100.0,
           "tactile": tactile, "segments": 3 * bounds}
    return SimpleNamespace(primitives=prims, raw=raw, roll_deg=roll, demo_id=f"d{seed}")


def test_demo_records_map_to_recordings_row_for_row():
    recs = [_record(0, 2.5), _record(1, 5.0)]
    out = recordings_from_demo_records(recs)
    assert [r.label for r in out] == ["d0", "d1"]
    for rec, r in zip(recs, out, strict=True):
        for i in (1, 2, 3):
            np.testing.assert_array_equal(r.raw[i] - 1000.0 + 0.5, r.dS[i])
            np.testing.assert_array_equal(r.c_roll[i], rec.primitives[i].C_target[:, 1])
    stats = simulated_statistics(recs)
    assert stats["n_demos"] == 1 and stats["n_pooled"] == 2
    c_all = np.concatenate([rec.primitives[3].C_target[:, 1] for rec in recs])
    assert stats["primitives"][3]["c_roll_std_all"] == pytest.approx(c_all.std())
    assert stats["primitives"][3]["c_roll_std"] == pytest.approx(
        recs[0].primitives[3].C_target[:, 1].std())


def test_roll_column_is_the_dataset_roll_axis():
    from asm_envs import constants
    from asm_envs.calibration import dataset_stats
    from asm_envs.datasets import hdf5

    assert dataset_stats.ROLL_AXIS is constants.ROLL_AXIS
    assert hdf5.ROLL_AXIS == constants.ROLL_AXIS


def test_bad_records_are_clear_errors():
    rec = _record(0, 2.5)
    nominal = SimpleNamespace(primitives={}, raw=rec.raw, roll_deg=0.0, demo_id="nom")
    with pytest.raises(ValueError, match="nom: no supervised pairs"):
        recordings_from_demo_records([nominal])
    short = _record(0, 2.5)
    short.raw["segments"] = short.raw["segments"] + np.array([0, 3, 0, 0])
    with pytest.raises(ValueError, match="primitive 1 has 30 pairs but 31 raw"):
        recordings_from_demo_records([short])
    with pytest.raises(ValueError, match="no simulated demo at 2.5 deg"):
        simulated_statistics([_record(0, 5.0)])


def test_compare_rows_cover_the_table(real):
    sim = simulated_statistics([_record(0, 2.5), _record(1, 5.0)])
    rows = compare(real, sim)
    keys = {(r["statistic"], r["primitive"]) for r in rows}
    for key in ("rms", "top_share", "pc1_share", "dims_one_demo", "dims_pooled",
                "white_noise", "strongest", "c_roll_std"):
        assert {(key, 2), (key, 3)} <= keys
    assert {("loading_max", None), ("loading_rising", None)} <= keys
    for r in rows:
        if r["band"] is None:
            assert r["inside"] is None
        else:
            assert r["inside"] == (r["band"][0] <= r["simulated"] <= r["band"][1])
    c = {r["primitive"]: r for r in rows if r["statistic"] == "c_roll_std"}
    assert c[2]["real"] == PUBLISHED_C_ROLL_STD[2] == 11.6
    assert c[3]["real"] == PUBLISHED_C_ROLL_STD[3] == 7.2
    assert "published" in c[2]["note"]
    strongest = next(r for r in rows if r["statistic"] == "strongest")
    assert strongest["real"].startswith("RF6+")
    table = format_comparison(rows)
    assert table.startswith("| statistic | prim | real | simulated | band | inside |")
    assert "var_ground_truth" in table and "RF6+" in table


# ---------------------------------------------------------------------------- commands
@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.skills import load_default_skill

    out = tmp_path_factory.mktemp("calib_tiny")
    path = collect_dataset(out, settings_deg=(2.5, 5.0), demos_per_setting=2, seed=0,
                           skill=load_default_skill(), progress=False)
    assert path == out / "dataset.h5"
    return path


# About 10 s with the dataset (4 simulated demos), so not marked slow.
def test_calibrate_end_to_end(tiny_dataset, tmp_path, capsys):
    out = tmp_path / "cal"
    assert main(["calibrate", "--out", str(out), "--dataset", str(tiny_dataset),
                 "--no-collect"]) == 0
    printed = capsys.readouterr().out
    assert "| statistic | prim | real | simulated | band | inside |" in printed
    doc = json.loads((out / "results.json").read_text())
    assert set(doc) >= {"real", "simulated", "rows", "all_inside"}
    assert doc["simulated"]["n_demos"] == 2 and doc["simulated"]["n_pooled"] == 4
    assert doc["all_inside"] == all(r["inside"] for r in doc["rows"] if r["inside"] is not None)
    png = (out / "calibration.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # --strict turns a missed band into exit status 1; the library function the pipeline
    # calls (asm-envs demo's calibration stage) is the same run
    rc = run_calibration(out=out, dataset=tiny_dataset, strict=True, collect=False)
    assert rc == (0 if doc["all_inside"] else 1)
    assert json.loads((out / "results.json").read_text()) == doc

    # The data card computes the same table from the dataset.
    from asm_envs.datasets.datacard import calibration_table
    from asm_envs.datasets.hdf5 import load_dataset

    rows = json.loads(json.dumps(calibration_table(load_dataset(tiny_dataset))))
    assert rows == doc["rows"]


def test_missing_dataset_is_a_clear_error(tmp_path, capsys, monkeypatch):
    rc = main(["calibrate", "--out", str(tmp_path / "out"), "--dataset",
               str(tmp_path / "nope.h5")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "nope.h5 is missing" in err and "`asm-envs collect`" in err
    monkeypatch.chdir(tmp_path)  # the default path, relative to the working directory
    assert main(["calibrate", "--out", str(tmp_path / "out")]) == 2
    assert "runs/dataset/dataset.h5 is missing" in capsys.readouterr().err
    assert not (tmp_path / "out" / "results.json").exists()


def test_dataset_stats_does_not_import_the_demos_or_datasets_package():
    import subprocess
    import sys

    code = ("import sys, asm_envs.calibration.dataset_stats; "
            "print(any(m.startswith(('asm_envs.demos', 'asm_envs.datasets')) "
            "for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"


def test_fit_distance_is_smallest_at_the_real_table_and_grows_away_from_it():
    from asm_envs.calibration.tactile_stats import band_report
    from asm_envs.studies.tactile_objective import distance

    real = real_statistics()
    # at the real table only the band terms remain (the real trial's one-demo PCA needs 10
    # dimensions, above the primitive-2 band of the pooled simulated data)
    base = distance(real, real)
    outside = [r for r in band_report(real) if not r["inside"]]
    assert (base == pytest.approx(0.0, abs=1e-12)) == (not outside)
    import copy

    off = copy.deepcopy(real)
    off["primitives"][2]["rms"] *= 2.0
    worse = copy.deepcopy(off)
    worse["primitives"][2]["rms"] *= 2.0
    assert base < distance(off, real) < distance(worse, real)
    # too many pooled PCA dimensions are penalised beyond the band
    wide = copy.deepcopy(real)
    wide["primitives"][3]["dims_pooled"] = 30
    assert distance(wide, real) > base + 1.0


def test_fit_tactile_rejects_bad_arguments(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["fit-tactile", "--out", str(tmp_path / "fit"), "--iterations", "0"])
    assert exc.value.code == 2
    assert "--iterations must be >= 1" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(SystemExit) as exc:  # refused before the recording, not after it
        main(["fit-tactile", "--out", str(tmp_path / "fit"), "--start", str(bad)])
    assert exc.value.code == 2
    assert f"--start {bad}: not a readable fit.json" in capsys.readouterr().err
    # the library refuses the same, naming its keyword
    from asm_envs.errors import ConfigError
    from asm_envs.studies.fit_tactile import fit_tactile

    with pytest.raises(ConfigError, match="iterations=0"):
        fit_tactile(tmp_path / "fit", iterations=0)
    with pytest.raises(ConfigError, match="push_lever=0.2"):
        fit_tactile(tmp_path / "fit", push_lever=0.2)
    assert not (tmp_path / "fit").exists()


def _pattern_case(cos=0.9, share=0.8, fl=0.1, rms_ratio=1.0, strongest="RF6",
                  mean=100.0, pinned=0.0, negative_rf6=50.0):
    prim = {"cosine": cos, "strongest": {"name": strongest, "mean": mean},
            "electrode": {"power_share": share}, "fluctuation_share": fl}
    real = {t: {"rms": {2: 10.0, 3: 10.0}} for t in (2.5, 6.25)}
    sim = {"tilts": {t: {"primitives": {p: dict(prim, rms=10.0 * rms_ratio) for p in (2, 3)}}
                     for t in (2.5, 6.25)},
           "pinned": {2.5: pinned, -10.0: pinned},
           "negative": {-2.5: {2: negative_rf6, 3: negative_rf6},
                        -5.0: {2: negative_rf6, 3: negative_rf6}}}
    return sim, real


def test_pattern_penalty_is_zero_when_every_target_is_met_and_grows_with_each_miss():
    from asm_envs.studies.tactile_objective import pattern_penalty

    assert pattern_penalty(*_pattern_case()) == pytest.approx(0.0)
    met = pattern_penalty(*_pattern_case())
    for kw in ({"cos": 0.6}, {"share": 0.3}, {"fl": 0.005}, {"fl": 0.6},
               {"rms_ratio": 3.0}, {"strongest": "LF6"}, {"mean": -100.0}, {"pinned": 0.5},
               {"negative_rf6": -20.0}):
        assert pattern_penalty(*_pattern_case(**kw)) > met + 0.1, kw
    # farther from a target costs more
    assert pattern_penalty(*_pattern_case(cos=0.5)) > pattern_penalty(
        *_pattern_case(cos=0.65))
    assert pattern_penalty(*_pattern_case(negative_rf6=-80.0)) > pattern_penalty(
        *_pattern_case(negative_rf6=-20.0))
    # the first trial's RMS is issue 10's band (in the statistics distance), not a ratio here
    sim, real = _pattern_case()
    for p in (2, 3):
        sim["tilts"][2.5]["primitives"][p]["rms"] = 40.0
    assert pattern_penalty(sim, real) == pytest.approx(0.0)


def test_fit_knobs_are_the_sourced_ranges_without_a_finger_sensitivity():
    from asm_envs.sim.knob_ranges import TACTILE_KNOB_RANGES
    from asm_envs.studies.tactile_knobs import FIT_BASE, KNOBS

    assert KNOBS == {k: (r.low, r.high) for k, r in TACTILE_KNOB_RANGES.items()}
    assert "lf_sensitivity" not in KNOBS and KNOBS["torsion_gain"][0] < 0
    assert FIT_BASE["finger_sensitivity"] == (1.0, 1.0)


def test_real_patterns_mask_the_faulty_channels():
    from asm_envs.studies.tactile_objective import real_patterns

    real = real_patterns()
    assert real[2.5]["sound"].all()
    bad = [n for n, ok in zip(SIM_CHANNEL_NAMES, real[6.25]["sound"], strict=True)
           if not ok]
    assert "LF16" in bad and all(n.startswith("LF") for n in bad) and len(bad) == 18


def test_real_patterns_hold_both_trials_and_their_largest_rise():
    from asm_envs.studies.tactile_objective import real_patterns

    real = real_patterns()
    assert sorted(real) == [2.5, 6.25]
    for r in real.values():
        assert r["pattern"][3].shape == (38,)
        # RF6 rises on the robot in both trials
        assert r["pattern"][3][SIM_CHANNEL_NAMES.index("RF6")] > 0
    # the second trial's electrodes rise far above the first trial's 600 counts of range
    assert real[6.25]["largest_rise"] > 1000.0 > real[2.5]["largest_rise"]


def test_fit_tactile_needs_cma_only_for_cma_es():
    from asm_envs.cli import fit_tactile
    from asm_envs.cli.main import subcommand_parser
    from asm_envs.cli.registry import get_subcommand

    _, parser = subcommand_parser(get_subcommand("fit-tactile"))
    assert fit_tactile.needed_extras(parser.parse_args([])) == ("calibration",)
    assert fit_tactile.needed_extras(parser.parse_args(["--method", "nelder-mead"])) == ()
