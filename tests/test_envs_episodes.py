"""Whole episodes: nominal == the skill's plan, oracle beats nominal, variants, episodic env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.demos import run_episode
from asm_envs.envs import NominalPolicy, OraclePolicy, make_policy
from asm_envs.sim import ScrapingSim

MAIN = "asm_envs/TiltBoardScraping-v2"
#: How far the env's execution of the nominal plan may differ from the plan run directly
#: [m]: 3x the 6.5e-6 m measured under the other-machine switches (docs/cross_machine.md).
POSE_AGREEMENT_M = 2e-5
ALL_KEYS = {"roll_misalignment_deg", "paint_removed", "flat_contact", "tilt_deg", "pitch_deg",
            "primitive", "is_success", "reward_paint", "reward_flat_contact",
            "reward_misalignment", "reward_action", "sim_unstable", "action_clipped",
            "action_clipped_total", "time"}


def run(env, policy, roll, seed=0):
    obs, info = env.reset(seed=seed, options={"roll_deg": roll})
    infos, ret, n = [info], 0.0, 0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        ret += r
        n += 1
        infos.append(info)
        assert ALL_KEYS <= set(info)
        assert np.isclose(r, sum(info[k] for k in ("reward_paint", "reward_flat_contact",
                                                   "reward_misalignment", "reward_action")))
        if term or trunc:
            break
    assert term and not trunc and not info["sim_unstable"]
    in3 = [abs(i["roll_misalignment_deg"]) for i in infos[1:] if i["primitive"] == 3]
    mis3 = float(np.mean(in3)) if in3 else float("nan")
    return dict(ret=ret, n=n, paint=info["paint_removed"], mis3=mis3, info=info, infos=infos,
                obs=obs)


@pytest.fixture(scope="module")
def env():
    e = gym.make(MAIN)
    yield e
    e.close()


@pytest.fixture(scope="module")
def at10(env):
    return {name: run(env, make_policy(name, env), 10.0) for name in ("nominal", "oracle")}


def test_oracle_beats_nominal_at_10_deg(at10):
    nom, orc = at10["nominal"], at10["oracle"]
    assert nom["mis3"] > 8.0 and orc["mis3"] < 0.5
    assert orc["paint"] > nom["paint"] + 0.2
    assert orc["ret"] > nom["ret"] + 10.0
    # the oracle is a real upper reference: it meets the task's success criterion
    assert orc["info"]["is_success"] and not nom["info"]["is_success"]


def test_episode_runs_the_whole_skill(env, at10):
    skill = env.unwrapped.skill
    out = at10["nominal"]
    assert out["n"] * 3 == skill.primitive_starts()[3]
    prims = [i["primitive"] for i in out["infos"][1:]]
    assert prims == sorted(prims) and set(prims) == {1, 2, 3}
    assert prims.index(2) * 3 == skill.primitive_starts()[1]
    # terminal observation: primitive 3 at t = tau_3 (p ~ 5e-5, u ~ 0)
    assert out["obs"][38] < 1e-3 and out["obs"][39] > -1e-2
    np.testing.assert_array_equal(out["obs"][40:], [0, 0, 1])
    assert not out["info"]["is_success"]  # 10 deg uncorrected


def test_nominal_policy_executes_exactly_the_skill_plan(env):
    """Zero coupling == run_episode of SkillMemory.plan() with the same sim seed.

    The env steps the skill online (:class:`~asm_envs.skills.SkillStepper`) and the plan is
    a batch rollout, so the desired poses agree to float rounding, and the contact physics
    carries that 1e-14 apart to about 1e-7 m over an episode (measured: 3.6e-14 in the
    desired pose, 4e-7 m in the pose). The calibrated electrodes resolve tenths of a mN m
    of torsion, so the tactile traces agree to about a count on average, the poses to a
    micrometre.
    """
    u = env.unwrapped
    seeds = []
    orig = u.sim.reset

    def spy(**kw):
        seeds.append(kw["seed"])
        return orig(**kw)

    u.sim.reset = spy
    try:
        obs, _ = env.reset(seed=21, options={"roll_deg": 4.0})
        pol = NominalPolicy(env)
        tac = [u.sim.tactile.copy()]
        poses = [u.sim.pose]
        while True:
            obs, *_, term, trunc, _ = env.step(pol(obs))
            tac.append(u.sim.tactile.copy())
            poses.append(u.sim.pose)
            if term or trunc:
                break
    finally:
        u.sim.reset = orig
    demo = run_episode(ScrapingSim(), u.skill.plan(), roll_deg=4.0, seed=seeds[0])
    every = u.sim.tactile_every
    # Two computations of one plan (the env's online stepper, the precomputed plan) agree
    # to the last bits, which contact then amplifies: by < 1e-6 m on one CPU, by 6.5e-6 m
    # under OpenBLAS's Prescott kernels (docs/cross_machine.md: a corrected demo drifts by
    # 6.2e-6 m across machines). A real mismatch (a step off, a wrong primitive) is mm.
    np.testing.assert_allclose(np.array(poses), demo.pose[::every][:len(poses)],
                               atol=POSE_AGREEMENT_M)
    ref = demo.tactile[:len(tac)]
    diff = np.abs(np.array(tac, dtype=np.int64) - ref)
    span = np.median(ref.max(axis=0) - ref.min(axis=0))  # a typical channel's swing
    assert diff.mean() < 2.0, diff.mean()
    assert np.percentile(diff, 99) < 0.5 * span, (np.percentile(diff, 99), span)


def test_oracle_generalises_to_negative_tilts(env):
    orc = run(env, OraclePolicy(env), -6.0, seed=2)
    nom = run(env, NominalPolicy(env), -6.0, seed=2)
    assert orc["mis3"] < 0.5 < 4.0 < nom["mis3"]


def test_success_flag_at_zero_tilt(env):
    out = run(env, NominalPolicy(env), 0.0, seed=1)
    info = out["info"]
    assert info["paint_removed"] >= 0.9 and out["mis3"] <= 1.0
    assert info["is_success"]
    assert not any(i["is_success"] for i in out["infos"][:-1])  # only at the end


def test_single_primitive_variants():
    e2 = gym.make("asm_envs/TiltBoardScrapingPrim2-v2")
    skill = e2.unwrapped.skill
    obs, info = e2.reset(seed=0, options={"roll_deg": 10.0})
    np.testing.assert_array_equal(obs[40:], [0, 1, 0])
    assert obs[38] == 1.0 and info["primitive"] == 2
    out = run(e2, OraclePolicy(e2), 10.0)
    assert out["n"] * 3 == skill.primitives[1].n_steps
    assert out["info"]["is_success"] and abs(out["info"]["roll_misalignment_deg"]) < 1.0
    np.testing.assert_array_equal(out["obs"][40:], [0, 1, 0])  # ends at primitive 2, t = tau
    for lead_in, lo, hi in (("nominal", 8.0, 12.0), ("oracle", -1.0, 1.0)):
        e3 = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", lead_in=lead_in)
        obs, info = e3.reset(seed=0, options={"roll_deg": 10.0})
        assert info["primitive"] == 3 and lo < info["roll_misalignment_deg"] < hi
        np.testing.assert_array_equal(obs[40:], [0, 0, 1])
    out = run(e3, OraclePolicy(e3), 10.0)  # after the oracle lead-in
    assert out["n"] * 3 == skill.primitives[2].n_steps and out["mis3"] < 0.5
    # a fresh oracle continues the lead-in's correction without a transient
    assert max(abs(i["roll_misalignment_deg"]) for i in out["infos"]) < 0.5


def test_episodic_env():
    e = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2")
    e.reset(seed=0, options={"roll_deg": 10.0})
    _, r0, term, trunc, info0 = e.step(np.zeros(50, np.float32))
    assert term and not trunc
    assert info0["episode_length"] * 3 == e.unwrapped.inner.skill.primitive_starts()[3]
    assert np.isclose(r0, info0["episode_return"])
    # constant weights = constant coupling: 0.455 * 60 rad / 156.25 = 10 deg of roll
    e.reset(seed=0, options={"roll_deg": 10.0})
    _, r1, _, _, info1 = e.step(np.full(50, 0.455, np.float32))
    assert r1 > r0 + 10.0 and info1["paint_removed"] > info0["paint_removed"] + 0.2
    # the blend of the weights is what the inner env receives, as a float32 action
    acts = e.unwrapped.coupling_actions(np.full(50, 0.455))
    assert acts[2].dtype == np.float32
    np.testing.assert_allclose(acts[2], np.float32(0.455), rtol=1e-7)
    pm = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2", phase_velocity_modulated=True)
    acts = pm.unwrapped.coupling_actions(np.ones(50))
    assert acts[2][0, 0] == 0.0 and np.abs(acts[2]).max() <= 1.0 + 1e-12
