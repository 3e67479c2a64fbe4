"""Tests of ``asm-envs sim-to-real`` (:mod:`feedback_models.sim_to_real`) on small synthetic
datasets (no simulator).

Properties: a quick run on two training datasets (``--dataset`` and
``--dataset-randomized``) and both shipped real trials writes results.json, table.md and
the figures of every (dataset, trial), with every score finite and wired to each trial's
own targets (the zero predictor's MSE and NMSE and the real mean equal what
:func:`asm_envs.datasets.real_pairs.real_pairs` gives for that trial); the goals block is
:func:`goal_checks` of the PMNN-100 scores, and its logic is right on constructed
scores; the trials' tilts come from the shipped constants (a byte-for-byte copy is
recognised), and a non-shipped trial without ``--trial-tilt``, a wrong number of tilts,
a tilt that contradicts a shipped trial's and a missing file are clear errors; the
replay driven by the real coupling term itself reproduces the human's roll; a missing
dataset is a clear error, not a traceback; the command's help states the library's
defaults, and results.json records the command.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

import feedback_models.sim_to_real.datasets as s2r_datasets
from asm_envs.calibration import load_real_trial
from asm_envs.calibration.real_trial import (
    DEFAULT_TRIAL_PATH,
    DEFAULT_TRIAL_ROLL_DEG,
    HAND208_ROLL_DEG,
    HAND208_TRIAL_PATH,
)
from asm_envs.cli import main
from asm_envs.cli.main import subcommand_parser
from asm_envs.cli.registry import get_subcommand
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.real_pairs import real_coupling_target, real_pairs
from feedback_models.bench import write_synthetic_dataset
from feedback_models.sim_to_real.metrics import goal_checks, scores, trace_stats
from feedback_models.sim_to_real.protocol import TARGETS
from feedback_models.sim_to_real.replay import replay
from feedback_models.sim_to_real.teacher import teacher_settings
from feedback_models.sim_to_real.trials import resolve_trials

FAMILIES = ("pmnn_100", "pca_rbf")
TRIAL_LABELS = (DEFAULT_TRIAL_PATH.stem, HAND208_TRIAL_PATH.stem)


def _checked_args(argv):
    """``asm-envs sim-to-real``'s options parsed from ``argv``, defaults filled, checked."""
    module, parser = subcommand_parser(get_subcommand("sim-to-real"))
    args = parser.parse_args(argv)
    module.check_args(args, parser)
    return args


def _scores(nmse, mse, mse_zero, mean_pred):
    """A :func:`~feedback_models.sim_to_real.metrics.scores`-shaped row with the fields
    the goals read."""
    return {"nmse": nmse, "mse": mse, "mse_zero": mse_zero, "mean_pred": mean_pred}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("s2r")
    kw = {"demos_per_setting": 3, "durations_s": (1.0, 1.5, 1.5)}
    data = write_synthetic_dataset(tmp / "dataset.h5", **kw)
    data_rand = write_synthetic_dataset(tmp / "randomized.h5", seed=1, **kw)
    out = tmp / "out"
    rc = main(["sim-to-real", "--out", str(out), "--dataset", str(data),
               "--dataset-randomized", str(data_rand), "--no-wide", "--no-collect", "--quick",
               "--families", *FAMILIES,
               "--no-progress"])
    assert rc == 0
    return out, json.loads((out / "results.json").read_text())


