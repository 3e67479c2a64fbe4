"""``asm-envs bench env`` end to end on a tiny budget: schema and invariants.

No assertion on speed (the machine is shared); only what holds on any machine: every
rate is finite and positive, the ratios are the quotients of the rates they name, and the
three timed replays (env, simulator facade, raw ``mujoco.mj_step``) do the same physics,
counted in calls rather than seconds: a wall-clock comparison of single episodes fails
on a load spike.
"""

from __future__ import annotations

import argparse
import json
import math

import gymnasium as gym
import mujoco
import pytest

from asm_envs.cli.main import main
from asm_envs.studies import env_speed


def test_tiny_run_writes_consistent_results(tmp_path, capsys):
    rc = main([
        "bench", "env", "--out", str(tmp_path), "--episodes", "1", "--block-steps", "50",
        "--pusher-blocks", "1", "--vec-steps", "5", "--resets", "1",
        "--episodic-episodes", "1", "--policy-episodes", "1", "--rl-steps", "0"])
    assert rc == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    for key in ("env_steps_per_s", "overhead_ratio", "sim_only_overhead_ratio",
                "pusher_v5_steps_per_s", "async_vec2_steps_per_s", "async_vec_scaling",
                "episodic_episodes_per_s"):
        assert math.isfinite(doc[key]) and doc[key] > 0, key
    vec = doc["async_vec_steps_per_s"]
    assert math.isclose(doc["async_vec_scaling"], vec["2"] / vec["1"])
    p3 = doc["prim3_resets"]
    assert math.isclose(p3["reset_speedup"], p3["reset_s_full"] / p3["reset_s_fast"])
    assert p3["episode_steps_per_s_with_resets"] > 0
    assert doc["rl_probe"] is None
    assert doc["policies"]["oracle"]["success_rate"] == 1.0
    out = capsys.readouterr().out
    assert "Prim3 reset" in out and "Episodic-v2 episodes/s" in out


def test_the_three_replays_do_the_same_physics(monkeypatch):
    """The overhead ratios divide times of equal work: counted, per replay of one episode.

    The env replay makes ``substeps`` simulator steps per env step, the facade replay the
    same simulator steps, and the raw replay the same number of ``mj_step`` calls of
    ``n_substeps`` each, so the env's time holds all the facade's work and more.
    """
    block = 50
    env, sim_env = gym.make(env_speed.ENV_ID), gym.make(env_speed.ENV_ID)
    try:
        actions, snaps, ctrl_blocks, calls, sim_seed = env_speed.record_episode(
            env, 0, 5.0, block)
        env_sim, facade = env.unwrapped.sim, sim_env.unwrapped.sim
        counts = {"env": 0, "facade": 0, "raw": 0}
        raw_substeps = set()

        def counting(sim, key):
            step = sim.step

            def spy(pose, **kwargs):
                counts[key] += 1
                step(pose, **kwargs)
            return spy

        monkeypatch.setattr(env_sim, "step", counting(env_sim, "env"))
        monkeypatch.setattr(facade, "step", counting(facade, "facade"))
        mj_step = mujoco.mj_step

        def raw_spy(m, d, nstep=1):
            if d is not env_sim.data and d is not facade.data:  # the scratch MjData
                counts["raw"] += 1
                raw_substeps.add(nstep)
            mj_step(m, d, nstep)

        monkeypatch.setattr(mujoco, "mj_step", raw_spy)
        env_s, sim_s, raw_s = env_speed.time_interleaved(env, sim_env, 0, 5.0, sim_seed,
                                                         actions, snaps, ctrl_blocks, calls,
                                                         block)
    finally:
        env.close()
        sim_env.close()
    substeps = env.unwrapped.substeps
    timed_env_steps = len(snaps) * block
    assert len(env_s) == len(sim_s) == len(raw_s) == len(snaps) >= 1
    assert counts == {k: timed_env_steps * substeps for k in counts}
    assert raw_substeps == {env_sim.n_substeps}


def test_rejects_bad_budgets():
    for flag in ("--resets", "--episodic-episodes"):
        with pytest.raises(SystemExit) as exc:
            main(["bench", "env", "--out", "x", flag, "0"])
        assert exc.value.code == 2, flag
    with pytest.raises(SystemExit) as exc:
        main(["bench", "env", "--out", "x", "--rl-steps", "-1"])
    assert exc.value.code == 2


def test_the_rl_extra_is_needed_only_for_the_rl_probe():
    from asm_envs.cli import bench_env

    def extras(*argv):
        parser = argparse.ArgumentParser()
        bench_env.add_arguments(parser)
        return tuple(bench_env.needed_extras(parser.parse_args(["--out", "x", *argv])))

    assert extras() == ("rl",)  # --rl-steps 2048 by default
    assert extras("--rl-steps", "5", "--sac-steps", "0") == ("rl",)
    assert extras("--rl-steps", "0") == ()


def test_without_sb3_the_rl_probe_stops_before_any_work(tmp_path, monkeypatch, capsys):
    import importlib.util

    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "stable_baselines3"
                        else find_spec(name, *a))
    rc = main(["bench", "env", "--out", str(tmp_path / "out"), "--rl-steps", "1"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "rl extra" in err and 'pip install "asm-envs[rl]"' in err
    assert not (tmp_path / "out").exists()
