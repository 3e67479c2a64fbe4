"""Tests of the leave-one-demo-out benchmark (feedback_models.bench and asm-envs benchmark).

Properties: the fold construction never leaks a held-out demo and splits 85/7.5/7.5;
a --quick run on a small synthetic dataset file writes the full results schema with
finite values, PMNN learns the phase-dependent ground truth, the run is deterministic
and independent of the protocol flag; the paired statistics match hand computations;
the paper protocol is optimistic (<= honest on the generalization NMSE) and says so.
"""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asm_envs.cli import main, subcommand_parser
from asm_envs.cli.registry import get_subcommand
from asm_envs.datasets import load_dataset
from feedback_models.bench import (
    DEFAULT_BUDGET,
    PAPER_TABLE_I,
    QUICK_BUDGET,
    SPLIT_FRACTIONS,
    SPLITS,
    Budget,
    budget_for,
    build_jobs,
    dominant_feature_mask,
    fold_rows,
    folds_to_run,
    job_seed,
    make_model,
    optimistic_ridge_path,
    paired_comparison,
    split_sizes,
    write_synthetic_dataset,
)
from feedback_models.model import FeedbackModel
from feedback_models.registry import FAMILIES, family_ids, get_family

# ----------------------------------------------------------------------- folds


@settings(max_examples=200, deadline=None)
@given(st.integers(min_value=7, max_value=200_000))
def test_split_sizes_are_85_75_75_within_one_row(n):
    n_tr, n_va, n_te = split_sizes(n)
    assert n_tr + n_va + n_te == n
    assert min(n_tr, n_va, n_te) >= 1
    for size, frac in zip((n_tr, n_va, n_te), SPLIT_FRACTIONS, strict=True):
        assert abs(size - frac * n) <= 1.0 + 1e-9


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    # 3 settings x 4 demos, short primitives: K = 4 folds, ~100-150 rows per demo.
    path = tmp_path_factory.mktemp("bench_data") / "dataset.h5"
    return write_synthetic_dataset(path, settings_deg=(2.5, 6.0, 10.0), demos_per_setting=4,
                                   durations_s=(0.5, 1.2, 1.2), seed=3)


def test_folds_never_leak_and_partition_the_rows(tiny_dataset):
    ds = load_dataset(tiny_dataset)
    assert ds.n_folds == 4
    for prim in (2, 3):
        st_ = ds.primitive(prim)
        n = st_.dS.shape[0]
        for k in range(ds.n_folds):
            train_demos, held = ds.leave_one_demo_out(k)
            # The k-th demo of every setting is held out, and nothing else.
            assert sorted(ds.demos[j].roll_deg for j in held) == ds.settings_deg
            assert {ds.demos[j].trial for j in held} == {k}
            rows = fold_rows(st_.demo, held, job_seed(0, prim, k))
            parts = rows.as_dict()
            allrows = np.concatenate(list(parts.values()))
            assert allrows.size == n and np.unique(allrows).size == n  # a partition
            assert set(st_.demo[rows.gen]) == set(held)
            np.testing.assert_array_equal(rows.gen, np.flatnonzero(np.isin(st_.demo, held)))
            for name in ("train", "val", "test"):
                assert not np.isin(st_.demo[parts[name]], held).any(), (prim, k, name)
            m = n - rows.gen.size
            assert (rows.train.size, rows.val.size, rows.test.size) == split_sizes(m)
            for size, frac in zip((rows.train.size, rows.val.size, rows.test.size),
                                  SPLIT_FRACTIONS, strict=True):
                assert abs(size - frac * m) <= 1.0
            # Shuffled (the pooled rows are not in stored order) and seeded.
            assert not np.all(np.diff(rows.train) > 0)
            again = fold_rows(st_.demo, held, job_seed(0, prim, k))
            np.testing.assert_array_equal(again.train, rows.train)
            other = fold_rows(st_.demo, held, job_seed(1, prim, k))
            assert not np.array_equal(other.train, rows.train)


# -------------------------------------------------------------------- registry