def test_outputs_cover_every_dataset_and_trial(run):
    out, doc = run
    assert list(doc["datasets"]) == ["default", "randomized"]
    assert list(doc["trials"]) == list(TRIAL_LABELS)
    assert [t["tilt_deg"] for t in doc["trials"].values()] == [DEFAULT_TRIAL_ROLL_DEG,
                                                               HAND208_ROLL_DEG]
    assert all(t["tilt_source"] == "shipped" for t in doc["trials"].values())
    names = ["results.json", "table.md"]
    for ds in doc["datasets"]:
        for tr in TRIAL_LABELS:
            names += [f"sim_to_real_{ds}_{tr}.png", f"replay_{ds}_{tr}.png"]
    for name in names:
        assert (out / name).stat().st_size > 0
    table = (out / "table.md").read_text()
    for ds in doc["datasets"]:
        assert f"Trained on the `{ds}` dataset" in table
    for tr in TRIAL_LABELS:
        assert f"| {tr} | " in table
    assert "Goals, PMNN-100, dataset `randomized`, finger map `rf_first`" in table
    # The earlier one-trial layout stays readable: the first dataset on the first trial.
    assert doc["reference_run"] == {"dataset": "default", "trial": TRIAL_LABELS[0]}
    assert doc["scores"] == doc["runs"]["default"][TRIAL_LABELS[0]]["scores"]
    assert math.isfinite(doc["scores"]["primary"]["rf_first"]["pmnn_100"]["2"]["nmse"])
    # The command that reruns it, options in the parser's order.
    assert doc["command"].startswith(f"asm-envs sim-to-real --out {out} --dataset ")
    assert doc["command"].endswith("--families pmnn_100 pca_rbf --quick --no-progress")


@pytest.mark.parametrize("trial_path", [DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH])
def test_scores_are_wired_to_each_trials_targets(run, trial_path):
    _, doc = run
    trial = load_real_trial(trial_path)
    for tid, (conv, sm) in TARGETS.items():
        pairs = real_pairs(trial, convention=conv, smoothing=sm)
        for ds in doc["datasets"]:
            sc = doc["runs"][ds][trial_path.stem]["scores"][tid]
            for fmap in ("rf_first", "lf_first"):
                for fam in FAMILIES:
                    for prim in (2, 3):
                        s = sc[fmap][fam][str(prim)]
                        c = pairs[prim].C_target[:, ROLL_AXIS]
                        assert s["nmse_zero"] == pytest.approx(np.mean(c ** 2) / np.var(c))
                        assert s["mse_zero"] == pytest.approx(np.mean(c ** 2))
                        assert s["mean_real"] == pytest.approx(c.mean())
                        assert math.isfinite(s["nmse"]) and s["nmse"] >= 0
                        assert s["mse"] == pytest.approx(s["nmse"] * np.var(c))
                        assert -1.0 <= s["corr"] <= 1.0
                        assert s["ratio"] == pytest.approx(s["mean_pred"] / s["mean_real"])


def test_pooled_block_weights_each_trial_equally(run):
    """The pooled NMSE from the per-trial numbers: mean MSE over mean var + var of means."""
    out, doc = run
    for ds in doc["datasets"]:
        for fmap in ("rf_first", "lf_first"):
            for fam in FAMILIES:
                for prim in ("2", "3"):
                    per = [doc["runs"][ds][tr]["scores"]["primary"][fmap][fam][prim]
                           for tr in TRIAL_LABELS]
                    var = [r["mse"] / r["nmse"] for r in per]  # each trial's own variance
                    means = [r["mean_real"] for r in per]
                    den = np.mean(var) + np.var(means)
                    got = doc["pooled"][ds][fmap][fam][prim]
                    assert got["nmse"] == pytest.approx(np.mean([r["mse"] for r in per])
                                                        / den, rel=1e-9)
                    assert got["nmse_zero"] == pytest.approx(
                        np.mean([r["mse_zero"] for r in per]) / den, rel=1e-9)
                    assert got["below_zero"] == (got["nmse"] < got["nmse_zero"])
                    assert got["n_trials"] == 2
    assert "Pooled over the 2 trials, dataset `default`" in (out / "table.md").read_text()


