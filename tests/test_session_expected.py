"""A session's own ``S_expected``: the skill's plan unrolled in the session (issue 21, item 4).

On the robot each session comes with its own sensor DMPs, learned from that session's
nominal unrolls; a demo or an episode run in a drawn session takes its ``dS`` against them
(:func:`asm_envs.demos.session_expected_skill`), not against the shipped skill's.

The bounds, from measurements (corrected demos and env episodes at 0 deg):

* without sessions, the RMS of ``dS`` is 3.8 / 6.1 counts in primitives 2 / 3 (demos) and
  6.0 in primitive 3 (``...Prim3-v0``, zero action);
* with sessions against the shipped ``S_expected`` it was 75-118 / 42-115 (demos) and
  92-124 (env): 7-31x;
* with sessions against their own ``S_expected`` it is 3.2-6.7 / 5.3-7.2 (4 demos) and
  5.2-8.7 (3 episodes). What is left is the deviation at 0 deg (noise, the teacher's small
  push, the corrected demos' roll compliance that the unrolls do not have) scaled by the
  session's electrode gains (log std 0.35) and finger sensitivity (log std 0.2), both
  truncated at 3 standard deviations: the RMS over 38 channels moves by tens of percent.
  The tests allow a factor 3 either way (a strong finger factor alone may give e^0.6 =
  1.8x), and require the shipped reference to stay above 5x, so they fail on the defect.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.cli import main, subcommand_parser
from asm_envs.cli.registry import get_subcommand
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.datacard import format_session_statistics, session_statistics
from asm_envs.datasets.hdf5 import DemoRecord, load_dataset
from asm_envs.datasets.minari_export import demo_episode
from asm_envs.demos import demo_expected_skill, session_expected_skill, unroll_plan
from asm_envs.demos.collect import demo_session, session_seed_sequence
from asm_envs.demos.skill_build import DEFAULT_SESSION_UNROLLS, expected_trace_seed
from asm_envs.envs.scraping import TiltBoardScrapingEnv
from asm_envs.envs.task import ScrapingTask
from asm_envs.sim import (
    NO_SESSION_RANDOMIZATION,
    ScrapingSim,
    SessionRandomization,
    SimConfig,
    sample_session,
)
from asm_envs.skills import SkillMemory, default_skill_path, load_default_skill

#: The factor either way that a session's own-reference dS RMS may differ from the
#: non-randomised one at 0 deg (see the module docstring).
SAME_ORDER = 3.0
#: Below this ratio the shipped reference would not show the defect (measured 7-31x on
#: -v1, 12x in the env's episode on -v2).
DEFECT_RATIO = 5.0
#: RMS difference [counts] per primitive allowed between the default session's own
#: S_expected (3 unrolls) and the shipped one: test_skills_default.py's cross-machine
#: tolerance of the shipped file (0.1, 1.5, 10) plus 1 count of 3-unroll fit noise.
SHIPPED_RMS_TOL_COUNTS = (1.1, 2.5, 11.0)
#: Why a comparison with the shipped skill's S_expected fails on a changed simulator.
STALE = ("if tests/test_skills_default.py fails too, the shipped skill is stale for this "
         "simulator: asm-envs fit-skill --seed 0 --n-demos 15 "
         "--out asm_envs/data/default_skill.npz")


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _tables(skill: SkillMemory) -> list[np.ndarray]:
    return [skill.expected_tactile(i) for i in (1, 2, 3)]


@pytest.fixture(scope="module")
def skill() -> SkillMemory:
    return load_default_skill()


# ------------------------------------------------------------------ the skill's half
def test_with_expected_traces_is_the_fit_on_a_copy(skill: SkillMemory) -> None:
    unrolls = unroll_plan(skill, 1, 5)
    before = skill.digest()
    new = skill.with_expected_traces(unrolls, metadata={"note": "x"})
    assert skill.digest() == before  # the skill itself is not changed
    fitted = SkillMemory.load(default_skill_path())
    fitted.fit_expected_traces(unrolls)
    for a, b in zip(_tables(new), _tables(fitted), strict=True):
        np.testing.assert_array_equal(a, b)  # the same code path, bit for bit
    np.testing.assert_array_equal(new.plan().poses, skill.plan().poses)
    pose = skill.plan().poses[:120]
    np.testing.assert_array_equal(new.coupling_target(pose, 1), skill.coupling_target(pose, 1))
    p_new, u_new = new.phase(2, np.linspace(0.0, 1.0, 7))
    p_old, u_old = skill.phase(2, np.linspace(0.0, 1.0, 7))
    np.testing.assert_array_equal(p_new, p_old)
    np.testing.assert_array_equal(u_new, u_old)
    assert new.digest() != before
    assert new.metadata["note"] == "x" and new.metadata["n_expected_unrolls"] == 1
    assert new.metadata["seed"] == skill.metadata["seed"]


def test_zero_ranges_give_the_shipped_s_expected(skill: SkillMemory) -> None:
    """All ranges zero: the default session; its own S_expected is the shipped one's.

    Not bit for bit: the unrolls' seeds are the session's, and the shipped file's 15
    unrolls (seed 0) are not all reproduced by today's simulator (0.06 / 0.44 counts RMS
    in primitives 2 / 3). Measured: 0.34-0.58 counts RMS per primitive (3 unrolls, whose
    fit noise is 0.30-0.37), against 38-74 for a session drawn with the default ranges.
    The tolerance is the shipped file's own cross-machine tolerance
    (``tests/test_skills_default.py``) plus 1 count for the 3 unrolls' noise.
    """
    config = sample_session(SimConfig(), np.random.default_rng(0), NO_SESSION_RANDOMIZATION)
    assert config == SimConfig()
    own = session_expected_skill(skill, config, seed=0)
    assert own.metadata["expected_traces"] == {
        "reference": "session", "unroll_seed": expected_trace_seed(0),
        "n_unrolls": DEFAULT_SESSION_UNROLLS, "roll_compliance": False}
    for i, (a, b) in enumerate(zip(_tables(own), _tables(skill), strict=True), start=1):
        assert _rms(a - b) < SHIPPED_RMS_TOL_COUNTS[i - 1], (i, _rms(a - b), STALE)
    # and it is exactly what the skill's step 4 gives with those unrolls
    fitted = SkillMemory.load(default_skill_path())
    fitted.fit_expected_traces(unroll_plan(skill, DEFAULT_SESSION_UNROLLS,
                                           expected_trace_seed(0), sim=ScrapingSim(config)))
    for a, b in zip(_tables(own), _tables(fitted), strict=True):
        np.testing.assert_array_equal(a, b)


def test_session_s_expected_is_reproducible_from_its_seed(skill: SkillMemory) -> None:
    config = sample_session(SimConfig(), np.random.default_rng(3))
    a = session_expected_skill(skill, config, seed=3, n_unrolls=1)
    b = session_expected_skill(skill, config, seed=3, n_unrolls=1)
    c = session_expected_skill(skill, config, seed=4, n_unrolls=1)
    for x, y, z in zip(_tables(a), _tables(b), _tables(c), strict=True):
        np.testing.assert_array_equal(x, y)
        assert not np.array_equal(x, z)
    # a drawn session's touch is not the shipped one's (the defect this fixes)
    assert _rms(a.expected_tactile(2) - skill.expected_tactile(2)) > 10.0
    # a demo's: seeded from the sequence that drew its session, which is not consumed
    ss = session_seed_sequence(seed=0, setting_index=1, trial=2)
    assert expected_trace_seed(ss) == expected_trace_seed(ss) and ss.n_children_spawned == 0
    assert expected_trace_seed(np.random.SeedSequence(3)) == expected_trace_seed(3)
    session = demo_session(SimConfig(), seed=0, setting_index=1, trial=2,
                           ranges=SessionRandomization())
    d = demo_expected_skill(skill, session, seed=0, setting_index=1, trial=2, n_unrolls=1)
    e = session_expected_skill(skill, session, seed=ss, n_unrolls=1)
    for x, y in zip(_tables(d), _tables(e), strict=True):
        np.testing.assert_array_equal(x, y)


def test_bad_arguments_raise_clear_errors(skill: SkillMemory) -> None:
    with pytest.raises(ValueError, match="session_seed"):
        expected_trace_seed(-1)
    with pytest.raises(ValueError, match="session_seed"):
        expected_trace_seed("0")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="config"):
        session_expected_skill(skill, None, seed=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="skill"):
        session_expected_skill(None, SimConfig(), seed=0)  # type: ignore[arg-type]
    other = sample_session(SimConfig(), np.random.default_rng(1))
    with pytest.raises(ValueError, match="sim"):
        session_expected_skill(skill, SimConfig(), seed=0, sim=ScrapingSim(other))
    with pytest.raises(ValueError, match="n_unrolls"):
        session_expected_skill(skill, SimConfig(), seed=0, n_unrolls=0)
    with pytest.raises(ValueError, match="session_expected_unrolls"):
        collect_dataset("unused", settings_deg=(0.0,), demos_per_setting=1, skill=skill,
                        randomize_sessions=True, session_expected_unrolls=0)
    for bad in (-1, True, 1.5):
        with pytest.raises(ValueError, match="session_expected_unrolls"):
            TiltBoardScrapingEnv(session_expected_unrolls=bad)  # type: ignore[arg-type]
    task = ScrapingTask(skill)
    with pytest.raises(ValueError, match="skill"):
        task.set_expected_traces("no")  # type: ignore[arg-type]
    unfitted = SkillMemory.load(default_skill_path())
    unfitted.primitives[0].n_steps += 3
    with pytest.raises(ValueError, match="n_steps"):
        task.set_expected_traces(unfitted)
    task.set_expected_traces(None)
    assert task.expected_skill is skill


# ------------------------------------------------------------------ the datasets
@pytest.fixture(scope="module")
def datasets_0deg(tmp_path_factory: pytest.TempPathFactory,
                  skill: SkillMemory) -> tuple[Path, Path]:
    kw = {"settings_deg": (0.0,), "demos_per_setting": 2, "seed": 0, "skill": skill,
          "backend": "serial", "progress": False}
    plain = collect_dataset(tmp_path_factory.mktemp("plain"), **kw)
    sessions = collect_dataset(tmp_path_factory.mktemp("sessions"), randomize_sessions=True,
                               **kw)
    return plain, sessions


def _shipped_reference_rms(demo: DemoRecord, skill: SkillMemory, prim: int) -> float:
    """The RMS of the demo's dS had it been taken against the shipped S_expected."""
    j0 = int(demo.raw["segments"][prim - 1]) // skill.tactile_every
    n = demo.primitives[prim].dS.shape[0]
    tac = np.asarray(demo.raw["tactile"], dtype=np.float64)[j0:j0 + n]
    return _rms(tac - skill.expected_tactile(prim)[:n])


