"""baselines run directories: checkpoints and run records load without unpickling, and a
run interrupted after a checkpoint resumes to the uninterrupted result (issue 22, item 6).

Each method kind is stopped right after one of its checkpoints (in-process, by a
``save_checkpoint`` that raises once it has written) and resumed from the file alone:
per tilt (CMA-ES, PI-BB) and fine-tuning (PI2 + retraining) bit for bit against an
uninterrupted run, from scratch (SB3 SAC) continuing its counts, curve and replay buffer.
``asm-envs rl train`` is also killed with SIGKILL and resumed.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("cma")

from conftest import zero_action_episode_steps  # noqa: E402

from asm_envs.cli import main  # noqa: E402
from asm_envs.errors import ConfigError, DataError  # noqa: E402
from baselines.common import load_checkpoint, save_checkpoint  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TRAIN_RL = [sys.executable, "-m", "asm_envs", "rl", "train"]
MARKER = "unpickled.txt"


class _Evil:
    """Creates a marker file when unpickled (nothing of ours may ever do that)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


class _Killed(BaseException):
    """Stands in for a kill right after a checkpoint was written (not an ``Exception``,
    so no handler of the code under test can swallow it)."""


def _stop_after(monkeypatch, module, saves: int):
    """Make ``module.save_checkpoint`` raise :class:`_Killed` after its ``saves``-th write."""
    real = module.save_checkpoint
    count = {"n": 0}

    def save(path, state):
        real(path, state)
        count["n"] += 1
        if count["n"] == saves:
            raise _Killed

    monkeypatch.setattr(module, "save_checkpoint", save)
    return lambda: monkeypatch.setattr(module, "save_checkpoint", real)


def _context(method: str, out: Path, *, episodes: int, override: dict | None = None,
             resume: bool = True, **kwargs):
    from baselines.runner import make_context

    return make_context(method, 0, out, override=override, episodes=episodes,
                        curve_seeds=[0], progress=False, resume=resume, **kwargs)


def _without_wall(doc: dict) -> dict:
    """``doc`` without its timing fields (wall times, latencies)."""
    from asm_envs.evaluation import TIMING_FIELDS

    return {k: v for k, v in doc.items() if "wall" not in k and k not in TIMING_FIELDS}


# ---------------------------------------------------------------- the checkpoint file
def test_a_checkpoint_round_trips_arrays_generators_and_json(tmp_path):
    rng = np.random.default_rng(7)
    rng.standard_normal(3)
    state = {"episodes": 3, "best": (math.inf, np.arange(4.0)), "rng": rng, "none": None,
             "nested": [{"a": np.float64(0.1), "b": np.ones((2, 2), np.float32)}],
             "text": "x", "flag": True}
    path = tmp_path / "checkpoint.npz"
    save_checkpoint(path, state)
    back = load_checkpoint(path)
    assert back["episodes"] == 3 and back["text"] == "x" and back["flag"] is True
    assert back["none"] is None and back["best"][0] == math.inf
    np.testing.assert_array_equal(back["best"][1], np.arange(4.0))
    assert back["nested"][0]["a"] == 0.1
    assert back["nested"][0]["b"].dtype == np.float32
    # the generator continues exactly where the saved one was
    np.testing.assert_array_equal(back["rng"].standard_normal(5), rng.standard_normal(5))
    assert load_checkpoint(tmp_path / "none.npz") is None


def test_what_cannot_be_stored_without_a_pickle_is_refused_at_save(tmp_path):
    path = tmp_path / "checkpoint.npz"
    with pytest.raises(ConfigError, match=r"state\.es=.*cannot be checkpointed"):
        save_checkpoint(path, {"es": object()})
    with pytest.raises(ConfigError, match="cannot be checkpointed"):
        save_checkpoint(path, {"__array__": 1})
    assert not path.exists()