def test_goals_block_is_the_goal_checks_of_pmnn_100(run):
    _, doc = run
    tilts = {tr: t["tilt_deg"] for tr, t in doc["trials"].items()}
    assert set(doc["goals"]) == set(doc["datasets"])
    for ds, per_map in doc["goals"].items():
        # the goals are the geometric map's only: the swapped map is a diagnostic
        assert set(per_map) == {"rf_first"} and doc["result_map"] == "rf_first"
        for fmap, goals in per_map.items():
            got = {tr: doc["runs"][ds][tr]["scores"]["primary"][fmap]["pmnn_100"]
                   for tr in doc["trials"]}
            pooled = doc["pooled"][ds][fmap]["pmnn_100"]
            assert goals == json.loads(json.dumps(goal_checks(got, tilts, pooled=pooled)))
            # 2 trials x 2 primitives x 3 goals (NMSE, MSE vs zero, sign), one tilt
            # ordering per primitive, and 2 pooled goals per primitive
            assert goals["n_checks"] == 18 and goals["n_not_evaluated"] == 0
            assert isinstance(goals["passed"], bool)
            for c in goals["checks"]:
                if c["goal"] == "sign_right":
                    s = got[c["trial"]][str(c["prim"])]
                    assert c["passed"] == bool(np.sign(s["mean_pred"]) == np.sign(s["mean_real"]))


def test_teacher_is_compared_at_or_around_each_trials_tilt(run):
    _, doc = run
    for ds in doc["datasets"]:
        assert list(doc["runs"][ds][TRIAL_LABELS[0]]["teacher"]) == ["2.5"]
        assert list(doc["runs"][ds][TRIAL_LABELS[1]]["teacher"]) == ["5", "7.5"]
        assert doc["runs"][ds][TRIAL_LABELS[1]]["teacher"]["5"]["2"]["n_demos"] == 3
    assert teacher_settings([2.5, 5.0, 7.5, 10.0], 6.25) == [5.0, 7.5]
    assert teacher_settings([10.0, 2.5, 5.0], 5.0) == [5.0]
    assert teacher_settings([2.5, 5.0], 12.0) == [5.0]
    assert teacher_settings([2.5, 5.0], -1.0) == [2.5]
    with pytest.raises(ValueError, match="empty"):
        teacher_settings([], 2.5)


def test_a_wide_dataset_is_a_third_training_set_with_its_own_goals(tmp_path):
    kw = {"demos_per_setting": 3, "durations_s": (1.0, 1.5, 1.5)}
    data = write_synthetic_dataset(tmp_path / "dataset.h5", **kw)
    wide = write_synthetic_dataset(tmp_path / "wide.h5", seed=2, **kw)
    out = tmp_path / "out"
    rc = main(["sim-to-real", "--out", str(out), "--dataset", str(data), "--dataset-wide",
               str(wide), "--no-randomized", "--no-collect", "--quick", "--families",
               "pmnn_100", "--no-figures", "--no-progress"])
    assert rc == 0
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["datasets"]) == ["default", "wide"]
    assert doc["datasets"]["wide"]["flag"] == "--dataset-wide"
    assert set(doc["goals"]["wide"]) == {"rf_first"}
    assert "Trained on the `wide` dataset" in (out / "table.md").read_text()


def test_sign_and_pooled_goals_on_constructed_scores():
    tilts = {"low": 2.5, "high": 6.25}
    rows = {t: {p: dict(_scores(0.5, 1.0, 2.0, 1.0), mean_real=0.5) for p in ("2", "3")}
            for t in tilts}
    pooled = {p: {"nmse": 0.8, "nmse_zero": 1.2} for p in ("2", "3")}
    # the higher tilt's mean prediction must be larger: give it one
    for p in ("2", "3"):
        rows["high"][p]["mean_pred"] = 2.0
    g = goal_checks(rows, tilts, pooled=pooled)
    assert g["passed"] is True and g["n_checks"] == 2 * 2 * 3 + 2 + 2 * 2
    rows["low"]["3"]["mean_pred"] = -0.1  # the wrong sign on one (trial, primitive)
    g = goal_checks(rows, tilts, pooled={p: {"nmse": 1.5, "nmse_zero": 1.2}
                                             for p in ("2", "3")})
    bad = {(c["goal"], c["trial"], c["prim"]) for c in g["checks"] if c["passed"] is False}
    assert ("sign_right", "low", 3) in bad
    assert {("pooled_below_zero_predictor", "pooled", 2), ("pooled_below_one", "pooled", 3)} \
        <= bad


