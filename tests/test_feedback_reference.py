"""Tests of the privileged tilt-and-phase oracle (feedback_models.reference).

Properties: zero error when every demo of a setting has the same phase-indexed coupling
term, even on different phase grids (the interpolation is exact for C linear in p);
the NMSE of per-demo constant offsets equals its hand computation; it never looks at
another setting's demos; a setting with no training demo is a clear error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asm_envs.datasets import ROLL_AXIS, DemoRecord, FeedbackDataset, PrimitivePairs
from feedback_models.reference import tilt_phase_oracle, tilt_phase_oracle_fold


def _dataset(c_of, settings=(2.5, 10.0), trials=4, lengths=(60, 80, 70, 90)) -> FeedbackDataset:
    """Demos whose roll coupling term is ``c_of(roll, trial, p)``; other columns zero."""
    demos = []
    for si, roll in enumerate(settings):
        for trial in range(trials):
            prims = {}
            for i in (1, 2, 3):
                k = lengths[trial % len(lengths)] + 5 * i
                p = np.linspace(1.0, 0.0, k)  # decreasing, as the canonical phase is
                C = np.zeros((k, 3))
                C[:, ROLL_AXIS] = c_of(roll, trial, p)
                prims[i] = PrimitivePairs(t=np.arange(k) / 100.0, p=p, u=np.zeros(k),
                                          dS=np.zeros((k, 38)), C_target=C)
            demos.append(DemoRecord(f"s{si}_t{trial:02d}", float(roll), trial, si, 0, {}, prims))
    return FeedbackDataset(Path("memory.h5"), {}, demos)


def test_zero_error_for_repeatable_demos_on_different_phase_grids():
    ds = _dataset(lambda roll, trial, p: roll * (0.3 + 2.0 * p))
    for k in range(4):
        assert tilt_phase_oracle_fold(ds, 2, k) == pytest.approx(0.0, abs=1e-20)


def test_constant_offsets_match_the_hand_computation():
    offsets = np.array([0.0, 1.0, -2.0, 4.0])
    ds = _dataset(lambda roll, trial, p: roll * p + offsets[trial])
    fold = 2
    err, tgt = [], []
    for d in ds.demos:
        if d.trial != fold:
            continue
        pp = d.primitives[3]
        peers = np.delete(offsets, fold).mean()
        err.append(np.full(len(pp.p), offsets[fold] - peers))
        tgt.append(pp.C_target[:, ROLL_AXIS])
    expected = np.mean(np.concatenate(err) ** 2) / np.var(np.concatenate(tgt))
    assert tilt_phase_oracle_fold(ds, 3, fold) == pytest.approx(expected, rel=1e-12)


def test_other_settings_never_enter_the_prediction():
    # The two settings' coupling terms differ by a factor of 1000, but within a setting
    # every demo is the same line in p: the oracle is exact only if no demo of the other
    # setting enters a prediction.
    ds = _dataset(lambda roll, trial, p: (1000.0 if roll > 5 else 1.0) * (2.0 - 3.0 * p))
    out = tilt_phase_oracle(ds, (2, 3), range(4))
    for prim in ("2", "3"):
        cell = out[prim]["gen"]
        assert cell["mean"] == pytest.approx(0.0, abs=1e-20) and len(cell["folds"]) == 4


def test_a_setting_without_training_demos_is_an_error():
    ds = _dataset(lambda roll, trial, p: p, trials=1)
    with pytest.raises(ValueError, match="no training demo"):
        tilt_phase_oracle_fold(ds, 2, 0)