def test_session_demo_ds_at_0deg_is_of_the_plain_order(datasets_0deg: tuple[Path, Path],
                                                       skill: SkillMemory) -> None:
    plain, sessions = (load_dataset(p) for p in datasets_0deg)
    info = sessions.metadata["session_randomization"]
    assert info["dS_reference"] == "session"
    assert info["expected_traces"]["n_unrolls"] == DEFAULT_SESSION_UNROLLS
    assert "session_randomization" not in plain.metadata
    for prim in (2, 3):
        ref = _rms(plain.primitive(prim).dS)
        for demo in sessions.demos:
            own = _rms(demo.primitives[prim].dS)
            assert ref / SAME_ORDER < own < SAME_ORDER * ref, (prim, demo.demo_id, own, ref,
                                                               STALE)
            shipped = _shipped_reference_rms(demo, skill, prim)
            assert shipped > DEFECT_RATIO * ref, (prim, demo.demo_id, shipped, ref)
    stats = session_statistics(sessions)
    assert stats is not None and stats["dS_reference"] == "session"
    assert "its own session's S_expected" in format_session_statistics(stats)


def test_session_demo_ds_is_reproducible_from_the_seed(datasets_0deg: tuple[Path, Path],
                                                       skill: SkillMemory) -> None:
    """A pair's dS is the counts minus the S_expected of the demo's session, from its seed."""
    demo = load_dataset(datasets_0deg[1]).demos[1]
    session = demo_session(ScrapingSim().config, seed=0, setting_index=0, trial=demo.trial,
                           ranges=SessionRandomization())
    own = demo_expected_skill(skill, session, seed=0, setting_index=0, trial=demo.trial)
    tactile = np.asarray(demo.raw["tactile"], dtype=np.float64)
    for prim in (1, 2, 3):
        j0 = int(demo.raw["segments"][prim - 1]) // skill.tactile_every
        ds = demo.primitives[prim].dS
        expected = own.expected_tactile(prim)[:ds.shape[0]]
        np.testing.assert_allclose(ds, tactile[j0:j0 + ds.shape[0]] - expected, atol=1e-6)


