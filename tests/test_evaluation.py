"""asm_envs.evaluation: any policy kind, in process or in spawned workers, same numbers."""

from __future__ import annotations

import functools
import itertools
import math
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.evaluation import (
    TIMING_FIELDS,
    TRACE_ELECTRODE,
    EpisodeRecord,
    PredictPolicy,
    as_policy,
    builtin,
    evaluate,
    format_summary,
    rollout_policy,
    summarize,
)

ENV_ID = "asm_envs/TiltBoardScraping-v2"


# ---------------------------------------------------------------- module-level factories
# (module level, so spawned workers can import them)
def const_factory(env, value: float = 0.0):
    """A plain callable policy(obs, info) with a constant action."""
    action = np.full(env.action_space.shape, value, dtype=np.float32)
    return lambda obs, info: action.copy()  # the policy itself need not be picklable


def gain_factory(env, gain: float):
    """A plain callable that reads the tactile observation, so seeds matter."""
    def policy(obs, info):
        return np.clip([gain * float(obs[TRACE_ELECTRODE])], -1.0, 1.0).astype(np.float32)
    return policy


def tiny_ppo(env, value: float):
    """A real, tiny Stable-Baselines3 ``PPO("MlpPolicy")`` whose deterministic action is
    ``value`` everywhere: the action head's weights are zeroed and its bias set, so the
    episode is known while ``predict`` runs SB3's own code (preprocessing, the policy
    network, the clip to the action space)."""
    import torch
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, device="cpu", seed=0,
                policy_kwargs={"net_arch": [8]})
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.fill_(value)
    return model


class PredictSpy:
    """Records every call of a model's ``predict`` and what it returned, then forwards it.

    Installed on the model itself (``model.predict`` is replaced by a wrapper with the same
    signature, so :class:`PredictPolicy` sees SB3's ``state`` and ``episode_start``).
    """

    def __init__(self, model) -> None:
        self.calls: list[dict] = []
        predict = model.predict

        @functools.wraps(predict)
        def spy(observation, state=None, episode_start=None, deterministic=False):
            out = predict(observation, state=state, episode_start=episode_start,
                          deterministic=deterministic)
            self.calls.append({"state": state, "episode_start": episode_start,
                               "deterministic": deterministic, "returned_state": out[1]})
            return out

        model.predict = spy


class PlainPredict:
    """A predict object without state arguments."""

    def predict(self, observation, deterministic=False):
        assert deterministic
        return np.zeros(1, dtype=np.float32), None


def sb3_factory(env, value: float = 0.1):
    return tiny_ppo(env, value)


def failing_factory(env):
    raise RuntimeError("no such checkpoint")


def numbers(r: EpisodeRecord) -> dict:
    """A record's scalars without the timings and the policy name."""
    d = r.scalars()
    for k in (*TIMING_FIELDS, "policy"):
        d.pop(k)
    return d


