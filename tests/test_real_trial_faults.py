"""Faulty channels of a real trial: the loader finds the hand-208 trial's duplicated LF pairs.

The expected pairs are not our measurement: they are the ones ``shared/data/robot_geometry.md``
lists for that trial's faulty left finger (LF1 = LF8, ..., LF18 = LF19).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from asm_envs.calibration.channel_faults import detect_channel_faults
from asm_envs.calibration.real_trial import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_PATH,
    HAND208_TRIAL_PATH,
    load_real_trial,
)

#: The duplicated pairs of the hand-208 trial's left finger, as robot_geometry.md lists them.
HAND208_PAIRS = {("LF1", "LF8"), ("LF2", "LF4"), ("LF5", "LF6"), ("LF7", "LF10"),
                 ("LF9", "LF17"), ("LF11", "LF12"), ("LF13", "LF15"), ("LF14", "LF16"),
                 ("LF18", "LF19")}


def test_hand208_trial_warns_and_names_its_duplicated_lf_pairs() -> None:
    with pytest.warns(UserWarning, match="unsound") as rec:
        trial = load_real_trial(HAND208_TRIAL_PATH)
    assert "LF14=LF16" in str(rec[0].message)
    faults = trial.faults
    assert {(a, b) for a, b, _ in faults.duplicate_pairs} == HAND208_PAIRS
    assert all(d <= 4.0 for _, _, d in faults.duplicate_pairs)
    assert faults.flat == ()
    # every member of a pair is unsound (which one is the real electrode is unknown), and
    # only LF3 of the left finger is left; every RF channel is sound
    assert set(faults.unsound) == {n for p in HAND208_PAIRS for n in p}
    assert [n for n in trial.sound_channels if n.startswith("LF")] == ["LF3"]
    assert all(n in trial.sound_channels for n in CHANNEL_NAMES if n.startswith("RF"))
    assert trial.summary()["faults"]["unsound"] == list(faults.unsound)


def test_sound_trial_has_no_faults_and_loads_without_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trial = load_real_trial(DEFAULT_TRIAL_PATH)
    assert not trial.faults.any
    assert trial.sound_channels == CHANNEL_NAMES


def test_duplicate_flat_and_quiet_channels_told_apart() -> None:
    rng = np.random.default_rng(0)
    k = 400
    signal = 800.0 + 60.0 * np.sin(np.linspace(0.0, 6.0, k))
    x = np.stack([
        np.round(signal + rng.normal(0.0, 0.5, k)),          # a
        np.round(signal + rng.normal(0.0, 0.5, k)),          # a read again: a duplicate
        np.full(k, 812.0),                                   # stuck: flat
        np.round(700.0 + rng.normal(0.0, 0.7, k)),           # quiet but sound
        np.round(701.0 + rng.normal(0.0, 0.7, k)),           # quiet, near the other
        np.round(500.0 + 40.0 * np.cos(np.linspace(0, 5, k))),  # moving, sound
    ], axis=1)
    f = detect_channel_faults(x, ["a", "a2", "stuck", "q1", "q2", "m"])
    assert [(p[0], p[1]) for p in f.duplicate_pairs] == [("a", "a2")]
    assert f.flat == ("stuck",)
    assert f.unsound == ("a", "a2", "stuck")
    # a looser ratio lets the two quiet channels' agreement count as a duplicate
    assert ("q1", "q2") in {(p[0], p[1]) for p in
                            detect_channel_faults(x, ["a", "a2", "stuck", "q1", "q2", "m"],
                                                  duplicate_range_ratio=0.0).duplicate_pairs}


@pytest.mark.parametrize("counts, names", [
    (np.zeros((1, 2)), ["a", "b"]),
    (np.zeros((5, 2)), ["a"]),
    (np.full((5, 2), np.nan), ["a", "b"]),
])
def test_bad_input_is_a_clear_error(counts: np.ndarray, names: list[str]) -> None:
    with pytest.raises(ValueError, match="out of range"):
        detect_channel_faults(counts, names)


def test_pattern_rows_leave_the_unsound_channels_out_of_every_target() -> None:
    """A faulty channel neither spoils the cosine nor carries the RF6 / LF16 target."""
    from asm_envs.calibration.dataset_stats import SIM_CHANNEL_NAMES
    from asm_envs.calibration.pattern import pattern_rows, pattern_statistics

    rng = np.random.default_rng(0)
    base = rng.normal(0.0, 1.0, (50, 38))
    base[:, CHANNEL_NAMES.index("RF6")] += 80.0
    real_ds = base.copy()
    # the real trial's faulty LF16 reads something the simulation cannot have
    real_ds[:, CHANNEL_NAMES.index("LF16")] += 200.0
    real = pattern_statistics({2: real_ds}, names=CHANNEL_NAMES)
    sim_ds = base[:, [CHANNEL_NAMES.index(n) for n in SIM_CHANNEL_NAMES]]
    sim = pattern_statistics({2: sim_ds}, names=SIM_CHANNEL_NAMES)
    plain = {r["statistic"]: r for r in pattern_rows(real, sim)}
    masked = {r["statistic"]: r for r in pattern_rows(real, sim, unsound=["LF16", "LF14"])}
    assert plain["cosine"]["simulated"] < 0.5  # the fault dominates the pattern
    assert masked["cosine"]["simulated"] == pytest.approx(1.0, abs=1e-9)
    assert "sound channels" in masked["cosine"]["note"]
    assert plain["asymmetry"]["band"] is not None
    assert masked["asymmetry"]["band"] is None and masked["asymmetry"]["inside"] is None