def test_a_pickle_checkpoint_is_refused_and_never_unpickled(tmp_path):
    marker = tmp_path / MARKER
    path = tmp_path / "checkpoint.npz"
    path.write_bytes(pickle.dumps({"episodes": 1, "x": _Evil(marker)}))
    with pytest.raises(DataError, match=r"checkpoint\.npz: is not a readable zip archive.*"
                                        r"is a pickle, which is never loaded"):
        load_checkpoint(path)
    # a pickle inside the npz (an object array) is refused too
    np.savez(path.with_suffix(".tmp.npz"), x=np.array([_Evil(marker)], dtype=object))
    path.with_suffix(".tmp.npz").replace(path)
    with pytest.raises(DataError, match=r"checkpoint\.npz: x: .*holds Python objects"):
        load_checkpoint(path)
    # an older version's checkpoint.pkl is named, not silently ignored
    path.unlink()
    (tmp_path / "checkpoint.pkl").write_bytes(pickle.dumps(_Evil(marker)))
    with pytest.raises(DataError, match=r"checkpoint\.pkl: is a pickle checkpoint of an "
                                        r"older version; it is never loaded"):
        load_checkpoint(path)
    assert not marker.exists(), "a checkpoint loader ran code from a pickle"


def test_a_damaged_checkpoint_is_refused(tmp_path):
    path = tmp_path / "checkpoint.npz"
    save_checkpoint(path, {"w": np.zeros(3)})
    import zipfile

    with zipfile.ZipFile(path) as zf:
        entries = {i.filename: zf.read(i) for i in zf.infolist()}
    raw = bytearray(entries["a0.npy"])
    raw[-1] ^= 0x01  # one flipped bit of the array's data
    entries["a0.npy"] = bytes(raw)
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    with pytest.raises(DataError, match=r"a0: checksum mismatch"):
        load_checkpoint(path)


def _fingerprint(obj) -> str:
    """A canonical text of a loaded state (arrays by dtype, shape and values)."""
    if isinstance(obj, np.ndarray):
        return f"{obj.dtype.str}{obj.shape}{obj.tolist()}"
    if isinstance(obj, np.random.Generator):
        return repr(obj.bit_generator.state)
    if isinstance(obj, dict):
        return "{" + ",".join(f"{k}:{_fingerprint(v)}" for k, v in sorted(obj.items())) + "}"
    if isinstance(obj, list):
        return "[" + ",".join(_fingerprint(v) for v in obj) + "]"
    return repr(obj)


def test_damaged_checkpoints_load_exactly_or_are_refused(tmp_path):
    """Seeded byte flips and truncations: the original state or an AsmEnvsError."""
    from asm_envs.errors import AsmEnvsError

    good = tmp_path / "good.npz"
    save_checkpoint(good, {"w": np.linspace(0, 1, 50), "rng": np.random.default_rng(1),
                           "curve": [{"episodes": 2, "x": 0.5}], "best": [1.5, np.ones(3)]})
    reference = _fingerprint(load_checkpoint(good))
    data = good.read_bytes()
    rng = np.random.default_rng(20260522)
    blobs = [data[:int(f * len(data))] for f in (0.0, 0.1, 0.5, 0.9, 0.999)]
    for pos in rng.integers(0, len(data), 60):
        b = bytearray(data)
        b[int(pos)] ^= int(rng.integers(1, 256))
        blobs.append(bytes(b))
    outcomes = {"loaded": 0, "refused": 0}
    for i, blob in enumerate(blobs):
        p = tmp_path / f"case{i:02d}.npz"
        p.write_bytes(blob)
        try:
            assert _fingerprint(load_checkpoint(p)) == reference, p.name
            outcomes["loaded"] += 1
        except AsmEnvsError:
            outcomes["refused"] += 1
    assert outcomes["refused"] > 0 and sum(outcomes.values()) == len(blobs)