def assert_same(a: EpisodeRecord, b: EpisodeRecord, *, traces: bool = False) -> None:
    assert numbers(a) == numbers(b)
    if traces:
        for k in ("trace_t", "trace_coupling", "trace_ds", "trace_primitive"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


# ---------------------------------------------------------------- tests
def test_every_policy_kind_evaluates():
    pytest.importorskip("stable_baselines3")  # the rl extra
    records = evaluate(
        {"nominal": builtin("nominal"), "zero": const_factory,
         "const": functools.partial(const_factory, value=0.1), "sb3": sb3_factory,
         "oracle": builtin("oracle")},
        [10.0], [0], progress=False)
    by = {r.policy: r for r in records}
    assert list(by) == ["nominal", "zero", "const", "sb3", "oracle"]
    # The same actions give the same episode, whatever the policy's kind.
    assert_same(by["nominal"], by["zero"])
    assert_same(by["const"], by["sb3"])
    assert abs(by["nominal"].misalignment_p3_mean_deg - 10.0) < 0.5
    assert by["oracle"].misalignment_p3_mean_deg < 0.2 and by["oracle"].success
    assert by["oracle"].misalignment_p3_max_deg >= by["oracle"].misalignment_p3_mean_deg
    for r in records:
        assert r.steps > 100 and r.wall_time_s > 0 and r.latency_median_us > 0
        assert math.isfinite(r.episode_return) and 0 <= r.paint_removed <= 1
        assert r.trace_t is None  # traces only on request


def test_rollout_policy_adapts_predict_and_reports_steps():
    pytest.importorskip("stable_baselines3")  # the rl extra
    env = gym.make(ENV_ID)
    try:
        model = tiny_ppo(env, 0.0)
        spy = PredictSpy(model)
        seen = []
        rec = rollout_policy(env, model, tilt_deg=5.0, seed=3, name="rl", keep_traces=True,
                             on_step=lambda k, done: seen.append((k, done)))
        assert len(spy.calls) == rec.steps  # one predict per step
        starts = [bool(c["episode_start"][0]) for c in spy.calls]
        assert starts == [True] + [False] * (rec.steps - 1)
        assert all(c["deterministic"] for c in spy.calls)
        # the state predict returned is handed back on the next step (None for an MLP)
        assert spy.calls[0]["state"] is None
        assert all(c["state"] is prev["returned_state"]
                   for prev, c in itertools.pairwise(spy.calls))
        assert seen[0] == (0, False) and seen[-1] == (rec.steps, True)
        assert len(seen) == rec.steps + 1
        assert rec.policy == "rl" and rec.tilt_deg == 5.0 and rec.seed == 3
        assert len(rec.trace_t) == rec.steps and set(np.unique(rec.trace_primitive)) == {1, 2, 3}
        assert np.all(rec.trace_coupling == 0.0)
        again = rollout_policy(env, PlainPredict(), tilt_deg=5.0, seed=3)
        assert_same(rec, again)
    finally:
        env.close()


def test_workers_1_and_2_give_the_same_records_in_submission_order():
    factories = {"gain": functools.partial(gain_factory, gain=0.02), "oracle": builtin("oracle")}
    tilts, seeds = [2.5, 10.0], [0, 1]
    one = evaluate(factories, tilts, seeds, workers=1, progress=False, keep_traces=True)
    two = evaluate(factories, tilts, seeds, workers=2, progress=False, keep_traces=True)
    order = [(r.policy, r.tilt_deg, r.seed) for r in two]
    assert order == list(itertools.product(factories, tilts, seeds))
    assert [(r.policy, r.tilt_deg, r.seed) for r in one] == order
    for a, b in zip(one, two, strict=True):
        assert_same(a, b, traces=True)
    # The tactile-reading policy depends on the seed (noise), so this compares something.
    assert numbers(one[0]) != numbers(one[1])
    # An episode's numbers depend on its seed only, not on the episodes run before it.
    (alone,) = evaluate({"gain": factories["gain"]}, [2.5], [1], progress=False)
    assert_same(alone, one[1])


def test_unpicklable_factory_with_workers_is_a_clear_error():
    with pytest.raises(TypeError, match="cannot be pickled.*workers=1"):
        evaluate({"bad": lambda env: const_factory(env)}, [5.0], [0], workers=2,
                 progress=False)
    # In process, any callable will do.
    (r,) = evaluate({"ok": lambda env: const_factory(env)}, [5.0], [0], progress=False)
    assert r.policy == "ok"


@pytest.mark.parametrize("workers", [1, 2])
def test_episode_errors_name_the_episode(workers):
    with pytest.raises(RuntimeError, match="no such checkpoint") as info:
        evaluate({"broken": failing_factory}, [5.0], [0, 1], workers=workers, progress=False)
    if sys.version_info >= (3, 11):
        assert any("policy='broken'" in n for n in info.value.__notes__)


def test_builtin_factories_and_bad_names():
    with pytest.raises(ValueError, match=r"'nominall' is not a built-in.*'nominal', 'oracle'"):
        builtin("nominall")
    f = builtin("oracle", kp=0.5)
    assert pickle.loads(pickle.dumps(f)) == f
    env = gym.make(ENV_ID)
    try:
        assert f(env).kp == 0.5
    finally:
        env.close()


def test_as_policy_and_bad_arguments():
    fn = const_factory  # any callable is a policy as is
    assert as_policy(fn) is fn
    assert isinstance(as_policy(PlainPredict()), PredictPolicy)
    with pytest.raises(TypeError, match="not supported"):
        as_policy(42)
    with pytest.raises(ValueError, match="workers"):
        evaluate({"nominal": builtin("nominal")}, [5.0], [0], workers=0)
    with pytest.raises(ValueError, match="factories"):
        evaluate({}, [5.0], [0])
    with pytest.raises(TypeError, match="not callable"):
        evaluate({"x": 3}, [5.0], [0])
    with pytest.raises(ValueError, match="tilts"):
        evaluate({"nominal": builtin("nominal")}, [math.nan], [0])


def _record(policy, tilt, seed, mis, paint, success, ret=1.0):
    return EpisodeRecord(policy=policy, tilt_deg=tilt, seed=seed, misalignment_p3_mean_deg=mis,
                         misalignment_p3_max_deg=mis + 1, flat_contact=0.5, paint_removed=paint,
                         success=success, unstable=False, tool_lost=False,
                         episode_return=ret, steps=10,
                         wall_time_s=0.1, latency_median_us=float(seed + 1))


def test_summarize_and_format_summary():
    recs = [_record("a", 5.0, 0, 1.0, 0.9, True, 2.0), _record("a", 5.0, 1, 3.0, 0.7, False),
            _record("a", 2.5, 0, 0.5, 1.0, True), _record("b", 5.0, 0, 4.0, 0.1, False)]
    s = summarize(recs)
    assert list(s) == ["a", "b"] and list(s["a"]) == ["5", "2.5"]
    row = s["a"]["5"]
    assert row["misalignment_p3_mean_deg"] == 2.0 and row["misalignment_p3_mean_deg_std"] == 1.0
    assert row["misalignment_p3_mean_deg_median"] == 2.0
    assert row["misalignment_p3_max_deg"] == 4.0  # max over episodes
    assert row["paint_removed"] == pytest.approx(0.8)
    assert row["success_rate"] == 0.5 and row["episodes"] == 2 and row["unstable"] == 0
    assert row["return"] == 1.5 and row["return_std"] == 0.5 and row["steps"] == 10
    assert row["latency_median_us"] == 1.5
    table = format_summary(s)
    lines = table.splitlines()
    assert lines[2].startswith("| a | 2.5 |")  # tilts sorted numerically
    assert "| a | 5 | 2.00 | 4.00 | 0.50 | 0.800 | 50% |" in table
    wide = format_summary(s, extended=True)
    assert "| return |" in wide and "| 1.00 | 1.50 | 1.5 |" in wide


def test_trace_electrode_is_the_data_cards():
    from asm_envs.datasets.datacard import DEFAULT_ELECTRODE

    assert TRACE_ELECTRODE == DEFAULT_ELECTRODE


def test_import_does_not_pull_in_torch():
    code = ("import sys, asm_envs.evaluation; "
            "bad = [m for m in ('torch', 'feedback_models') if m in sys.modules]; "
            "assert not bad, bad")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_an_episode_that_loses_the_tool_is_recorded_and_counted():
    """The env truncates an episode whose tool slipped past ``tool_lost_mm``; the record
    and the summary say so (a 0.05 mm threshold: every episode slips about 0.6 mm)."""
    env = gym.make("asm_envs/TiltBoardScraping-v2", tool_lost_mm=0.05)
    rec = rollout_policy(env, builtin("nominal")(env), tilt_deg=5.0, seed=0, name="nominal")
    env.close()
    assert rec.tool_lost and not rec.unstable and not rec.success
    assert rec.steps < 985  # truncated before the end of the skill
    row = summarize([rec])["nominal"]["5"]
    assert row["tool_lost"] == 1 and row["unstable"] == 0
