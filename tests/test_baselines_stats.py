"""baselines.stats: rliable's own statistics on synthetic unit results, the targets."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rliable")
pytest.importorskip("stable_baselines3")

from rliable import library as rly  # noqa: E402
from rliable import metrics  # noqa: E402

from baselines.stats import TAUS, aggregate, format_table, interval  # noqa: E402

ENV = "asm_envs/TiltBoardScraping-v2"
TRAINED, UNSEEN = [2.5, 5.0], [12.0]


def _rec(tilt: float, seed: int, mis: float) -> dict:
    return {"tilt_deg": tilt, "seed": seed, "misalignment_p3_mean_deg": mis,
            "success": mis < 2.0}


def _docs(rng: np.random.Generator) -> tuple[list[dict], dict]:
    """Nominal refs, a PMNN reference run and a scratch method, 4 seeds; the true scores."""
    tilts = [*TRAINED, *UNSEEN]
    nominal = {(t, 1000 * s): 4.0 + t for t in tilts for s in range(4)}
    docs: list[dict] = [{"kind": "nominal", "env_id": ENV, "wall_time_s": 1.0,
                         "records": [_rec(t, s, m) for (t, s), m in nominal.items()]}]
    truth: dict = {"pmnn": np.zeros((4, 3)), "ppo": np.zeros((4, 3))}
    for name, lo, hi in (("pmnn", 0.5, 0.9), ("ppo", -0.5, 0.4)):
        for k in range(4):
            recs = []
            for j, t in enumerate(tilts):
                sc = rng.uniform(lo, hi)
                truth[name][k, j] = sc
                recs.append(_rec(t, 1000 * k, (1.0 - sc) * nominal[(t, 1000 * k)]))
            curve = [] if name == "pmnn" else [
                {"episodes": e, "steps": 985 * e,
                 "records": [_rec(12.0, 1000 * k, (1.0 - v) * nominal[(12.0, 1000 * k)])]}
                for e, v in ((2, -0.9), (4, -0.2))]
            docs.append({"kind": "run", "method": name, "seed": k, "tilt_deg": None,
                         "env_id": ENV, "episodes": 0 if name == "pmnn" else 4,
                         "steps": 0, "curve": curve, "records": recs, "wall_time_s": 2.0})
    return docs, truth


def test_aggregate_reports_rliables_iqm_ci_profile_and_improvement():
    docs, truth = _docs(np.random.default_rng(0))
    stats = aggregate(docs, trained=TRAINED, unseen=UNSEEN, reps=300)
    for name in ("pmnn", "ppo"):
        tr = stats["methods"][name]["trained"]
        np.testing.assert_allclose(tr["scores"], truth[name][:, :2], rtol=1e-12)
        assert tr["iqm"] == pytest.approx(metrics.aggregate_iqm(truth[name][:, :2]))
        p, lo, hi = interval((truth[name][:, :2],), metrics.aggregate_iqm, 300)
        assert (tr["ci_low"], tr["ci_high"]) == (lo, hi) and lo <= tr["iqm"] <= hi
        prof = stats["performance_profile"][name]
        np.testing.assert_allclose(prof["fraction"], rly.score_distributions(truth[name], TAUS))
        assert all(a <= b for a, b in zip(prof["ci_low"], prof["ci_high"], strict=True))
    poi = stats["probability_of_improvement"]["ppo"]
    assert poi["p"] == pytest.approx(metrics.probability_of_improvement(truth["ppo"],
                                                                        truth["pmnn"]))
    assert poi["p"] == 0.0  # every ppo score is below every pmnn score here
    # the curve never reaches the PMNN's score at (12 deg, same seed)
    assert stats["methods"]["ppo"]["episodes_to_match_pmnn"]["reached"] == 0
    assert stats["bootstrap"].startswith("rliable.library.get_interval_estimates")
    # seeded: the same numbers twice
    assert aggregate(docs, trained=TRAINED, unseen=UNSEEN, reps=300) == stats
    table = format_table(stats, budgets={"ppo": {"episodes": 4}})
    assert "> budget (4)" in table and "| pmnn |" in table


def test_finetune_targets_report_final_and_best_cuts_and_the_worst_point():
    docs, _ = _docs(np.random.default_rng(1))
    ref = {r["seed"]: r["misalignment_p3_mean_deg"] for r in docs[0]["records"]
           if r["tilt_deg"] == 12.0}
    for k, (mid, end) in enumerate(((1.2, 0.9), (0.5, 0.8))):
        start = 2.0
        pts = [(0, start), (50, mid * start), (100, end * start), (150, 0.1)]
        docs.append({"kind": "run", "method": "ppo_pmnn", "seed": k, "tilt_deg": 12.0,
                     "env_id": ENV, "episodes": 150, "steps": 0, "wall_time_s": 1.0,
                     "records": [_rec(12.0, 1000 * k, end * start)],
                     "curve": [{"episodes": e, "steps": 985 * e,
                                "records": [_rec(12.0, 1000 * k, m)]} for e, m in pts]})
    assert ref  # the nominal run covers 12 deg
    t = aggregate(docs, trained=TRAINED, unseen=UNSEEN, reps=50)["targets"]["ppo_pmnn"]["12"]
    runs = t["runs"]
    # the point at 150 episodes is past the 100-episode budget: it counts for neither cut
    assert [r["final_episodes"] for r in runs] == [100, 100]
    assert [r["final_cut"] for r in runs] == pytest.approx([0.1, 0.2])
    assert [r["cut"] for r in runs] == pytest.approx([0.1, 0.5])
    assert t["final_cut_of_mean"] == pytest.approx(1 - (1.8 + 1.6) / 4.0)
    assert t["max_worst_vs_start"] == pytest.approx(0.2)  # seed 0 went 20 % worse at 50
    # but both seeds end better than they started: seed 0, the worse end, by 10 %
    assert t["max_final_vs_start"] == pytest.approx(-0.1)
    assert t["meets_no_worse_target"] and not t["meets_cut_target"]  # a 15 % cut


def test_interval_is_reproducible_and_leaves_the_global_rng_alone():
    x = np.random.default_rng(3).uniform(size=(5, 3))
    np.random.seed(123)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = interval((x,), metrics.aggregate_iqm, 200, seed=0)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    np.random.seed(7)  # noqa: NPY002  (another global stream: same answer)
    assert interval((x,), metrics.aggregate_iqm, 200, seed=0) == a
    assert interval((x,), metrics.aggregate_iqm, 200, seed=1) != a


# ------------------------------------------------- seeds x episodes (issue 22, item 2)
def _run_doc(method: str, seed: int, mis: dict, curve: list | None = None,
             tilt: float | None = None) -> dict:
    """A unit result with episodes ``mis[(tilt, env_seed)]`` [deg]."""
    return {"kind": "run", "method": method, "seed": seed, "tilt_deg": tilt, "env_id": ENV,
            "episodes": 0, "steps": 0, "wall_time_s": 1.0, "curve": curve or [],
            "records": [_rec(t, e, m) for (t, e), m in mis.items()]}


def test_the_matrices_have_a_row_per_seed_and_episode():
    from baselines.stats import episode_matrix

    nominal = {(ENV, t, e): 4.0 for t in (5.0, 12.0) for e in (0, 1, 1000, 1001)}
    runs = [_run_doc("ppo", 1, {(5.0, 1000): 1.0, (12.0, 1000): 2.0, (5.0, 1001): 3.0,
                                (12.0, 1001): 4.0}),
            _run_doc("ppo", 0, {(5.0, 0): 0.0, (12.0, 0): 1.0, (5.0, 1): 2.0, (12.0, 1): 2.0})]
    mis = episode_matrix(runs, nominal, [5.0, 12.0], value="misalignment")
    # rows (seed 0, env 0), (0, 1), (1, 1000), (1, 1001); columns 5 and 12 deg
    np.testing.assert_array_equal(mis, [[0, 1], [2, 2], [1, 2], [3, 4]])
    np.testing.assert_allclose(episode_matrix(runs, nominal, [5.0, 12.0]), 1.0 - mis / 4.0)
    assert episode_matrix(runs, nominal, [7.5]) is None
    with pytest.raises(ValueError, match="value='paint' is not supported"):
        episode_matrix(runs, nominal, [5.0], value="paint")


def test_iqm_and_its_interval_match_hand_computed_cases():
    from baselines.stats import iqm_interval

    # the IQM of 1..8 is the mean of the middle half, (3 + 4 + 5 + 6) / 4
    p, lo, hi = iqm_interval(np.arange(1.0, 9.0), reps=500)
    assert p == 4.5 and lo < 4.5 < hi
    # two episodes, 1 and 3 deg: the IQM of two values is their mean, and the bootstrap
    # draws (1, 1), (1, 3), (3, 3) with probabilities 1/4, 1/2, 1/4, so with 2000
    # replications the 2.5 % and 97.5 % percentiles are 1 and 3
    assert iqm_interval(np.array([1.0, 3.0]), reps=2000) == (2.0, 1.0, 3.0)
    assert iqm_interval(np.full(6, 2.5), reps=200) == (2.5, 2.5, 2.5)  # no spread
    assert iqm_interval(np.array([7.0]), reps=200) == (7.0, 7.0, 7.0)  # one episode
    # rliable's own aggregate on the same matrix (rows x tasks)
    x = np.random.default_rng(2).uniform(size=(12, 2))
    assert iqm_interval(x, 300) == interval((x,), metrics.aggregate_iqm, 300)


def test_per_tilt_misalignment_and_curve_bands_pool_seeds_and_episodes():
    """Two training seeds x 4 env seeds at 12 deg: the per-tilt IQM and every curve
    point pool the 8 episodes; a fine-tuner's curve start on the PMNN's env seeds is
    the PMNN's own evaluation."""
    from baselines.stats import curve_bands

    seeds = {k: [1000 * k + j for j in range(4)] for k in (0, 1)}
    start = {k: {(12.0, e): 2.0 + 0.1 * j + 0.5 * k for j, e in enumerate(seeds[k])}
             for k in (0, 1)}
    docs: list[dict] = [{"kind": "nominal", "env_id": ENV, "wall_time_s": 1.0,
                         "records": [_rec(12.0, e, 5.0) for k in (0, 1) for e in seeds[k]]}]
    for k in (0, 1):
        docs.append(_run_doc("pmnn", k, start[k]))
        curve = [{"episodes": n, "steps": 985 * n,
                  "records": [_rec(12.0, e, m * f) for (_, e), m in start[k].items()]}
                 for n, f in ((0, 1.0), (65, 0.5))]
        docs.append(_run_doc("pi2_retrain", k, {key: 0.5 * m for key, m in start[k].items()},
                             curve, tilt=12.0))
    stats = aggregate(docs, trained=TRAINED, unseen=UNSEEN, reps=300, curve_reps=300)
    all_start = [m for k in (0, 1) for m in start[k].values()]
    ref = stats["methods"]["pmnn"]["per_tilt"]["12"]
    assert ref["n"] == 8 and ref["iqm_deg"] == pytest.approx(metrics.aggregate_iqm(
        np.array(all_start)))
    assert ref["mean_deg"] == pytest.approx(np.mean(all_start))
    (band,) = stats["methods"]["pi2_retrain"]["learning_curves"]
    assert band["tilt_deg"] == 12.0 and band["runs"] == 2
    p0, p1 = band["points"]
    assert (p0["episodes"], p1["episodes"], p0["n"]) == (0, 65, 8)
    assert (p0["iqm_deg"], p0["ci_low_deg"], p0["ci_high_deg"]) == \
        (ref["iqm_deg"], ref["ci_low_deg"], ref["ci_high_deg"])
    assert p1["iqm_deg"] == pytest.approx(0.5 * p0["iqm_deg"])
    assert p0["ci_low_deg"] < p0["iqm_deg"] < p0["ci_high_deg"]
    assert curve_bands([docs[2]], reps=100)[0]["points"][0]["n"] == 4  # one seed
    # a fine-tuner's runs at another tilt count in that tilt's band only
    other = [{"episodes": n, "steps": 985 * n, "records": [_rec(-5.0, 7, 3.0)]}
             for n in (0, 65)]
    bands = curve_bands([docs[2], docs[4], _run_doc("pi2_retrain", 2, {}, other, tilt=-5.0)],
                        reps=100)
    assert [(b["tilt_deg"], b["runs"]) for b in bands] == [(-5.0, 1), (12.0, 2)]
    table = format_table(stats)
    assert "| pmnn | 12 |" in table and "seeds x episodes" in table


def test_the_learning_curve_figure_is_written(tmp_path):
    from baselines.stats import plot_curves

    docs, _ = _docs(np.random.default_rng(5))
    stats = aggregate(docs, trained=TRAINED, unseen=UNSEEN, reps=50)
    out = plot_curves(stats, tmp_path / "curves.png")
    assert out.stat().st_size > 0
    assert plot_curves({"methods": {}}, tmp_path / "empty.png").stat().st_size > 0