def test_goal_checks_logic_on_constructed_scores():
    tilts = {"low": 2.5, "high": 6.25}
    good = {"low": {"2": _scores(0.5, 1.0, 2.0, 1.0), "3": _scores(0.9, 3.0, 4.0, 2.0)},
            "high": {"2": _scores(0.2, 5.0, 9.0, 3.0), "3": _scores(0.99, 1.0, 1.5, 2.5)}}
    g = goal_checks(good, tilts)
    assert g["passed"] is True and g["n_failed"] == 0 and g["n_checks"] == 10
    rises = [c for c in g["checks"] if c["goal"] == "mean_pred_rises_with_tilt"]
    assert [c["trials"] for c in rises] == [["low", "high"], ["low", "high"]]
    assert rises[0]["values"] == [1.0, 3.0]

    def failed(scores, tilts=tilts):
        res = goal_checks(scores, tilts)
        assert res["passed"] is False and res["n_failed"] == len(
            [c for c in res["checks"] if c["passed"] is False])
        return {(c["goal"], c.get("trial"), c["prim"]) for c in res["checks"]
                if c["passed"] is False}

    bad = json.loads(json.dumps(good))
    bad["high"]["3"]["nmse"] = 1.0  # the bound is strict: the real mean's NMSE fails
    assert failed(bad) == {("nmse_below", "high", 3)}
    bad = json.loads(json.dumps(good))
    bad["low"]["2"]["mse"] = 2.0  # no better than predicting zero
    assert failed(bad) == {("mse_below_zero_predictor", "low", 2)}
    bad = json.loads(json.dumps(good))
    bad["high"]["2"]["mean_pred"] = 1.0  # equal means do not rise
    assert failed(bad) == {("mean_pred_rises_with_tilt", None, 2)}
    # The ordering follows the tilts, not the order of the trials in the mapping.
    assert failed(good, {"low": 6.25, "high": 2.5}) == {
        ("mean_pred_rises_with_tilt", None, 2), ("mean_pred_rises_with_tilt", None, 3)}
    # A negative tilt orders below a positive one (signed means).
    neg = {"neg": {"2": _scores(0.5, 1.0, 2.0, -2.0), "3": _scores(0.5, 1.0, 2.0, -1.0)},
           "pos": {"2": _scores(0.5, 1.0, 2.0, 0.5), "3": _scores(0.5, 1.0, 2.0, 0.1)}}
    assert goal_checks(neg, {"neg": -5.0, "pos": 2.5})["passed"] is True
    bad = json.loads(json.dumps(good))
    bad["low"]["2"]["nmse"] = float("nan")  # a NaN fails, it does not pass silently
    assert failed(bad) == {("nmse_below", "low", 2)}
    # One trial (or equal tilts): the ordering cannot be evaluated, so no verdict.
    one = goal_checks({"low": good["low"]}, tilts)
    assert one["passed"] is None and one["n_not_evaluated"] == 2 and one["n_failed"] == 0
    same = goal_checks(good, {"low": 2.5, "high": 2.5})
    assert same["passed"] is None and same["n_not_evaluated"] == 2
    with pytest.raises(ValueError, match="no tilt"):
        goal_checks(good, {"low": 2.5})
    with pytest.raises(ValueError, match="must hold"):
        goal_checks({"low": {"2": good["low"]["2"]}}, tilts)


