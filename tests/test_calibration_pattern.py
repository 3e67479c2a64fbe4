"""The electrode-pattern statistics (``asm_envs.calibration.pattern``) and their command rows.

Properties: on synthetic signals of known structure every statistic returns its derived
value (cosine, power share, ratio, RMS, fluctuation share, pinned fraction); channel
orders are matched by name; on the authors' two published real trials the statistics
equal the same statistics computed in plain numpy from the files, and stay at the numbers
of issue 21, which this code measured (regression pins: the inputs are the authors', the
numbers are ours); ``asm-envs calibrate`` prints and stores the pattern rows for each
real trial, with "no simulated demos at this tilt" where the dataset has none.

The fluctuation share. Issue 21 defines it as RMS(x - its 1 s centred moving average) /
RMS(x), x one electrode's dS at 100 Hz, 1 s trimmed at each end, and quotes 0.21 / 0.05
for the two real trials' primitive 3. That definition gives 0.32 / 0.10. The quoted
numbers come back when the trial's 300 Hz rows (each 100 Hz update held over 3 rows) are
taken for 100 Hz samples, i.e. with a 1/3 s window and trim:
:func:`test_the_issues_fluctuation_numbers_are_300_hz_rows_read_as_100_hz` pins both.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import plain_real_trial

from asm_envs.calibration import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_PATH,
    HAND208_ROLL_DEG,
    HAND208_TRIAL_PATH,
    PATTERN_TARGETS,
    SHIPPED_TRIALS,
    SIM_CHANNEL_NAMES,
    align_channels,
    expected_traces,
    fluctuation_share,
    format_pattern_rows,
    load_real_trial,
    mean_ds_pattern,
    pattern_cosine,
    pattern_rows,
    pattern_statistics,
    pinned_fractions,
)
from asm_envs.calibration.dataset_stats import real_recording
from asm_envs.cli import main
from asm_envs.safe_io import file_sha256

RF6, LF16 = CHANNEL_NAMES.index("RF6"), CHANNEL_NAMES.index("LF16")


# ---------------------------------------------------------------------------- basics
def test_mean_pattern_and_cosine_of_known_vectors():
    ds = np.array([[1.0, 2.0, -3.0], [3.0, 2.0, -1.0]])
    np.testing.assert_allclose(mean_ds_pattern(ds), [2.0, 2.0, -2.0])
    assert pattern_cosine([1, 0, 1], [1, 1, 0]) == pytest.approx(0.5)
    assert pattern_cosine([1, 2, 3], [2, 4, 6]) == pytest.approx(1.0)  # scale-free
    assert pattern_cosine([1, 2, 3], [-1, -2, -3]) == pytest.approx(-1.0)  # sign counts
    assert pattern_cosine([1, 0], [0, 5]) == 0.0
    assert pattern_cosine([0, 0], [1, 2]) == 0.0  # a zero pattern points nowhere
    with pytest.raises(ValueError):
        pattern_cosine([1, 2], [1, 2, 3])


def test_align_channels_matches_by_name():
    sim = np.arange(38.0)  # value = index in the simulator's order (RF first)
    real = align_channels(sim, SIM_CHANNEL_NAMES, CHANNEL_NAMES)
    assert real[RF6] == SIM_CHANNEL_NAMES.index("RF6") == 5
    assert real[LF16] == SIM_CHANNEL_NAMES.index("LF16") == 34
    np.testing.assert_array_equal(align_channels(real, CHANNEL_NAMES, SIM_CHANNEL_NAMES), sim)
    with pytest.raises(ValueError):
        align_channels(sim, SIM_CHANNEL_NAMES, CHANNEL_NAMES[:-1] + ("XX",))


# ---------------------------------------------------------------------------- fluctuation
def test_fluctuation_share_of_a_ramp_and_a_constant_is_zero():
    t = np.arange(500) / 100.0
    # A centred moving average reproduces a straight line exactly.
    assert fluctuation_share(3.0 + 40.0 * t) == pytest.approx(0.0, abs=1e-12)
    assert fluctuation_share(np.full(500, 7.0)) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("offset_over_amp, expected", [(0.0, 1.0),
                                                        (1 / math.sqrt(2), 1 / math.sqrt(2)),
                                                        (math.sqrt(3 / 2), 0.5)])
def test_fluctuation_share_of_a_sinusoid_whose_period_is_the_window(offset_over_amp, expected):
    # At 100 Hz the 1 s centred window spans 101 samples; a sinusoid of period 101 samples
    # averages to exactly its offset c over it, so the residual is the sinusoid, and over
    # whole periods the share is (A / sqrt 2) / sqrt(c^2 + A^2 / 2).
    amp, period, trim = 10.0, 101, 100
    k = np.arange(2 * trim + 3 * period)
    x = offset_over_amp * amp + amp * np.sin(2 * np.pi * k / period)
    assert fluctuation_share(x, rate_hz=100.0) == pytest.approx(expected, rel=1e-9)


def test_fluctuation_share_edges():
    assert fluctuation_share(np.ones(201)) is None  # 1 s trimmed at each end leaves 1 sample
    assert fluctuation_share(np.zeros(500)) is None  # 0 / 0
    with pytest.raises(ValueError, match="trim_s"):
        fluctuation_share(np.ones(500), trim_s=0.2)  # the average would run past the data
    # The window is in seconds: the same signal at 300 Hz gives about the same share.
    t100, t300 = np.arange(600) / 100.0, np.arange(1800) / 300.0
    f = lambda t: 50.0 + 20.0 * np.sin(2 * np.pi * 2.0 * t) + 30.0 * t  # noqa: E731
    assert fluctuation_share(f(t300), rate_hz=300.0) == pytest.approx(
        fluctuation_share(f(t100)), abs=0.01)


# ---------------------------------------------------------------------------- pinned
def test_pinned_fractions_count_samples_near_either_limit():
    rise, fall = 600.0, 240.0
    x = np.zeros((100, 4))
    x[:30, 0] = 0.99 * rise  # within 2 % of the rise: pinned
    x[:50, 1] = -0.985 * fall  # within 2 % of the fall: pinned
    x[:, 2] = 0.97 * rise  # 3 % away: not pinned
    x[:, 3] = rise + 5.0  # beyond (noise over the limit): pinned
    np.testing.assert_allclose(pinned_fractions(x, (rise, fall)), [0.3, 0.5, 0.0, 1.0])
    # several arrays are pooled; per-channel limits broadcast
    np.testing.assert_allclose(pinned_fractions([x, np.zeros((100, 4))], (rise, fall)),
                               [0.15, 0.25, 0.0, 0.5])
    np.testing.assert_allclose(pinned_fractions(x, (np.array([600, 600, 0.97 * rise, 1e4]),
                                                    fall)), [0.3, 0.5, 1.0, 0.0])
    with pytest.raises(ValueError):
        pinned_fractions(x, (0.0, fall))


# ---------------------------------------------------------------------------- statistics
def _synthetic(rf6: float = 100.0, lf16: float = 25.0, n: int = 400) -> np.ndarray:
    """dS in the real order: RF6 and LF16 constant, every other channel 0."""
    ds = np.zeros((n, 38))
    ds[:, RF6], ds[:, LF16] = rf6, lf16
    return ds


def test_pattern_statistics_of_a_known_signal():
    st = pattern_statistics({2: _synthetic(), 3: _synthetic(-80.0, 10.0)}, names=CHANNEL_NAMES)
    p2, p3 = st["primitives"][2], st["primitives"][3]
    assert p2["strongest"]["name"] == "RF6" and p2["strongest"]["sign"] == 1
    assert p2["strongest"]["mean"] == pytest.approx(100.0)
    assert p2["electrode"]["power_share"] == pytest.approx(100**2 / (100**2 + 25**2))
    assert p2["mirror"]["mean"] == pytest.approx(25.0)
    assert p2["ratio"] == pytest.approx(4.0)
    assert p2["rms"] == pytest.approx(math.sqrt((100**2 + 25**2) / 38))
    assert p2["fluctuation_share"] == pytest.approx(0.0, abs=1e-12)  # a constant: no swing
    assert p3["strongest"]["sign"] == -1 and p3["ratio"] == pytest.approx(-8.0)
    assert st["pinned"] is None  # no saturation limits given
    assert len(p2["pattern"]) == 38 and p2["pattern"][RF6] == pytest.approx(100.0)


def test_pattern_statistics_pool_demos_and_ignore_channel_order():
    demos = [_synthetic(100.0, 20.0), _synthetic(50.0, 10.0)]
    real = pattern_statistics({2: demos}, names=CHANNEL_NAMES)
    assert real["primitives"][2]["n_demos"] == 2
    assert real["primitives"][2]["electrode"]["mean"] == pytest.approx(75.0)  # pooled
    to_sim = [align_channels(d, CHANNEL_NAMES, SIM_CHANNEL_NAMES) for d in demos]
    sim = pattern_statistics({2: to_sim}, names=SIM_CHANNEL_NAMES)
    assert sim["primitives"][2]["strongest"]["name"] == "RF6"
    assert sim["primitives"][2]["strongest"]["channel"] == 5  # RF6 in the simulator
    for key in ("rms", "ratio"):
        assert sim["primitives"][2][key] == pytest.approx(real["primitives"][2][key])


def test_pattern_statistics_pinned_with_limits():
    ds = {p: _synthetic() for p in (2, 3)}
    counts = {p: np.zeros((400, 38)) for p in (2, 3)}
    counts[2][:, 0] = 600.0  # LF1 pinned through primitive 2, free in primitive 3
    st = pattern_statistics(ds, names=CHANNEL_NAMES, saturation=(600.0, 240.0),
                            counts_by_prim=counts)
    pin = st["pinned"]
    assert pin["max"] == pytest.approx(0.5) and pin["max_name"] == "LF1"
    assert pin["n_over"] == {"0.1": 1, "0.9": 0}


def test_pattern_rows_targets():
    real = pattern_statistics({p: _synthetic() for p in (2, 3)}, names=CHANNEL_NAMES)
    # The same signal in the simulator's order, plus a 1 s-periodic swing on RF6 whose
    # fluctuation share is inside the target band, and far from saturation.
    k = np.arange(400)
    demo = _synthetic()
    demo[:, RF6] += 15.0 * np.sin(2 * np.pi * k / 101)
    sim_ds = align_channels(demo, CHANNEL_NAMES, SIM_CHANNEL_NAMES)
    sim = pattern_statistics({p: sim_ds for p in (2, 3)}, names=SIM_CHANNEL_NAMES,
                             saturation=(600.0, 240.0),
                             counts_by_prim={p: np.zeros((400, 38)) for p in (2, 3)})
    rows = pattern_rows(real, sim, apply_rms_ratio=True)
    by = {(r["statistic"], r["primitive"]): r for r in rows}
    assert by[("cosine", 2)]["simulated"] == pytest.approx(1.0, abs=1e-3)
    for key in ("cosine", "strongest", "electrode_share", "asymmetry", "rms"):
        assert by[(key, 3)]["inside"] is True, key
    assert by[("fluctuation_share", 2)]["band"] is None  # banded in primitive 3 only
    fl = by[("fluctuation_share", 3)]
    assert 0.03 <= fl["simulated"] <= 0.3 and fl["inside"] is True
    assert by[("pinned", "2-3")]["simulated"] == 0.0 and by[("pinned", "2-3")]["inside"]
    # A mirror image that falls does not make RF6 3x its size: the sign is kept.
    flipped = pattern_statistics({3: _synthetic(100.0, -40.0)}, names=CHANNEL_NAMES)
    row = next(r for r in pattern_rows(real, flipped) if r["statistic"] == "asymmetry")
    assert row["inside"] is False and row["simulated"].startswith("-2.50")
    # No simulated demos: every simulated value is missing, and the note says why.
    for r in pattern_rows(real, None):
        assert r["simulated"] is None and r["inside"] is None
        assert "no simulated demos at this tilt" in r["note"]
    table = format_pattern_rows(rows)
    assert table.startswith("| pattern statistic | prim | real | simulated | target |")
    assert all(line.count("|") == 7 for line in table.splitlines() if line.startswith("|"))


# ---------------------------------------------------------------------------- real trials
@pytest.fixture(scope="module")
def real_trials():
    return [load_real_trial(p) for p in (DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH)]


@pytest.fixture(scope="module")
def real_stats(real_trials):
    out = []
    for trial in real_trials:
        rec = real_recording(trial)
        out.append(pattern_statistics({p: rec.dS[p] for p in (2, 3)}, names=CHANNEL_NAMES))
    return out


def test_both_trials_ship_with_their_checksums_and_tilts():
    assert HAND208_ROLL_DEG == 6.25
    assert {deg for _, _, deg in SHIPPED_TRIALS.values()} == {2.5, 6.25}
    for path, sha, _ in SHIPPED_TRIALS.values():
        assert path.is_file() and file_sha256(path) == sha
        assert (path.parent / "LICENSE-gsutanto-dmp").is_file()


# Regression pins, not the authors' numbers: issue 21's table (primitive 2 / 3: RF6's mean
# dS, its power share, LF16's mean dS), which a session measured on the two shipped
# trials and this code (asm_envs.calibration.pattern) reproduced when it was added,
# commit b86c67f; the same commit measured the RMS of dS and the cosines between the two
# trials. The authors publish none of them. The independent check is
# test_real_trials_pattern_equals_plain_numpy_from_the_authors_files.
ISSUE_21_PIN = {0: {2: (84, 0.69, 20), 3: (112, 0.73, 28)},
                1: {2: (445, 0.92, 35), 3: (748, 0.96, 50)}}
HAND208_RMS_PIN = {2: 75.9, 3: 125.2}  # [counts], +-0.1
TRIALS_COSINE_PIN = {2: 0.85, 3: 0.87}  # +-0.01
RF6, LF16 = CHANNEL_NAMES.index("RF6"), CHANNEL_NAMES.index("LF16")


@pytest.mark.parametrize("trial", [0, 1])
@pytest.mark.parametrize("prim", [2, 3])
def test_real_trials_pattern_regression_pin(real_stats, trial, prim):
    row = real_stats[trial]["primitives"][prim]
    rf6, share, lf16 = ISSUE_21_PIN[trial][prim]
    assert row["strongest"]["name"] == "RF6" and row["strongest"]["sign"] == 1
    assert row["electrode"]["mean"] == pytest.approx(rf6, abs=2)
    assert row["electrode"]["power_share"] == pytest.approx(share, abs=0.01)
    assert row["mirror"]["name"] == "LF16"
    assert row["mirror"]["mean"] == pytest.approx(lf16, abs=2)
    assert row["ratio"] >= 3.0  # the robot's fingers are asymmetric


def test_real_trials_share_one_pattern_and_their_rms_regression_pin(real_stats):
    a, b = real_stats
    for prim, cos in TRIALS_COSINE_PIN.items():
        assert pattern_cosine(a["primitives"][prim]["pattern"],
                              b["primitives"][prim]["pattern"]) == pytest.approx(cos, abs=0.01)
    for prim, rms in HAND208_RMS_PIN.items():
        assert b["primitives"][prim]["rms"] == pytest.approx(rms, abs=0.1)


@pytest.mark.parametrize("prim", [2, 3])
def test_real_trials_pattern_equals_plain_numpy_from_the_authors_files(real_stats, prim):
    """The pattern statistics against a few lines of numpy on ``dS`` rebuilt from each file
    by ``conftest.plain_real_trial`` (no ``asm_envs.calibration`` code)."""
    patterns = []
    for stats, path in zip(real_stats, (DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH), strict=True):
        ds = plain_real_trial(path, prim)["ds"]
        mean, power = ds.mean(axis=0), np.sum(ds ** 2, axis=0)
        row = stats["primitives"][prim]
        np.testing.assert_allclose(row["pattern"], mean, rtol=1e-9, atol=1e-9)
        assert row["rms"] == pytest.approx(np.sqrt(np.mean(ds ** 2)), rel=1e-9)
        assert row["strongest"]["name"] == CHANNEL_NAMES[int(np.argmax(np.abs(mean)))]
        assert row["electrode"]["mean"] == pytest.approx(mean[RF6], rel=1e-9)
        assert row["electrode"]["power_share"] == pytest.approx(power[RF6] / power.sum(),
                                                                rel=1e-9)
        assert row["mirror"]["mean"] == pytest.approx(mean[LF16], rel=1e-9)
        assert row["ratio"] == pytest.approx(mean[RF6] / mean[LF16], rel=1e-9)
        patterns.append(mean)
    a, b = patterns
    assert pattern_cosine(real_stats[0]["primitives"][prim]["pattern"],
                          real_stats[1]["primitives"][prim]["pattern"]) \
        == pytest.approx(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), rel=1e-9)


def test_real_fluctuation_share_as_defined(real_stats):
    # Issue 21's definition at the 100 Hz electrode rate (see the module docstring). The
    # values are regression pins of this code (commit b86c67f), not published numbers.
    assert real_stats[0]["primitives"][3]["fluctuation_share"] == pytest.approx(0.32, abs=0.01)
    assert real_stats[1]["primitives"][3]["fluctuation_share"] == pytest.approx(0.10, abs=0.01)
    # The second trial's primitive 2 lasts 1.65 s: nothing is left after the trim.
    assert real_stats[1]["primitives"][2]["fluctuation_share"] is None


def test_the_issues_fluctuation_numbers_are_300_hz_rows_read_as_100_hz(real_trials):
    issue = (0.21, 0.05)
    for trial, quoted, defined in zip(real_trials, issue, (0.32, 0.10), strict=True):
        rows = expected_traces(trial)[2].ds[:, RF6]  # primitive 3 on the 300 Hz rows
        assert fluctuation_share(rows, rate_hz=100.0) == pytest.approx(quoted, abs=0.01)
        # Read at their true rate the rows give the 100 Hz updates' value back.
        assert fluctuation_share(rows, rate_hz=300.0) == pytest.approx(defined, abs=0.01)


# ---------------------------------------------------------------------------- command
@pytest.fixture(scope="module")
def dataset_two_tilts(tmp_path_factory):
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.skills import load_default_skill

    out = tmp_path_factory.mktemp("pattern_tiny")
    path = collect_dataset(out, settings_deg=(2.5, 6.25), demos_per_setting=1, seed=0,
                           skill=load_default_skill(), progress=False, backend="serial")
    assert path == out / "dataset.h5"
    return path


def calibrate(*argv: str) -> int:
    """``asm-envs calibrate ARGV...``, in this process; its exit status."""
    return main(["calibrate", *argv])


def test_calibrate_prints_the_pattern_rows(dataset_two_tilts, tmp_path, capsys):
    out = tmp_path / "cal"
    assert calibrate("--out", str(out), "--dataset", str(dataset_two_tilts),
                     "--no-collect") == 0
    printed = capsys.readouterr().out
    assert "| statistic | prim | real | simulated | band | inside |" in printed  # issue 10
    assert printed.count("| pattern statistic | prim | real | simulated | target |") == 2
    assert "real trial scraping_2019-07_62e52e4_hand208.npz (about +6.25 deg) vs 1 " \
           "simulated demos at 6.25 deg" in printed
    doc = json.loads((out / "results.json").read_text())
    pat = doc["pattern"]
    assert [t["roll_deg"] for t in pat["trials"]] == [2.5, 6.25]
    for t in pat["trials"]:
        assert t["simulated"] is not None and t["sim_dataset"] == str(dataset_two_tilts)
        keys = {r["statistic"] for r in t["rows"]}
        assert keys == {"cosine", "strongest", "electrode_share", "asymmetry",
                        "fluctuation_share", "rms", "pinned"}
    # The real column of the cosine row is the cosine between the two real trials.
    cos = [r for r in pat["trials"][0]["rows"] if r["statistic"] == "cosine"]
    assert [round(r["real"], 2) for r in cos] == [0.85, 0.87]
    rms = {r["primitive"]: r for r in pat["trials"][1]["rows"] if r["statistic"] == "rms"}
    assert rms[3]["band"] == pytest.approx([0.5 * 125.2, 2 * 125.2], abs=0.1)
    assert [p["roll_deg"] for p in pat["pinned_by_setting"]] == [2.5, 6.25]
    # the limits are the film law's of the sensor the dataset was made with (its metadata)
    from asm_envs.sim.tactile import TactileConfig

    assert pat["pinned_by_setting"][0]["limits"] == pytest.approx(
        list(TactileConfig().response_range), abs=0.01)
    assert pat["targets"]["cosine_min"] == PATTERN_TARGETS["cosine_min"]
    expected = all(r["inside"] for t in pat["trials"] for r in t["rows"]
                   if r["inside"] is not None) and all(
        p["inside"] for p in pat["pinned_by_setting"])
    assert doc["pattern_all_inside"] == expected
    png = (out / "calibration.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    rc = calibrate("--out", str(out), "--dataset", str(dataset_two_tilts), "--strict-pattern",
                   "--no-collect")
    assert rc == (0 if expected else 1)


def test_calibrate_without_demos_at_a_trials_tilt(dataset_two_tilts, tmp_path, capsys):
    out = tmp_path / "cal"
    argv = ["--out", str(out), "--dataset", str(dataset_two_tilts),
            "--trial", f"{HAND208_TRIAL_PATH}@7.5", "--no-collect"]
    assert calibrate(*argv) == 0
    printed = capsys.readouterr().out
    assert "vs no simulated demos at 7.5 deg" in printed
    (trial,) = json.loads((out / "results.json").read_text())["pattern"]["trials"]
    assert trial["simulated"] is None and trial["roll_text"] == "+7.5 deg"
    assert all(r["simulated"] is None and "no simulated demos at this tilt" in r["note"]
               for r in trial["rows"])
    assert calibrate(*argv, "--strict-pattern") == 1  # not measured is not met


def test_calibrate_rejects_bad_trials(dataset_two_tilts, tmp_path, capsys):
    base = ["--out", str(tmp_path / "cal"), "--dataset", str(dataset_two_tilts), "--no-collect"]
    assert calibrate(*base, "--trial", str(tmp_path / "nope.npz")) == 2
    assert "nope.npz is missing" in capsys.readouterr().err
    other = tmp_path / "other.npz"
    other.write_bytes(DEFAULT_TRIAL_PATH.read_bytes() + b"\0")  # not a shipped file
    assert calibrate(*base, "--trial", str(other)) == 2
    assert f"--trial {other}@DEG" in capsys.readouterr().err
    assert calibrate(*base, "--sim-dataset", str(tmp_path / "nope.h5")) == 2
    assert "nope.h5 is missing" in capsys.readouterr().err
    assert not (tmp_path / "cal" / "results.json").exists()


def test_calibrate_collects_the_settings_no_dataset_holds(dataset_two_tilts, tmp_path,
                                                          capsys):
    """The plain command measures every target: a tilt the datasets lack (here -5 deg for
    the pinning rows) is collected with the default skill into OUT/pattern_demos."""
    out = tmp_path / "cal"
    assert calibrate("--out", str(out), "--dataset", str(dataset_two_tilts),
                     "--pattern-settings", "-5", "--pattern-demos", "1") == 0
    printed = capsys.readouterr().out
    assert "collecting 1 corrected demos at [-5.0] deg" in printed
    from asm_envs.datasets.hdf5 import load_dataset

    extra = load_dataset(out / "pattern_demos" / "dataset.h5")
    assert list(extra.settings_deg) == [-5.0] and len(extra.demos) == 1
    pinned = json.loads((out / "results.json").read_text())["pattern"]["pinned_by_setting"]
    assert -5.0 in [p["roll_deg"] for p in pinned]
    # nothing missing: nothing collected
    again = tmp_path / "cal2"
    assert calibrate("--out", str(again), "--dataset", str(dataset_two_tilts),
                     "--pattern-settings", "2.5") == 0
    assert "collecting" not in capsys.readouterr().out
    assert not (again / "pattern_demos").exists()


def test_calibrate_refuses_bad_pattern_options_before_any_work(tmp_path, capsys):
    from asm_envs.errors import ConfigError
    from asm_envs.studies.calibrate import run_calibration

    for flags, message in ((["--pattern-demos", "0"], "--pattern-demos=0 is out of range"),
                           (["--pattern-settings", "30"], "--pattern-settings [30.0] is out")):
        with pytest.raises(SystemExit) as exc:
            calibrate("--out", str(tmp_path / "cal"), *flags)
        assert exc.value.code == 2 and message in capsys.readouterr().err
    with pytest.raises(ConfigError, match="pattern_demos=0"):
        run_calibration(tmp_path / "cal", pattern_demos=0)
    with pytest.raises(ConfigError, match=r"pattern_settings=\[-25\.0\]"):
        run_calibration(tmp_path / "cal", pattern_settings=[-25.0])
    assert not (tmp_path / "cal").exists()