def test_one_registry_builds_every_family_and_resolves_every_file_family():
    """The family ids come from one table, and every row's class is the one its model
    files name (the class registry)."""
    assert family_ids() == ("pmnn_100", "pmnn_6", "pmnn_0", "ffnn", "ffnn_phase", "pca_rbf",
                            "ae_rbf")
    classes = FeedbackModel.family_classes()
    assert {f.model_class.family for f in FAMILIES.values()} == {"pmnn", "ffnn", "pca_rbf",
                                                                 "ae_rbf"}
    for fid, fam in FAMILIES.items():
        model = make_model(fid, QUICK_BUDGET, seed=5)
        assert type(model) is fam.model_class and model.seed == 5
        assert model.num_threads == 1
        assert classes[model.family] is fam.model_class
        for k, v in fam.kwargs.items():
            assert model.config[k] == v
        training = QUICK_BUDGET.training_for(fam)
        if fam.trains is None:
            assert training is None and "max_steps" not in model.config
        elif fam.trains == "encoder":
            # The autoencoder keeps its own learning rate and dropout.
            assert model.training == training
            assert training.max_steps == QUICK_BUDGET.ae_max_steps
            assert training.lr == fam.model_class.default_training.lr
            assert training.dropout == 0.0
        else:
            assert model.training == training
            assert (training.max_steps, training.lr, training.dropout) == (
                QUICK_BUDGET.max_steps, QUICK_BUDGET.lr, 0.5)
    with pytest.raises(ValueError, match="family='svm'"):
        get_family("svm")


# ---------------------------------------------------------------- paired stats


def test_paired_comparison_matches_hand_computation():
    a = np.array([10.0, 20.0, 30.0, 40.0, 50.0])
    # Differences +1 +2 +3 +4 +5: ranks all positive, W- = 0; exact two-sided
    # p = 2 * P(W <= 0) = 2 / 2^5.
    c = paired_comparison(a, a + [1, 2, 3, 4, 5])
    assert (c["n"], c["wins"], c["losses"], c["ties"]) == (5, 5, 0, 0)
    assert c["p_value"] == pytest.approx(2 / 32)
    assert c["mean_diff"] == pytest.approx(3.0)
    # Differences +1 +2 +3 +4 -5: W- = 5; subsets of {1..5} with rank sum <= 5 are
    # {}, {1}..{5}, {1,2}, {1,3}, {1,4}, {2,3}: 10 of 32, two-sided p = 20/32.
    c = paired_comparison(a, a + [1, 2, 3, 4, -5])
    assert (c["wins"], c["losses"]) == (4, 1)
    assert c["p_value"] == pytest.approx(20 / 32)
    assert c["mean_diff"] == pytest.approx(1.0)
    # A tie counts as neither a win nor a loss; all-equal gives p = 1.
    c = paired_comparison([1.0, 2.0, 3.0], [1.0, 3.0, 2.0])
    assert (c["wins"], c["losses"], c["ties"]) == (1, 1, 1)
    assert paired_comparison([1.0, 2.0], [1.0, 2.0])["p_value"] == 1.0
    with pytest.raises(ValueError):
        paired_comparison([1.0, 2.0], [1.0])


def test_dominant_feature_mask_marks_the_top_k_of_each_row():
    rng = np.random.default_rng(0)
    W = rng.normal(size=(25, 100))
    mask = dominant_feature_mask(W, 10)
    assert mask.shape == W.shape and np.all(mask.sum(axis=1) == 10)
    A = np.abs(W)
    for i in range(25):
        assert A[i, mask[i]].min() > A[i, ~mask[i]].max()


# ------------------------------------------------------------------ end to end


@pytest.fixture(scope="module")
def runs(tiny_dataset, tmp_path_factory):
    out = {}
    # The paper-protocol run needs only one gradient-trained and one closed-form family:
    # every run computes both protocols, so the honest run checks <= for all families.
    for name, extra in (("honest", []),
                        ("paper", ["--paper-protocol", "--families", "pmnn_100", "pca_rbf"])):
        d = tmp_path_factory.mktemp(f"bench_{name}")
        rc = main(["benchmark", "--quick", "--dataset", str(tiny_dataset), "--out", str(d),
                   "--no-progress", "--workers", "2", *extra])
        assert rc == 0
        out[name] = (d, json.loads((d / "results.json").read_text()))
    return out