def test_scores_match_hand_computation():
    pred = np.array([1.0, 2.0, 3.0, 4.0])
    target = np.array([2.0, 2.0, 4.0, 4.0])
    s = scores(pred, target)
    assert s["nmse"] == pytest.approx(np.mean((pred - target) ** 2) / 1.0)
    assert s["nmse_zero"] == pytest.approx(np.mean(target ** 2) / 1.0)
    assert s["mse"] == pytest.approx(0.5) and s["mse_zero"] == pytest.approx(10.0)
    assert s["ratio"] == pytest.approx(2.5 / 3.0) and s["sign_agrees"]
    assert scores(-pred, target)["sign_agrees"] is False
    with pytest.raises(ValueError, match="1-D"):
        scores(pred, target[:3])
    st = trace_stats(np.arange(4.0), 4.0, np.array([0.0, -3.0, 2.0, 1.0]))
    assert st == {"mean": 0.0, "peak": -3.0, "peak_phase": 0.25}


def test_shipped_trials_and_copies_get_their_tilts(tmp_path):
    copy = tmp_path / "copy_of_hand208.npz"
    shutil.copyfile(HAND208_TRIAL_PATH, copy)
    specs = resolve_trials([DEFAULT_TRIAL_PATH, copy], None)
    assert [s.tilt_deg for s in specs] == [DEFAULT_TRIAL_ROLL_DEG, HAND208_ROLL_DEG]
    assert [s.shipped for s in specs] == [DEFAULT_TRIAL_PATH.name, HAND208_TRIAL_PATH.name]
    assert [s.label for s in specs] == [DEFAULT_TRIAL_PATH.stem, "copy_of_hand208"]
    # The default of --trial is both shipped trials.
    args = _checked_args(["--out", str(tmp_path / "o")])
    assert [s.path for s in args.trials] == [DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH]


