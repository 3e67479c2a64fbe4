"""baselines.retrain_loop: the authors' counts, the config, the retraining, the per-iteration log.

The loop runs in the real env on a synthetic demo set and a small random PMNN (the
numbers mean nothing; the bookkeeping is what is checked).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from asm_envs.errors import ConfigError  # noqa: E402
from baselines.retrain_loop import (  # noqa: E402
    AUTHORS,
    LOOP_PRESETS,
    SMOKE,
    VALIDATED_100,
    LoopConfig,
    new_setting_repeat,
    retrain_pmnn,
)


# ------------------------------------------------------------------ the config
def test_the_authors_preset_runs_65_rollouts_per_iteration_as_in_their_code():
    """rl_tactile_fb.py: 8 closed-loop, 3 open-loop, 38 PI2 samples, 8 improved and 8
    retrained rollouts per iteration; primitive 2 then 3, 5 iterations each; the
    retraining starts from the initial PMNN; the cost is the squared roll error and the
    covariance is adapted (damping 2, no projection, KL bound 1)."""
    counts = AUTHORS.iteration_rollouts(reused=False)
    assert counts == {"closed_loop": 8, "open_loop": 3, "samples": 38, "improved": 8,
                      "retrained": 8}
    assert sum(counts.values()) == AUTHORS.rollouts_per_iteration == 65
    # with the closed loop taken from the last retrained rollouts (the authors' code)
    assert sum(AUTHORS.iteration_rollouts(reused=True).values()) == 57
    assert AUTHORS.stages == ((2,), (3,)) and AUTHORS.iterations == 5
    assert AUTHORS.schedule() == [(0, i) for i in range(5)] + [(1, i) for i in range(5)]
    assert (AUTHORS.retrain_from, AUTHORS.cost, AUTHORS.adapt_covariance,
            AUTHORS.cov_damping, AUTHORS.projection, AUTHORS.kl_bound) == \
        ("initial", "squared_roll_error", True, 2.0, False, 1.0)
    assert LoopConfig() == AUTHORS == LOOP_PRESETS["authors"]


def test_the_row_and_the_smoke_preset_read_the_config():
    from baselines.config import get_preset, load_hyperparams, merge

    hp = load_hyperparams("pi2_retrain")
    cfg = LoopConfig.from_knobs(hp["method"])
    # the row runs the authors' loop with the measured distillation fix: 24 improved
    # rollouts instead of 8
    assert cfg == dataclasses.replace(AUTHORS, improved_rollouts=24)
    assert cfg.rollouts_per_iteration == 81 and cfg.stages == AUTHORS.stages
    smoke = get_preset("smoke")
    small = LoopConfig.from_knobs(merge(hp, smoke.overrides["pi2_retrain"])["method"])
    assert small.rollouts_per_iteration == SMOKE.rollouts_per_iteration == 6
    assert smoke.budgets["pi2_retrain"] >= small.rollouts_per_iteration  # one iteration
    # a standard run affords one iteration of the validated loop, which improves the
    # primitive the benchmark scores (3) together with primitive 2
    standard = get_preset("standard")
    one = LoopConfig.from_knobs(merge(hp, standard.overrides["pi2_retrain"])["method"])
    assert one == VALIDATED_100 and one.stages == ((2, 3),)
    assert one.rollouts_per_iteration == 6 + 8 * 8 + 24 == 94
    assert one.rollouts_per_iteration <= standard.budgets["pi2_retrain"] \
        < 2 * one.rollouts_per_iteration


def test_the_standard_loop_is_the_candidate_the_validation_record_chose():
    """The adopted loop is what the committed selection record's chosen candidate trained
    with on the validation tilts (and that record never ran a test tilt)."""
    import json
    from pathlib import Path

    from baselines.config import effective_hyperparams, get_preset

    rec = json.loads((Path(__file__).resolve().parents[1] / "docs" / "records" /
                      "rl_selection" / "pi2_retrain" / "selection.json").read_text())
    assert rec["preset"] == "validation" and rec["tilts_deg"] == [11.0, -4.0]
    chosen = LoopConfig.from_knobs(rec["chosen_hyperparams"]["method"])
    standard = effective_hyperparams("pi2_retrain",
                                     get_preset("standard").overrides["pi2_retrain"])
    assert LoopConfig.from_knobs(standard["method"]) == chosen == VALIDATED_100
    assert {k: v for k, v in standard.items() if k != "method"} == \
        {k: v for k, v in rec["chosen_hyperparams"].items() if k != "method"}


def test_knobs_override_the_preset_and_bad_ones_are_clear_errors():
    cfg = LoopConfig.from_knobs({"preset": "smoke", "new_share": 0.5, "stages": [[3]]})
    assert (cfg.samples, cfg.new_share, cfg.stages) == (2, 0.5, ((3,),))
    for knobs, msg in (({"preset": "huge"}, "preset='huge' is not supported"),
                       ({"sample": 3}, "has unknown keys"),
                       ({"samples": 1}, "samples=1 is out of range"),
                       ({"stages": [[1]]}, "stages=.* is out of range"),
                       ({"cost": "abs"}, "cost='abs' is not supported"),
                       ({"new_share": 1.0}, "new_share=1.0 is out of range"),
                       ({"early_stop_on": "demo"}, "early_stop_on='demo' is not supported"),
                       ({"reuse_closed_loop": 1}, "reuse_closed_loop=1 is out of range")):
        with pytest.raises(ConfigError, match=msg):
            LoopConfig.from_knobs(knobs)


def test_new_setting_repeat_reaches_the_share_by_hand():
    # 900 demo rows, 100 new rows: a 50 % share needs each new row 9 times (900 vs 900)
    assert new_setting_repeat(900, 100, 0.5) == 9
    assert new_setting_repeat(900, 100, 0.25) == 3  # 300 of 1200
    assert new_setting_repeat(900, 100, None) == 1
    assert new_setting_repeat(10, 100, 0.1) == 1  # already above the share: once


def test_retraining_weights_the_new_rows_and_stops_on_them():
    from feedback_models.data import SupervisedSet
    from feedback_models.pmnn import PMNN
    from feedback_models.training import TrainingConfig

    rng = np.random.default_rng(0)

    def rows(n, gain):
        ds, p, u = rng.normal(0, 30, (n, 38)), rng.uniform(0, 1, n), -rng.uniform(0, 2, n)
        return SupervisedSet(ds, p, u, (gain * ds[:, :3].sum(1) * 0.02 * u)[:, None])

    demos, new = rows(600, 1.0), rows(100, -1.0)
    base = PMNN(hidden=(8,), training=TrainingConfig(max_steps=30, eval_every=10), seed=0)
    base.fit(demos, demos)
    w0 = base.get_weights()
    cfg = LoopConfig(new_share=0.5, early_stop_on="new", retrain_steps=40, retrain_evals=4)
    model, info = retrain_pmnn(base, demos, [new], cfg, np.random.default_rng(1), seed=3)
    assert info["demo_rows"] == 510 and info["new_rows"] == 85  # 15 % held out of each
    assert info["repeat"] == 6 and info["new_share"] == pytest.approx(510 / 1020)
    assert info["val_rows"] == 15  # the new setting's held-out rows only
    for k, v in base.get_weights().items():  # the base is left as it was
        np.testing.assert_array_equal(v, w0[k])
    assert any(not np.array_equal(v, w0[k]) for k, v in model.get_weights().items())
    mixed = LoopConfig(retrain_steps=40, retrain_evals=4)
    _, info = retrain_pmnn(base, demos, [new], mixed, np.random.default_rng(1), seed=3)
    assert (info["repeat"], info["val_rows"]) == (1, 90 + 15)


# ------------------------------------------------------------------ the loop
def _run(tmp_path, demos_and_pmnn, monkeypatch, knobs, episodes):
    """Run the loop, recording the weights of every PMNN a retraining starts from."""
    import baselines.retrain_loop as loop
    from baselines.registry import get_method
    from baselines.runner import make_context

    starts = []
    real = loop.warm_start_copy

    def spy(base, **kw):
        starts.append(base.get_weights())
        return real(base, **kw)

    monkeypatch.setattr(loop, "warm_start_copy", spy)
    dataset, bundle = demos_and_pmnn
    ctx = make_context("pi2_retrain", 0, tmp_path, override={"method": knobs},
                       episodes=episodes, tilt_deg=12.0, curve_seeds=[0], progress=False,
                       resume=False, pmnn_bundle=bundle, dataset=dataset)
    return get_method("pi2_retrain").train(ctx), starts


def _weights(bundle, prim):
    from baselines.pmnn import load_pmnns

    return load_pmnns(bundle)[prim].get_weights()


def _same(a, b):
    return all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_each_retraining_starts_from_the_initial_pmnn(tmp_path, demos_and_pmnn, monkeypatch):
    """Two iterations on primitive 2 (smoke counts): both retrainings start from the
    demo PMNN's parameters, not from the first iteration's retrained ones; with
    ``retrain_from="current"`` the second one starts from the first one's result."""
    _, bundle = demos_and_pmnn
    init = _weights(bundle, 2)
    out, starts = _run(tmp_path / "initial", demos_and_pmnn, monkeypatch,
                       {"preset": "smoke", "iterations": 2}, episodes=12)
    first = _weights(tmp_path / "initial" / "iter1" / "bundle", 2)
    assert not _same(first, init)  # the first retraining changed the weights
    assert len(starts) == 2 and all(_same(s, init) for s in starts)
    # primitive 3 was not in the stage: its PMNN is the initial one in every bundle
    assert _same(_weights(out.factory.path, 3), _weights(bundle, 3))

    _, starts = _run(tmp_path / "current", demos_and_pmnn, monkeypatch,
                     {"preset": "smoke", "iterations": 2, "retrain_from": "current"},
                     episodes=12)
    assert _same(starts[0], init)
    assert _same(starts[1], _weights(tmp_path / "current" / "iter1" / "bundle", 2))