def test_quick_run_writes_the_full_schema_with_finite_values(runs):
    d, doc = runs["honest"]
    assert doc["protocol"] == "honest" and doc["optimistic"] is False
    res = doc["results"]
    assert set(res) == set(family_ids())
    for fam in family_ids():
        assert set(res[fam]) == {"2", "3"}
        for prim in ("2", "3"):
            assert set(res[fam][prim]) == set(SPLITS)
            for s in SPLITS:
                cell = res[fam][prim][s]
                assert set(cell) == {"mean", "std", "folds"}
                assert len(cell["folds"]) == 3  # --quick: 3 folds
                vals = [cell["mean"], cell["std"], *cell["folds"]]
                assert all(math.isfinite(v) and v >= 0 for v in vals)
                assert cell["mean"] == pytest.approx(np.mean(cell["folds"]))
                assert cell["std"] == pytest.approx(np.std(cell["folds"]))
    md = doc["metadata"]
    assert md["K"] == 4 and md["n_folds_run"] == 3 and md["folds"] == [0, 1, 2]
    assert md["dataset"]["path"].endswith("dataset.h5")
    assert len(md["dataset"]["metadata_digest"]) == 64 and md["dataset"]["synthetic"]
    assert md["wall_time_s"] > 0 and md["seed"] == 0
    # The recorded command line parses back to the run's options (a rerun redoes it).
    words = shlex.split(md["command"])
    assert words[:2] == ["asm-envs", "benchmark"]
    _, parser = subcommand_parser(get_subcommand("benchmark"))
    again = parser.parse_args(words[2:])
    assert (again.quick, again.dataset, again.out, again.workers, again.no_progress) == (
        True, Path(md["dataset"]["path"]), d, 2, True)
    assert again.families is None and again.seed == 0  # the defaults are left out
    assert set(md["seeds"]["per_prim_fold"]) == {f"{p}/{k}" for p in (2, 3) for k in range(3)}
    for prim in ("2", "3"):
        pca = doc["pca_dimensions"][prim]
        assert len(pca["per_fold"]) == 3 and 1 <= pca["mode"] <= 38 and pca["of"] == 38
    comps = doc["paired"]["comparisons"]
    assert set(comps) == set(family_ids()) - {"pmnn_100"}
    for fam, per_prim in comps.items():
        for prim, c in per_prim.items():
            assert 0 <= c["wins"] <= c["n"] == 3 and 0 < c["p_value"] <= 1
            ref = res["pmnn_100"][prim]["gen"]["folds"]
            oth = res[fam][prim]["gen"]["folds"]
            assert c["wins"] == sum(r < o for r, o in zip(ref, oth, strict=True))
    oracle = doc["reference"]["tilt_phase_oracle"]
    assert oracle["privileged"] is True
    for prim in ("2", "3"):
        cell = oracle["results"][prim]["gen"]
        assert len(cell["folds"]) == 3 and all(math.isfinite(v) and v >= 0 for v in cell["folds"])
        assert cell["mean"] == pytest.approx(np.mean(cell["folds"]))
    # Outputs: Markdown table with the paper's numbers, the figure.
    table = (d / "table.md").read_text()
    assert "tilt-and-phase oracle (privileged" in table
    assert "Table I" in table and "Generalization" in table
    p2 = PAPER_TABLE_I["2"]["gen"]
    assert f"{p2[0]:.2f}±{p2[1]:.2f}" in table and "Wilcoxon" in table
    assert (d / "nmse_and_dominant_features.png").stat().st_size > 10_000
    assert doc["dominant_features"]["2"]["shape"] == [25, 100]


def test_pmnn_learns_the_phase_dependent_ground_truth(runs):
    res = runs["honest"][1]["results"]
    for prim in ("2", "3"):
        assert res["pmnn_100"][prim]["gen"]["mean"] < 0.4, res["pmnn_100"][prim]["gen"]
        # FFNN without phase inputs cannot know u, which the target scales with.
        assert res["pmnn_100"][prim]["gen"]["mean"] < res["ffnn"][prim]["gen"]["mean"]