def _other_trial(tmp_path):
    """A real trial file that is no shipped one (same arrays, other bytes)."""
    with np.load(DEFAULT_TRIAL_PATH, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    path = tmp_path / "other_trial.npz"
    np.savez(path, **arrays)
    return path


def test_a_non_shipped_trial_needs_its_tilt(tmp_path, capsys):
    other = _other_trial(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["sim-to-real", "--out", str(tmp_path / "o"), "--trial", str(other),
              "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--trial" in err and "other_trial.npz" in err and "--trial-tilt" in err
    assert "not a shipped trial" in err and "+6.25 deg" in err
    # With its tilt it is accepted, beside a shipped trial whose tilt must then agree.
    specs = resolve_trials([other, HAND208_TRIAL_PATH], [4.0, HAND208_ROLL_DEG])
    assert [(s.tilt_deg, s.tilt_source) for s in specs] == [(4.0, "--trial-tilt"),
                                                            (HAND208_ROLL_DEG, "shipped")]


@pytest.mark.parametrize(("extra", "message"), [
    (["--trial-tilt", "2.5"], "--trial-tilt got 1 value(s) for 2 --trial file(s)"),
    (["--trial", str(DEFAULT_TRIAL_PATH), "--trial-tilt", "3"], "contradicts the shipped"),
    (["--trial", str(DEFAULT_TRIAL_PATH), "--trial-tilt", "25"], "within +-20"),
    (["--trial", str(DEFAULT_TRIAL_PATH), str(DEFAULT_TRIAL_PATH)], "same trial twice"),
    (["--trial", "no_such_trial.npz"], "no such file"),
    (["--dataset", "a.h5", "--dataset-randomized", "a.h5"], "same file as --dataset"),
])
def test_bad_trial_and_dataset_flags_are_clear_errors(tmp_path, capsys, extra, message):
    with pytest.raises(SystemExit) as exc:
        main(["sim-to-real", "--out", str(tmp_path / "o"), *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_replay_with_the_real_target_reproduces_the_human():
    prim = load_real_trial().primitive(2)
    ct = real_coupling_target(prim)
    r = replay(ct, ct.roll)
    # Only the roll column is replayed; the human's small pitch/yaw corrections (left
    # out) move the roll by a few 1e-4 deg through the coupling of rotations.
    assert r["rms_diff_deg"] < 1e-2
    zero = replay(ct, np.zeros_like(ct.roll))
    assert abs(zero["final_replay_deg"]) < 1e-6  # zero coupling follows the nominal plan
    assert abs(zero["final_human_deg"]) > 0.5


def test_missing_dataset_is_a_clear_error(tmp_path, capsys):
    rc = main(["sim-to-real", "--out", str(tmp_path / "o"), "--dataset",
               str(tmp_path / "none.h5"), "--no-collect", "--no-progress"])
    assert rc == 2
    assert "error:" in capsys.readouterr().err


def test_missing_randomized_dataset_is_a_clear_error(tmp_path, capsys):
    data = write_synthetic_dataset(tmp_path / "dataset.h5", demos_per_setting=2,
                                   durations_s=(1.0, 1.5, 1.5))
    rc = main(["sim-to-real", "--out", str(tmp_path / "o"), "--dataset", str(data),
               "--dataset-randomized", str(tmp_path / "none.h5"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--dataset-randomized" in err and "none.h5" in err and "--randomize-sessions" in err


def test_without_the_default_randomised_dataset_no_collect_reports_the_default_only(
        tmp_path, capsys, monkeypatch):
    """The default randomised dataset is optional under --no-collect: a note, not an error
    (a PATH given with --dataset-randomized must exist; the test above)."""
    data = write_synthetic_dataset(tmp_path / "dataset.h5", demos_per_setting=2,
                                   durations_s=(1.0, 1.5, 1.5))
    monkeypatch.setattr(s2r_datasets, "DEFAULT_RANDOMIZED", tmp_path / "none" / "dataset.h5")
    monkeypatch.setattr(s2r_datasets, "DEFAULT_WIDE", tmp_path / "none_wide" / "dataset.h5")
    rc = main(["sim-to-real", "--out", str(tmp_path / "o"), "--dataset", str(data),
               "--no-collect", "--quick", "--families", "pmnn_100", "--no-figures",
               "--no-progress"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "skipping the session-randomised dataset" in err and "skipping the wide" in err
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert list(doc["datasets"]) == ["default"]


def test_the_help_states_the_librarys_defaults_and_run_fills_them(tmp_path):
    """The command module imports no library to parse; its help texts must agree with it."""
    from asm_envs.cli import sim_to_real as cli
    from asm_envs.datasets.real_pairs import FINGER_MAPS
    from feedback_models.registry import family_ids

    assert cli.HELP_DEFAULT_DATASET == str(s2r_datasets.DEFAULT_DATASET)
    assert cli.HELP_DEFAULT_RANDOMIZED == str(s2r_datasets.DEFAULT_RANDOMIZED)
    assert cli.HELP_DEFAULT_WIDE == str(s2r_datasets.DEFAULT_WIDE)
    assert cli.HELP_WIDE_SETTINGS == " ".join(f"{t:g}" for t in s2r_datasets.WIDE_SETTINGS_DEG)
    assert cli.HELP_FAMILIES == ", ".join(family_ids())
    assert cli.HELP_FINGER_MAPS == ", ".join(FINGER_MAPS)
    args = _checked_args(["--out", str(tmp_path / "o")])
    assert args.dataset == s2r_datasets.DEFAULT_DATASET
    assert args.families == list(family_ids())
    assert args.finger_maps == list(FINGER_MAPS)
    assert cli.needed_extras(args) == ("models", "viz")
    assert cli.needed_extras(_checked_args(["--out", "o", "--no-figures"])) == ("models",)


@pytest.mark.parametrize(("extra", "message"), [
    (["--families", "pmnn_100", "no_such_family"],
     "argument --families: invalid choice: 'no_such_family'"),
    (["--finger-maps", "rf_last"], "argument --finger-maps: invalid choice: 'rf_last'"),
    (["--seed", "-1"], "--seed=-1 must be >= 0"),
])
def test_bad_choices_are_usage_errors(tmp_path, capsys, extra, message):
    with pytest.raises(SystemExit) as exc:
        main(["sim-to-real", "--out", str(tmp_path / "o"), *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