def test_minari_episode_of_a_session_demo_uses_its_ds(datasets_0deg: tuple[Path, Path],
                                                      skill: SkillMemory) -> None:
    demo = load_dataset(datasets_0deg[1]).demos[0]
    task = ScrapingTask(skill)
    ours = demo_episode(task, demo, recorded_ds=True)["observations"]
    recorded = np.concatenate([demo.primitives[i].dS for i in (1, 2, 3)])
    np.testing.assert_allclose(ours[:, :task.n_channels] * task.tactile_scale, recorded,
                               atol=1e-3)
    shipped = demo_episode(task, demo)["observations"]
    np.testing.assert_array_equal(ours[:, task.n_channels:], shipped[:, task.n_channels:])


# ------------------------------------------------------------------ the env
def _episode(env: gym.Env, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(dS [counts], raw counts)`` of every step of an episode at 0 deg, zero action."""
    obs, info = env.reset(seed=seed, options={"roll_deg": 0.0})
    ds, tac = [info["dS"]], [obs["tactile"]]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        ds.append(info["dS"])
        tac.append(obs["tactile"])
        done = terminated or truncated
    assert terminated
    return np.array(ds), np.array(tac)


def test_env_takes_ds_against_the_session_s_expected(skill: SkillMemory) -> None:
    kw = {"obs_mode": "dict"}
    plain = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", **kw)
    shipped = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", randomize_sessions=True,
                       session_expected_unrolls=0, **kw)
    own = gym.make("asm_envs/TiltBoardScrapingPrim3-v2", randomize_sessions=True,
                   session_expected_unrolls=1, **kw)
    ds_plain, _ = _episode(plain, 0)
    ds_shipped, tac_shipped = _episode(shipped, 0)
    ds_own, tac_own = _episode(own, 0)
    inner = own.unwrapped
    assert isinstance(inner, TiltBoardScrapingEnv)
    # the unrolls do not touch the episode: the same counts, another reference
    np.testing.assert_array_equal(tac_own, tac_shipped)
    assert plain.unwrapped.task.expected_skill is plain.unwrapped.task.skill  # type: ignore[attr-defined]
    assert shipped.unwrapped.task.expected_skill is shipped.unwrapped.task.skill  # type: ignore[attr-defined]
    task = inner.task
    assert task.expected_skill is not task.skill
    again = session_expected_skill(skill, inner.sim.config, seed=inner.session_seed,
                                   n_unrolls=1)
    for a, b in zip(task.expected, _tables(again), strict=True):
        np.testing.assert_array_equal(a, b)
    ref = _rms(ds_plain)
    assert ref / SAME_ORDER < _rms(ds_own) < SAME_ORDER * ref, (_rms(ds_own), ref, STALE)
    assert _rms(ds_shipped) > DEFECT_RATIO * ref, (_rms(ds_shipped), ref)
    # the option survives pickling (the env is rebuilt from its kwargs)
    copy = pickle.loads(pickle.dumps(shipped.unwrapped))
    assert copy.session_expected_unrolls == 0
    for env in (plain, shipped, own, copy):
        env.close()


def test_collect_command_takes_the_unrolls(capsys: pytest.CaptureFixture[str]) -> None:
    _, parser = subcommand_parser(get_subcommand("collect"))
    args = parser.parse_args(["--randomize-sessions", "--session-expected-unrolls", "2"])
    assert args.session_expected_unrolls == 2
    assert parser.parse_args([]).session_expected_unrolls is None  # collect_dataset's default
    with pytest.raises(SystemExit) as exc:
        main(["collect", "--randomize-sessions", "--session-expected-unrolls", "0"])
    assert exc.value.code == 2
    assert "--session-expected-unrolls=0 must be >= 1" in capsys.readouterr().err