def test_paper_protocol_is_optimistic_and_labelled(runs):
    d_h, honest = runs["honest"]
    d_p, paper = runs["paper"]
    assert paper["protocol"] == "paper_optimistic" and paper["optimistic"] is True
    assert "OPTIMISTIC" in paper["protocol_description"]
    assert paper["paired"]["optimistic"] is True
    table = (d_p / "table.md").read_text()
    assert table.lower().count("optimistic") >= 3
    # Same seed: the protocol flag (and the family subset) changes the reporting, not
    # the training: identical numbers for the families both runs have.
    for fam in ("pmnn_100", "pca_rbf"):
        assert paper["results_by_protocol"]["honest"][fam] == honest["results"][fam]
    assert paper["results"] == paper["results_by_protocol"]["paper_optimistic"]
    by = honest["results_by_protocol"]
    assert by["honest"] == honest["results"]
    n_strict = 0
    for fam in family_ids():
        for prim in ("2", "3"):
            h = by["honest"][fam][prim]["gen"]["folds"]
            o = by["paper_optimistic"][fam][prim]["gen"]["folds"]
            assert all(x <= y for x, y in zip(o, h, strict=True)), (fam, prim)
            n_strict += sum(x < y for x, y in zip(o, h, strict=True))
    assert n_strict > 0  # the selection does change something
    protocol_line = next(ln for ln in (d_h / "table.md").read_text().splitlines()
                         if ln.startswith("Protocol:"))
    assert "honest" in protocol_line and "optimistic" not in protocol_line.lower()


def test_the_budget_and_fold_options(tiny_dataset):
    assert budget_for() == DEFAULT_BUDGET and budget_for(True) == QUICK_BUDGET
    assert budget_for(True, max_steps=None, lr=0.5) == Budget(
        max_steps=600, eval_every=50, patience=12, batch_size=128, ae_max_steps=300, lr=0.5)
    with pytest.raises(ValueError, match="patience=0"):
        budget_for(patience=0)
    # K = 4: all folds by default, 3 with --quick, never more than K
    assert folds_to_run(tiny_dataset) is None
    assert folds_to_run(tiny_dataset, quick=True) == 3
    assert folds_to_run(tiny_dataset, 2, quick=True) == 2
    assert folds_to_run(tiny_dataset, 10) == 4


@pytest.mark.parametrize(("args", "message"), [
    (["--lr", "0"], "--lr=0.0 must be > 0"),
    (["--folds", "0"], "--folds=0 must be >= 1"),
    (["--patience", "0"], "--patience=0 must be >= 1"),
    (["--families", "svm"], "invalid choice: 'svm'"),
])
def test_bad_options_are_usage_errors(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["benchmark", "--synthetic", "--out", str(tmp_path / "out"), *args])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_a_config_for_a_family_not_run_is_a_usage_error(tmp_path, capsys):
    from feedback_models.bench import write_config

    cfg = write_config(tmp_path / "c.json", {"pca_rbf": {"model": {"variance": 0.95}}})
    with pytest.raises(SystemExit) as exit_info:
        main(["benchmark", "--synthetic", "--out", str(tmp_path / "out"), "--config",
              str(cfg), "--families", "pmnn_100"])
    assert exit_info.value.code == 2
    assert "overrides ['pca_rbf'], which are not among --families pmnn_100" in \
        capsys.readouterr().err


def test_missing_dataset_is_reported_clearly(tmp_path, capsys):
    rc = main(["benchmark", "--dataset", str(tmp_path / "nope" / "dataset.h5"),
               "--no-collect", "--out", str(tmp_path / "out"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "missing" in err and "asm-envs collect --out" in err
    # Only the default file name can be collected automatically; the reason is printed.
    rc = main(["benchmark", "--dataset", str(tmp_path / "mine.h5"), "--out",
               str(tmp_path / "out"), "--no-progress"])
    assert rc == 2 and "dataset.h5" in capsys.readouterr().err


def test_optimistic_ridge_path_matches_the_model_for_a_single_ridge(tiny_dataset):
    # The eigh-based ridge path of the paper protocol, given a one-value grid, must
    # reproduce the model's own SVD-based closed-form fit on every split.
    from feedback_models import PCARBF

    ds = load_dataset(tiny_dataset)
    sets = build_jobs(ds, ["pca_rbf"], [2], [1], 0, Budget())[0].sets
    for ridge in (1e-6, 1e-2):
        m = PCARBF(ridge=ridge)
        m.fit(sets["train"], sets["val"])
        vals, r = optimistic_ridge_path(m, sets)
        assert r == ridge
        for s in SPLITS:
            assert vals[s] == pytest.approx(float(m.score(sets[s])[0]), rel=1e-6, abs=1e-9)