def test_train_rl_refuses_a_pickle_checkpoint_with_a_message(tmp_path, capsys):
    marker = tmp_path / MARKER
    out = tmp_path / "run"
    out.mkdir()
    (out / "checkpoint.npz").write_bytes(pickle.dumps(_Evil(marker)))
    rc = main(["rl", "train", "--method", "cmaes", "--tilt", "12", "--out", str(out),
               "--episodes", "2", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1 and "error: " in err and "is a pickle, which is never loaded" in err
    # an older version's run record (its policy in output.pkl) is refused by --eval-only
    (out / "run.json").write_text(json.dumps({"method": "cmaes", "seed": 0}))
    (out / "output.pkl").write_bytes(pickle.dumps(_Evil(marker)))
    rc = main(["rl", "train", "--method", "cmaes", "--tilt", "12", "--out", str(out),
               "--eval-only", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 1 and "output.pkl is never loaded" in err
    assert not marker.exists()


def test_run_records_round_trip_every_factory_kind(tmp_path):
    from baselines.common import SB3Factory, TrainOutput
    from baselines.episodic import KernelWeightsFactory
    from baselines.residual_sac import ResidualFactory
    from baselines.runner import load_run, save_run
    from feedback_models.closed_loop import BundleFactory

    for factory in (SB3Factory("m.zip", "sac"), ResidualFactory("m.zip", "b", 0.2),
                    KernelWeightsFactory((0.1, -0.25)), BundleFactory("b")):
        out = TrainOutput(factory=factory, env_id="e", episodes=2, steps=3,
                          curve=[{"episodes": 1}], extra={"h": [1.5]})
        save_run(tmp_path / "run.json", out, method="m", seed=1)
        doc, back = load_run(tmp_path / "run.json")
        assert back == out and doc["method"] == "m"
    doc = json.loads((tmp_path / "run.json").read_text())
    doc["factory"] = {"kind": "pickle", "data": "..."}
    (tmp_path / "run.json").write_text(json.dumps(doc))
    with pytest.raises(DataError, match=r"factory\.kind: is not a factory kind"):
        load_run(tmp_path / "run.json")


# ------------------------------------------------------------ kill and resume, per kind
@pytest.mark.parametrize(("method", "override"), [
    ("cmaes", {"method": {"popsize": 2}}),
    ("pi2", {"method": {"samples": 2}}),
])
def test_per_tilt_search_resumes_bit_for_bit(tmp_path, monkeypatch, method, override):
    import baselines.episodic as episodic
    from baselines.registry import get_method

    kw = {"episodes": 6, "override": override, "tilt_deg": 12.0, "curve_points": 3}
    train = get_method(method).train
    full = train(_context(method, tmp_path / "full", **kw))

    restore = _stop_after(monkeypatch, episodic, saves=1)
    with pytest.raises(_Killed):
        train(_context(method, tmp_path / "cut", **kw))
    restore()
    saved = load_checkpoint(tmp_path / "cut" / "checkpoint.npz")
    assert saved["episodes"] == 2
    real_cost, calls = episodic._rollout_cost, []
    monkeypatch.setattr(episodic, "_rollout_cost",
                        lambda *a: calls.append(1) or real_cost(*a))
    resumed = train(_context(method, tmp_path / "cut", **kw))
    assert len(calls) == 6 - 2  # it went on from the checkpoint, not from the start
    assert resumed.factory == full.factory  # the weights, bit for bit
    assert (resumed.episodes, resumed.steps) == (full.episodes, full.steps)
    assert resumed.curve == full.curve and len(full.curve) == 3
    assert _without_wall(resumed.extra) == _without_wall(full.extra)
    np.testing.assert_array_equal(np.load(tmp_path / "cut" / "weights.npy"),
                                  np.load(tmp_path / "full" / "weights.npy"))


def _bundle_actions(bundle: str) -> np.ndarray:
    """The bundle's actions along one closed-loop episode at 12 deg (every 5th step)."""
    import gymnasium as gym

    from feedback_models.policy import CouplingPolicy

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    pol = CouplingPolicy.load(bundle, env)
    obs, info = env.reset(seed=3, options={"roll_deg": 12.0})
    out, done, k = [], False, 0
    while not done:
        a = pol(obs, info)
        if k % 5 == 0:
            out.append(a)
        obs, _, term, trunc, info = env.step(a)
        done, k = term or trunc, k + 1
    env.close()
    return np.stack(out)


@pytest.mark.slow
def test_pi2_retraining_loop_resumes_bit_for_bit(tmp_path, monkeypatch, demos_and_pmnn):
    """Stopped after its first iteration, the loop resumes from the checkpoint alone: the
    PI2 covariance, the reused closed-loop rollouts and the accumulated improved rollouts
    the second iteration needs are all in the file."""
    import baselines.retrain_loop as loop
    from baselines.registry import get_method

    dataset, bundle = demos_and_pmnn
    # smoke counts (1 + 1 + 2 + 1 + 1), 2 iterations on primitive 2; the second one reuses
    # the first one's retrained rollout as its closed loop (0 new episodes for it)
    knobs = {"preset": "smoke", "iterations": 2, "reuse_closed_loop": True,
             "accumulate": True}
    kw = {"episodes": 20, "tilt_deg": 12.0, "pmnn_bundle": bundle, "dataset": dataset,
          "override": {"method": knobs}}
    train = get_method("pi2_retrain").train
    full = train(_context("pi2_retrain", tmp_path / "full", **kw))
    restore = _stop_after(monkeypatch, loop, saves=1)
    with pytest.raises(_Killed):
        train(_context("pi2_retrain", tmp_path / "cut", **kw))
    restore()
    state = load_checkpoint(tmp_path / "cut" / "checkpoint.npz")
    assert state["iteration"] == 1 and len(state["carry"]) == 1
    assert state["cov"].shape == (25, 25)
    resumed = train(_context("pi2_retrain", tmp_path / "cut", **kw))
    assert (resumed.episodes, resumed.steps) == (full.episodes, full.steps)
    assert full.episodes == 6 + 5
    assert [h["closed_loop"]["reused"] for h in full.extra["history"]] == [False, True]
    assert [h["retrain_rollouts"] for h in full.extra["history"]] == [1, 2]
    assert resumed.curve == full.curve and len(full.curve) == 3
    assert _without_wall(resumed.extra) == _without_wall(full.extra)
    np.testing.assert_array_equal(_bundle_actions(resumed.factory.path),
                                  _bundle_actions(full.factory.path))


@pytest.mark.slow
def test_sb3_run_resumes_counts_curve_and_replay_buffer(tmp_path, monkeypatch):
    """SB3 (here SAC from scratch) resumes from SB3's own model and replay-buffer files
    and our progress file: the budget is finished, not restarted, and the curve point
    evaluated before the interruption is kept."""
    import baselines.sb3_run as sb3_run
    from baselines.common import load_sb3
    from baselines.registry import get_method

    ep = zero_action_episode_steps("asm_envs/TiltBoardScraping-v2")
    kw = {"episodes": 6, "curve_points": 2, "curve_tilts": (12.0,),
          # gradient steps only after the resume, from the restored buffer
          "override": {"learning_starts": 5 * ep + 800, "batch_size": 32}}
    out = tmp_path / "cut"
    train = get_method("sac").train
    restore = _stop_after(monkeypatch, sb3_run, saves=1)  # the checkpoint at episode 5
    with pytest.raises(_Killed):
        train(_context("sac", out, **kw))
    restore()
    progress = load_checkpoint(out / "checkpoint" / "progress.npz")
    assert progress["episodes"] == 5 and [p["episodes"] for p in progress["curve"]] == [3]
    resumed = train(_context("sac", out, **kw))
    assert resumed.episodes == 6 and resumed.steps == 6 * ep
    assert [p["episodes"] for p in resumed.curve] == [3, 6]
    assert resumed.curve[0] == progress["curve"][0]  # kept, not evaluated again
    model = load_sb3("sac", out / "model.zip")
    assert model.num_timesteps == 6 * ep
    model.load_replay_buffer(str(out / "checkpoint" / "replay_buffer.pkl"))
    # as checkpointed at the end of episode 5: SB3 calls the callback before it stores the
    # step's transition, so the episode's last one is not in the saved buffer yet
    assert model.replay_buffer.size() == 5 * ep - 1


# ------------------------------------------------------------------- a real SIGKILL
def _train_rl(out: Path, hp: Path, *extra: str) -> list[str]:
    return [*TRAIN_RL, "--method", "cmaes", "--tilt", "12", "--seed", "0",
            "--out", str(out), "--episodes", "8", "--hyperparams", str(hp), "--eval-tilts",
            "12", "--eval-seeds", "1", "--curve-points", "2", "--workers", "1",
            "--no-progress", *extra]


@pytest.mark.slow
def test_train_rl_killed_and_resumed_gives_the_same_run(tmp_path):
    import yaml

    hp = tmp_path / "hp.yml"  # an override file: merged over cmaes's row
    hp.write_text(yaml.safe_dump({"cmaes": {"method": {"popsize": 2}}}))
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    a, b = tmp_path / "a", tmp_path / "b"
    subprocess.run(_train_rl(a, hp), check=True, env=env, cwd=ROOT, capture_output=True)
    proc = subprocess.Popen(_train_rl(b, hp), env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while not (b / "checkpoint.npz").is_file() and proc.poll() is None \
            and time.time() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (b / "checkpoint.npz").is_file() and not (b / "run.json").exists()
    subprocess.run(_train_rl(b, hp), check=True, env=env, cwd=ROOT, capture_output=True)
    ra, rb = (json.loads((d / "run.json").read_text()) for d in (a, b))
    for r in (ra, rb):
        r["extra"] = _without_wall(r["extra"])
    assert ra == rb
    records = [[_without_wall(r) for r in json.loads((d / "result.json").read_text())
                ["records"]] for d in (a, b)]
    assert records[0] == records[1]
    (b / "result.json").unlink()
    subprocess.run(_train_rl(b, hp, "--eval-only"), check=True, env=env, cwd=ROOT,
                   capture_output=True)
    again = json.loads((b / "result.json").read_text())["records"]
    assert [_without_wall(r) for r in again] == records[0]


@pytest.mark.slow
def test_residual_sac_budget_counts_the_prefill_episodes(tmp_path, demos_and_pmnn,
                                                         monkeypatch):
    """The replay-buffer prefill runs the env, so its episodes are part of the budget:
    ``episodes`` env episodes in all, and the curve points at env-episode counts. A
    budget the prefill would use up fails before the prefill runs."""
    import baselines.residual_sac as rs
    from baselines.registry import get_method

    _, bundle = demos_and_pmnn
    ep = zero_action_episode_steps("asm_envs/TiltBoardScraping-v2")
    kw = {"episodes": 4, "curve_points": 2, "curve_tilts": (12.0,), "tilt_deg": 12.0,
          "pmnn_bundle": bundle,
          "override": {"learning_starts": 4 * ep, "batch_size": 32,
                       "method": {"prefill_episodes": 1}}}
    out = get_method("residual_sac").train(_context("residual_sac", tmp_path / "r", **kw))
    assert out.episodes == 4 and out.steps == 4 * ep  # 1 prefilled + 3 trained
    assert [p["episodes"] for p in out.curve] == [0, 2, 4]
    prefills: list[int] = []
    real_prefill = rs.prefill
    monkeypatch.setattr(rs, "prefill", lambda m, e, n, rng, **kw: (
        prefills.append(n), real_prefill(m, e, n, rng, **kw)))
    with pytest.raises(ValueError, match="more than the 1 episodes the replay-buffer "
                                         "prefill takes"):
        get_method("residual_sac").train(_context("residual_sac", tmp_path / "s",
                                                  **{**kw, "episodes": 1}))
    assert prefills == []  # refused before the prefill spent its episode


@pytest.mark.slow
def test_residual_sac_critic_warmup_freezes_the_actor_and_prefill_noise_varies_actions(
        tmp_path, demos_and_pmnn, monkeypatch):
    """``critic_warmup_steps`` longer than the run: the actor ends with its initial
    parameters while the critics learned; without it the actor moved too. With
    ``prefill_noise`` the prefilled residuals vary about 0 (the initial noise), without
    it they are all 0."""
    import torch

    import baselines.residual_sac as rs
    from baselines.common import load_sb3
    from baselines.registry import get_method

    _, bundle = demos_and_pmnn
    buffers: list[np.ndarray] = []
    real_prefill = rs.prefill

    def spy(m, e, n, rng, **kw):
        real_prefill(m, e, n, rng, **kw)
        buffers.append(m.replay_buffer.actions[:m.replay_buffer.pos].copy())

    monkeypatch.setattr(rs, "prefill", spy)
    built: list[dict] = []
    real_build = rs.build_residual_sac

    def build(*a, **kw):
        model = real_build(*a, **kw)
        built.append({k: v.clone() for k, v in model.policy.state_dict().items()})
        return model

    monkeypatch.setattr(rs, "build_residual_sac", build)

    def run(name, knobs):
        kw = {"episodes": 2, "tilt_deg": 12.0, "pmnn_bundle": bundle,
              "override": {"learning_starts": 0, "batch_size": 32,
                           "method": {"prefill_episodes": 1, **knobs}}}
        get_method("residual_sac").train(_context("residual_sac", tmp_path / name, **kw))
        end = load_sb3("sac", str(tmp_path / name / "model.zip")).policy.state_dict()
        start = built[-1]

        def moved(prefix):
            return any(not torch.equal(start[k], end[k]) for k in start
                       if k.startswith(prefix))
        return moved("actor."), moved("critic.")

    assert run("frozen", {"critic_warmup_steps": 10**6, "prefill_noise": True}) == \
        (False, True)
    assert np.std(buffers[-1]) > 0.05 and abs(np.mean(buffers[-1])) < 0.1
    assert run("free", {}) == (True, True)
    assert np.all(buffers[-1] == 0.0)
