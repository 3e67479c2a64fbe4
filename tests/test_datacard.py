"""Data-card statistics (asm_envs.datasets.datacard) on a small synthetic dataset file.

Properties: the phase bands partition the pairs and the coupling term's energy; a band's
numbers equal a direct computation; bad band edges are a clear error.
"""

from __future__ import annotations

import numpy as np
import pytest

from asm_envs.datasets.datacard import (
    format_phase_statistics,
    phase_statistics,
    setting_statistics,
)
from asm_envs.datasets.hdf5 import ROLL_AXIS, load_dataset
from feedback_models.bench import write_synthetic_dataset


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    path = tmp_path_factory.mktemp("datacard") / "dataset.h5"
    write_synthetic_dataset(path, settings_deg=(2.5, 10.0), demos_per_setting=3,
                            durations_s=(0.3, 1.0, 1.2), seed=1)
    return load_dataset(path)


def test_phase_bands_partition_pairs_and_energy(ds):
    rows = phase_statistics(ds)
    for prim in (2, 3):
        mine = [r for r in rows if r["primitive"] == prim]
        assert sum(r["row_fraction"] for r in mine) == pytest.approx(1.0)
        assert sum(r["c_sq_fraction"] for r in mine) == pytest.approx(1.0)
        assert all(0.0 <= r["u_rel"] <= 1.0 for r in mine)


def test_a_band_matches_a_direct_computation(ds):
    rows = phase_statistics(ds, bands=(0.0, 0.25, 1.0 + 1e-12))
    sp = ds.primitive(3)
    c, m = sp.C[:, ROLL_AXIS], sp.p < 0.25
    (tail,) = [r for r in rows if r["primitive"] == 3 and r["p_lo"] == 0.0]
    assert tail["row_fraction"] == pytest.approx(m.mean())
    assert tail["c_roll_mean"] == pytest.approx(c[m].mean())
    assert tail["c_roll_std"] == pytest.approx(c[m].std())
    assert tail["c_sq_fraction"] == pytest.approx(np.sum(c[m] ** 2) / np.sum(c**2))
    assert tail["u_rel"] == pytest.approx(np.abs(sp.u[m]).mean() / np.abs(sp.u).max())
    assert "share of pairs" in format_phase_statistics(rows)


def test_bad_bands_are_rejected(ds):
    with pytest.raises(ValueError, match="bands="):
        phase_statistics(ds, bands=(0.5, 0.1))


def test_setting_statistics_count_every_pair(ds):
    rows = setting_statistics(ds)
    for prim in (2, 3):
        assert sum(r["pairs"] for r in rows if r["primitive"] == prim) == len(ds.primitive(prim).p)


def test_electrode_span_of_a_known_ramp():
    from pathlib import Path

    from asm_envs.datasets.datacard import electrode_span
    from asm_envs.datasets.hdf5 import DemoRecord, FeedbackDataset

    n_tac, k0 = 50, 20  # primitive 2 starts at tactile sample 20 (pose sample 60)
    raw = {"t_pose": np.arange(3 * n_tac) / 300.0,
           "segments": np.array([0, 3 * k0, 3 * k0 + 30, 3 * n_tac]),
           "t_tactile": np.arange(n_tac) / 100.0,
           "tactile": np.tile(np.arange(n_tac)[:, None], (1, 38)).astype(np.int32)}
    demos = [DemoRecord(f"s0_t{i:02d}", 5.0, i, 0, 0, raw, {}) for i in range(2)]
    span = electrode_span(FeedbackDataset(Path("memory.h5"), {}, demos), percentile=0.0)
    # offset = mean of samples 0..4 = 2; deviations run from k0 - 2 to n_tac - 1 - 2
    assert span == {"low": k0 - 2.0, "high": n_tac - 3.0, "min": k0 - 2.0,
                    "max": n_tac - 3.0, "demos": 2}
    with pytest.raises(ValueError, match="percentile="):
        electrode_span(FeedbackDataset(Path("memory.h5"), {}, demos), percentile=50.0)


def _pairs_dataset(make_dS):
    from pathlib import Path

    from asm_envs.datasets.hdf5 import DemoRecord, FeedbackDataset, PrimitivePairs

    rng = np.random.default_rng(0)
    demos = []
    for i in range(4):
        prims = {}
        for prim in (1, 2, 3):
            k = 500
            prims[prim] = PrimitivePairs(t=np.arange(k) / 100.0, p=np.linspace(1, 0, k),
                                         u=np.zeros(k), dS=make_dS(rng, k),
                                         C_target=np.zeros((k, 3)))
        demos.append(DemoRecord(f"s0_t{i:02d}", 5.0, i, 0, 0, {}, prims))
    return FeedbackDataset(Path("memory.h5"), {}, demos)


def test_pca_spectrum_of_a_rank_two_signal_and_of_white_noise():
    from asm_envs.datasets.datacard import format_pca_spectrum, pca_spectrum

    basis = np.linalg.qr(np.random.default_rng(1).normal(size=(38, 2)))[0].T  # (2, 38)
    low = pca_spectrum(_pairs_dataset(
        lambda rng, k: (rng.normal(size=(k, 2)) * [10.0, 3.0]) @ basis))
    for r in low:
        assert r["dims_99"] == 2 and r["dims_90"] <= 2
        assert r["top7_share"] == pytest.approx(1.0)
        assert r["floor_share"] == pytest.approx(0.0, abs=1e-9)
    white = pca_spectrum(_pairs_dataset(lambda rng, k: rng.normal(size=(k, 38))))
    for r in white:
        assert r["dims_99"] >= 36 and r["top7_share"] < 0.3
        assert r["floor_share"] == pytest.approx(1.0, abs=0.25)
    assert "paper, 99 %" in format_pca_spectrum(white)