@pytest.mark.slow
def test_each_iteration_logs_the_improved_open_loop_beside_the_retrained_closed_loop(
        tmp_path, demos_and_pmnn, monkeypatch):
    """Primitive 2 then 3, one iteration each: the history has one record per iteration
    with every group's rollouts, the episodes add up, the PI2 samples of the primitive-2
    stage stop after primitive 2, and a curve point follows every iteration."""
    knobs = {"preset": "smoke", "stages": [[2], [3]], "open_loop_rollouts": 0,
             "retrained_rollouts": 2}
    out, _ = _run(tmp_path, demos_and_pmnn, monkeypatch, knobs, episodes=100)
    per_iter = 1 + 0 + 2 + 1 + 2
    hist = out.extra["history"]
    assert [h["prims"] for h in hist] == [[2], [3]] and out.extra["iterations"] == 2
    assert [h["episodes"] for h in hist] == [per_iter, 2 * per_iter] and \
        out.episodes == 2 * per_iter
    for h in hist:
        assert {g: h[g]["n"] for g in ("closed_loop", "open_loop", "samples", "improved",
                                       "retrained")} == \
            {"closed_loop": 1, "open_loop": 0, "samples": 2, "improved": 1, "retrained": 2}
        for g in ("improved", "retrained"):  # side by side, per rollout and on average
            m = h[g]["mis_deg"]["2"]
            assert len(m) == h[g]["n"] and h[g]["mean_mis_deg"]["2"] == pytest.approx(
                np.mean(m))
        assert h["improved"]["mean_mis_deg"]["3"] is not None
        assert str(h["prims"][0]) in h["retrain"]
    # the primitive-2 samples ended with primitive 2; the primitive-3 ones ran to the end
    assert hist[0]["samples"]["mean_mis_deg"]["3"] is None
    assert hist[1]["samples"]["mean_mis_deg"]["3"] is not None
    assert out.steps < 2 * per_iter * 985
    assert [c["episodes"] for c in out.curve] == [0, per_iter, 2 * per_iter]
    assert hist[-1]["eval_mis_p3_deg"] == pytest.approx(
        out.curve[-1]["records"][0]["misalignment_p3_mean_deg"])


