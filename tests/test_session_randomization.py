"""Session-level randomisation (issue 21, item 4): draws, envs, demos, datasets, data card."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.cli import main
from asm_envs.constants import ADC_MAX_COUNTS, N_TACTILE_CHANNELS
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.datacard import (
    format_session_statistics,
    scale_statistics,
    session_statistics,
)
from asm_envs.datasets.hdf5 import load_dataset
from asm_envs.demos.collect import collect_demo, collect_demos, demo_session
from asm_envs.envs.scraping import TiltBoardScrapingEnv
from asm_envs.sim import (
    NO_SESSION_RANDOMIZATION,
    ForceSensorConfig,
    SceneConfig,
    ScrapingSim,
    SessionRandomization,
    SimConfig,
    TactileConfig,
    sample_session,
    session_values,
)
from asm_envs.sim.scene import pad_layout
from asm_envs.sim.session import resolve_session_randomization
from asm_envs.sim.tactile import BioTacArray
from asm_envs.skills import load_default_skill

WIDE = SessionRandomization(electrode_gain_log_std=2.0, baseline_offset_std_counts=500.0,
                            finger_sensitivity_log_std=2.0, grip_force_scale_range=(0.5, 2.0),
                            blade_offset_std_m=0.01, clip_sigma=10.0)


def _draw(config: SimConfig, seed: int,
          ranges: SessionRandomization | None = None) -> SimConfig:
    return sample_session(config, np.random.default_rng(seed), ranges)


# ------------------------------------------------------------------ the draw
def test_off_gives_the_same_config() -> None:
    config = SimConfig()
    assert NO_SESSION_RANDOMIZATION.is_off and not SessionRandomization().is_off
    assert _draw(config, 0, NO_SESSION_RANDOMIZATION) is config
    assert resolve_session_randomization("x", False) is None
    assert resolve_session_randomization("x", None) is None
    assert resolve_session_randomization("x", True) == SessionRandomization()
    # one part off leaves its field exactly as given, and the others' draws as they were
    only_grip = replace(NO_SESSION_RANDOMIZATION, grip_force_scale_range=(0.75, 1.25))
    drawn = _draw(config, 3, only_grip)
    assert drawn.tactile is config.tactile
    assert drawn.scene.blade_offset == config.scene.blade_offset
    assert drawn.scene.grip_force == _draw(config, 3).scene.grip_force


def test_same_seed_same_session_different_seeds_differ() -> None:
    # the calibrated blade sits at the adapter's face (-6 mm), where about half of the draws
    # clip; off the bound, every part of two sessions differs
    base = SimConfig()
    config = replace(base, scene=replace(base.scene, blade_offset=-0.003))
    assert _draw(config, 7) == _draw(config, 7)
    a, b = session_values(_draw(config, 7)), session_values(_draw(config, 8))
    for key in ("grip_force_n", "blade_offset_m", "finger_sensitivity", "electrode_gain",
                "baseline_offset_counts"):
        assert a[key] != b[key], key
    assert len(a["electrode_gain"]) == len(a["baseline_offset_counts"]) == N_TACTILE_CHANNELS
    json.dumps(a)  # what a dataset records is JSON
    kw = {"seed": 0, "setting_index": 1, "ranges": SessionRandomization()}
    assert demo_session(config, trial=2, **kw) == demo_session(config, trial=2, **kw)
    assert demo_session(config, trial=2, **kw) != demo_session(config, trial=3, **kw)


def test_draws_are_around_the_given_config() -> None:
    """Multiplicative and additive perturbations of the given values, not of defaults."""
    base = SimConfig()
    plain = replace(base, scene=replace(base.scene, blade_offset=0.0),
                    tactile=replace(base.tactile, finger_sensitivity=(1.0, 1.0),
                                    electrode_gain=None, baseline_offset_counts=None))
    given = replace(plain, scene=replace(plain.scene, grip_force=5.0, blade_offset=0.001),
                    tactile=replace(plain.tactile, finger_sensitivity=(1.5, 0.8),
                                    electrode_gain=(2.0,) * N_TACTILE_CHANNELS,
                                    baseline_offset_counts=(100.0,) * N_TACTILE_CHANNELS))
    pos, nrm = pad_layout(plain.scene)
    rest = BioTacArray(pos, nrm, plain.tactile, n_fingers=2, compiled=False).baseline.ravel()
    top, bottom = plain.tactile.response_range
    lowest = bottom - rest  # the smallest offset kept (clip)
    highest = ADC_MAX_COUNTS - top - rest  # the largest
    for seed in range(5):
        a, b = _draw(plain, seed), _draw(given, seed)
        np.testing.assert_allclose(b.scene.grip_force / a.scene.grip_force,
                                   5.0 / plain.scene.grip_force)
        np.testing.assert_allclose(b.scene.blade_offset - a.scene.blade_offset, 0.001)
        np.testing.assert_allclose(np.divide(b.tactile.finger_sensitivity,
                                             a.tactile.finger_sensitivity), (1.5, 0.8))
        np.testing.assert_allclose(np.divide(b.tactile.electrode_gain,
                                             a.tactile.electrode_gain), 2.0)
        # offsets: +100 on top of the same draw, where the plain draw was not clipped
        a_off = np.array(a.tactile.baseline_offset_counts)
        b_off = np.array(b.tactile.baseline_offset_counts)
        free = (a_off > lowest + 1e-3) & (b_off < highest - 1e-3)
        assert free.sum() > 20 and np.all(a_off >= lowest) and np.all(b_off <= highest)
        shift = b_off - a_off
        np.testing.assert_allclose(shift[free], 100.0)


@pytest.mark.parametrize("ranges", [SessionRandomization(), WIDE], ids=["default", "wide"])
def test_drawn_values_stay_valid(ranges: SessionRandomization) -> None:
    config = SimConfig()
    pos, nrm = pad_layout(config.scene)
    half = config.scene.pinch_half_width
    lo, hi = ranges.grip_force_scale_range
    grip = config.scene.grip_force
    for seed in range(60):
        drawn = _draw(config, seed, ranges)
        tac, scene = drawn.tactile, drawn.scene
        assert all(0.0 < v <= 10.0 for v in tac.finger_sensitivity)
        assert all(0.0 < v <= 10.0 for v in tac.electrode_gain)
        assert -half <= scene.blade_offset <= half
        assert lo * grip - 1e-12 <= scene.grip_force <= hi * grip + 1e-12
        # building the electrode model checks the resting values (it raises outside)
        rest = BioTacArray(pos, nrm, tac, n_fingers=2, compiled=False).baseline
        top, bottom = tac.response_range
        assert rest.min() >= bottom and rest.max() <= ADC_MAX_COUNTS - top


def test_a_session_runs_in_the_simulator() -> None:
    sim = ScrapingSim(_draw(SimConfig(), 11))
    sim.reset(roll_deg=5.0, seed=0)
    for _ in range(30):
        sim.step(sim.pose, force_control=False, roll_compliance=False)
    assert not sim.sim_unstable


def test_bad_ranges_raise_clear_errors() -> None:
    bad = [({"electrode_gain_log_std": -0.1}, "electrode_gain_log_std"),
           ({"finger_sensitivity_log_std": float("nan")}, "finger_sensitivity_log_std"),
           ({"baseline_offset_std_counts": 5000.0}, "baseline_offset_std_counts"),
           ({"blade_offset_std_m": 0.5}, "blade_offset_std_m"),
           ({"clip_sigma": 0.0}, "clip_sigma"),
           ({"grip_force_scale_range": (1.2, 0.8)}, "grip_force_scale_range"),
           ({"grip_force_scale_range": (0.0, 1.0)}, "grip_force_scale_range"),
           ({"grip_force_scale_range": 1.0}, "grip_force_scale_range"),
           ({"grip_force_scale_range": "ab"}, "grip_force_scale_range")]
    for kwargs, name in bad:
        with pytest.raises(ValueError, match=name):
            SessionRandomization(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="randomize_sessions"):
        resolve_session_randomization("randomize_sessions", "yes")
    with pytest.raises(ValueError, match="rng"):
        sample_session(SimConfig(), 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="config"):
        sample_session(SceneConfig(), np.random.default_rng(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="ranges"):
        sample_session(SimConfig(), np.random.default_rng(0), {"clip_sigma": 1})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="randomize_sessions"):
        TiltBoardScrapingEnv(randomize_sessions="yes")  # type: ignore[arg-type]
    # the force sensor has no electrodes: only the grasp can be drawn for it
    force = SimConfig(tactile=ForceSensorConfig())
    with pytest.raises(ValueError, match="config.tactile"):
        _draw(force, 0)
    grasp_only = replace(SessionRandomization(), electrode_gain_log_std=0.0,
                         baseline_offset_std_counts=0.0, finger_sensitivity_log_std=0.0)
    drawn = _draw(force, 0, grasp_only)
    assert drawn.tactile is force.tactile
    assert drawn.scene.grip_force != force.scene.grip_force
    with pytest.raises(ValueError, match="electrode_gain"):
        _draw(SimConfig(tactile=TactileConfig(electrode_gain=(1.0,) * 5)), 0)


# ------------------------------------------------------------------ the envs
def test_env_off_by_default_keeps_one_simulator() -> None:
    env = TiltBoardScrapingEnv(episode_primitives=(3,))
    assert env.randomize_sessions is None and env.session is None
    sim = env.sim
    env.reset(seed=0)
    env.reset(seed=1)
    assert env.sim is sim and env.sim.config == SimConfig()
    env.close()


def test_env_with_sessions_runs_and_each_reset_has_its_own_session() -> None:
    env = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", randomize_sessions=True)
    plain = gym.make("asm_envs/TiltBoardScrapingPrim3-v2")
    inner = env.unwrapped
    assert isinstance(inner, TiltBoardScrapingEnv)
    obs0, info0 = env.reset(seed=4)
    base0 = inner.sim.tactile_model.baseline.copy()
    session0 = inner.session
    assert session0 is not None and session0 == session_values(inner.sim.config)
    # the tilt draw is the env's, before the session's: the same as without sessions
    assert info0["tilt_deg"] == plain.reset(seed=4)[1]["tilt_deg"]
    n, done = 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        done, n = terminated or truncated, n + 1
    assert terminated and not info["sim_unstable"] and not info["tool_lost"]
    env.reset(seed=5)
    assert inner.session != session0
    assert not np.array_equal(inner.sim.tactile_model.baseline, base0)
    # the same seed gives the same session and the same first observation
    obs0_again, _ = env.reset(seed=4)
    assert inner.session == session0
    np.testing.assert_array_equal(obs0_again, obs0)
    env.close()
    plain.close()


def test_episodic_env_passes_sessions_through() -> None:
    """The episodic env's reset draws a session in its inner env: the inner simulator runs
    the drawn config, each seed has its own session, and the same seed the same one."""
    env = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2", randomize_sessions=True,
                   episode_primitives=(3,))
    inner = env.unwrapped.inner
    assert inner.randomize_sessions == SessionRandomization()
    assert inner.session is None  # nothing is drawn before the first reset
    env.reset(seed=4)
    first = inner.session
    assert first is not None and first == session_values(inner.sim.config)
    assert inner.sim.config != SimConfig()  # the simulator runs the drawn session
    env.reset(seed=5)
    assert inner.session is not None and inner.session != first
    env.reset(seed=4)
    assert inner.session == first
    env.close()


# ------------------------------------------------------------------ demos and datasets
def test_collect_demos_with_sessions_is_reproducible() -> None:
    kw = {"n_demos": 2, "seed": 3, "mode": "nominal", "progress": False}
    a = collect_demos((0.0,), randomize_sessions=True, **kw)
    b = collect_demos((0.0,), randomize_sessions=True, **kw)
    off = collect_demos((0.0,), **kw)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.tactile, y.tactile)
        np.testing.assert_array_equal(x.pose, y.pose)
    assert not np.array_equal(a[0].tactile, off[0].tactile)
    # one demo alone is the collection's (its session depends on (seed, setting, trial))
    alone = collect_demo(0.0, 1, seed=3, mode="nominal", randomize_sessions=True)
    np.testing.assert_array_equal(alone.tactile, a[1].tactile)
    # ranges that are all zero change nothing, bit for bit
    zero = collect_demo(0.0, 0, seed=3, mode="nominal",
                        randomize_sessions=NO_SESSION_RANDOMIZATION)
    np.testing.assert_array_equal(zero.tactile, off[0].tactile)


@pytest.fixture(scope="module")
def session_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sessions")
    return collect_dataset(out, settings_deg=(2.5,), demos_per_setting=2, seed=1,
                           skill=load_default_skill(), backend="serial", progress=False,
                           randomize_sessions=True)


def test_dataset_records_its_sessions(session_dataset: Path) -> None:
    ds = load_dataset(session_dataset)
    info = ds.metadata["session_randomization"]
    assert info["ranges"] == SessionRandomization().to_dict()
    assert sorted(info["sessions"]) == ["s0_t00", "s0_t01"]
    for demo_id, trial in (("s0_t00", 0), ("s0_t01", 1)):
        expected = demo_session(ScrapingSim().config, seed=1, setting_index=0, trial=trial,
                                ranges=SessionRandomization())
        assert info["sessions"][demo_id] == session_values(expected)
    stats = session_statistics(ds)
    assert stats is not None and stats["drawn"]["demos"] == 2
    assert [r["primitive"] for r in stats["scale"]] == [2, 3]
    text = format_session_statistics(stats)
    assert "session randomisation" in text and "within a setting" in text
    # the parts belong to a collection with sessions: one without cannot reuse them
    with pytest.raises(ValueError, match="different collection"):
        collect_dataset(session_dataset.parent, settings_deg=(2.5,), demos_per_setting=2,
                        seed=1, skill=load_default_skill(), backend="serial", progress=False)


@pytest.fixture(scope="module")
def plain_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session dataset's collection without sessions: one sensor for every demo."""
    out = tmp_path_factory.mktemp("plain")
    return collect_dataset(out, settings_deg=(2.5,), demos_per_setting=2, seed=1,
                           skill=load_default_skill(), backend="serial", progress=False)