@pytest.mark.slow
def test_the_budget_stops_the_schedule_after_whole_iterations(tmp_path, demos_and_pmnn,
                                                              monkeypatch):
    out, _ = _run(tmp_path, demos_and_pmnn, monkeypatch,
                  {"preset": "smoke", "iterations": 3}, episodes=13)
    assert out.extra["iterations"] == 2 and out.episodes == 12  # a third would make 18
    assert out.extra["planned_iterations"] == 3


def test_best_samples_takes_the_lowest_summed_costs_earliest_first_on_a_tie():
    from baselines.retrain_loop import best_samples

    pool = [{"cost": np.array(c), "k": k} for k, c in
            enumerate(([3.0, 1.0], [1.0], [2.0, 2.0], [0.25, 0.5], [1.0]))]
    assert [p["k"] for p in best_samples(pool, 3)] == [3, 1, 4]
    assert best_samples(pool, 0) == [] and len(best_samples(pool, 9)) == 5


@pytest.mark.slow
def test_reused_samples_are_the_best_of_the_stage_and_carry_over(tmp_path, demos_and_pmnn,
                                                                  monkeypatch):
    """Two updates of 2 samples with ``reuse_samples=2``: the second update weighs its 2
    new samples and the 2 best of the first (4 in all), the pool carried on holds the 2
    lowest-cost samples of the 4 drawn, as the stage weights they ran with; without
    reuse every update weighs its own 2 only."""
    import baselines.retrain_loop as loop

    seen = []
    real = loop.pi2_time_update_cov

    def spy(theta, cov, eps, *a, **kw):
        seen.append(np.array(eps))
        return real(theta, cov, eps, *a, **kw)

    monkeypatch.setattr(loop, "pi2_time_update_cov", spy)
    knobs = {"preset": "smoke", "stages": [[3]], "updates": 2, "reuse_samples": 2}
    out, _ = _run(tmp_path / "reuse", demos_and_pmnn, monkeypatch, knobs, episodes=8)
    assert [e.shape[0] for e in seen] == [2, 4]
    state = loop.load_checkpoint(tmp_path / "reuse" / "checkpoint.npz")
    costs = out.extra["history"][0]["samples"]["cost"]
    assert len(costs) == 4
    pool_costs = sorted(float(np.sum(p["cost"])) for p in state["pool"])
    assert pool_costs == pytest.approx(sorted(costs)[:2])
    assert all(np.shape(p["params"]) == (25,) for p in state["pool"])
    # the reused rows of the second update are the pool's weights about its mean
    first_two = seen[1][2:]
    assert first_two.shape == (2, 25) and np.all(np.isfinite(first_two))

    seen.clear()
    _run(tmp_path / "plain", demos_and_pmnn, monkeypatch,
         {**knobs, "reuse_samples": 0}, episodes=8)
    assert [e.shape[0] for e in seen] == [2, 2]