def test_datacard_without_sessions_is_unchanged(plain_dataset: Path) -> None:
    ds = load_dataset(plain_dataset)
    assert "session_randomization" not in ds.metadata
    assert session_statistics(ds) is None


def test_scale_statistics_of_a_plain_dataset(plain_dataset: Path,
                                             session_dataset: Path) -> None:
    """A dataset without sessions has scale statistics too, and its demos share one
    sensor: their resting values differ by the electronics' noise and drift only."""
    ds = load_dataset(plain_dataset)
    assert "session_randomization" not in ds.metadata
    rows = scale_statistics(ds)
    assert [r["primitive"] for r in rows] == [2, 3]
    rest = np.stack([np.asarray(d.raw["tactile"][:5], dtype=np.float64).mean(axis=0)
                     for d in ds.demos])
    for r in rows:
        scale = [np.sqrt(np.mean(d.primitives[r["primitive"]].dS ** 2)) for d in ds.demos]
        assert r["demo_rms_min"] == pytest.approx(min(scale))
        assert r["demo_rms_max"] == pytest.approx(max(scale))
        assert r["demo_rms_ratio"] >= r["within_setting_ratio"] >= 1.0
        assert r["resting_spread_counts"] == pytest.approx(np.median(rest.std(axis=0)))
    sessions = scale_statistics(load_dataset(session_dataset))
    # the same collection with sessions shifts the resting values (by their offsets)
    assert rows[0]["resting_spread_counts"] < 1.0 < sessions[0]["resting_spread_counts"]


def test_collect_command_with_sessions(tmp_path: Path) -> None:
    out = tmp_path / "run"
    rc = main(["collect", "--settings-deg", "2.5", "--demos-per-setting", "2", "--seed", "2",
               "--randomize-sessions", "--backend", "serial", "--out", str(out),
               "--no-progress", "--report"])
    assert rc == 0
    summary = json.loads((out / "collect_summary.json").read_text())
    assert summary["randomize_sessions"] is True
    assert summary["session_randomization"]["drawn"]["demos"] == 2
    again = tmp_path / "again"
    assert main(["collect", "--settings-deg", "2.5", "--demos-per-setting", "2", "--seed", "2",
                 "--randomize-sessions", "--backend", "serial", "--out", str(again),
                 "--no-progress"]) == 0
    a, b = load_dataset(out / "dataset.h5"), load_dataset(again / "dataset.h5")
    assert a.metadata["session_randomization"] == b.metadata["session_randomization"]
    for x, y in zip(a.demos, b.demos, strict=True):
        np.testing.assert_array_equal(x.raw["tactile"], y.raw["tactile"])
