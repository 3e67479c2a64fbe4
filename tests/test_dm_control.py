"""dm_env adapter (:mod:`asm_envs.dm_control`): conformance, specs, seeding, episode ends."""

from __future__ import annotations

import subprocess
import sys
import unittest

import dm_env
import gymnasium as gym
import numpy as np
import pytest
from conftest import zero_action_episode_steps
from dm_env import specs, test_utils

import asm_envs
from asm_envs import dm_control

MAIN, PRIM2, PRIM3 = asm_envs.ENV_IDS[:3]


def _gym_prim2_steps() -> int:
    """Env steps of a zero-action Prim2 episode through Gymnasium: the dm_env adapter's
    episode must have the same length (it depends on the default skill, so it is measured,
    not written down)."""
    return zero_action_episode_steps(PRIM2, seed=0, roll_deg=5.0)


def _zero_action(env: dm_env.Environment) -> np.ndarray:
    spec = env.action_spec()
    return np.zeros(spec.shape, spec.dtype)


# ---------------------------------------------------------------- dm_env conformance
class Prim2Conformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own contract tests on the shortest step-wise id (primitive 2 only)."""

    def make_object_under_test(self):
        return dm_control.load(PRIM2, seed=0)

    def make_action_sequence(self):
        # longer than one episode: reaches LAST, then checks the FIRST that follows
        rng = np.random.default_rng(0)
        spec = self.environment.action_spec()
        for _ in range(_gym_prim2_steps() + 5):
            yield rng.uniform(-0.3, 0.3, spec.shape).astype(spec.dtype)


class Prim2DictConformance(Prim2Conformance):
    """The same with ``obs_mode="dict"`` (a dict of specs)."""

    def make_object_under_test(self):
        return dm_control.load(PRIM2, seed=0, obs_mode="dict")


class TruncationConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """Episodes cut by ``max_episode_steps`` (Gymnasium truncation) still conform."""

    def make_object_under_test(self):
        return dm_control.load(MAIN, seed=0, max_episode_steps=7)

    def make_action_sequence(self):
        for _ in range(20):
            yield self.make_action()


# ---------------------------------------------------------------- specs
def _assert_spec_matches_box(spec, box: gym.spaces.Box) -> None:
    assert isinstance(spec, specs.BoundedArray)
    assert spec.shape == box.shape
    assert spec.dtype == box.dtype
    np.testing.assert_array_equal(np.broadcast_to(spec.minimum, spec.shape), box.low)
    np.testing.assert_array_equal(np.broadcast_to(spec.maximum, spec.shape), box.high)


@pytest.mark.parametrize("obs_mode", ["flat", "dict"])
@pytest.mark.parametrize("coupling", ["roll", "pose"])
def test_specs_match_gymnasium_spaces(obs_mode, coupling):
    ref = gym.make(MAIN, obs_mode=obs_mode, coupling=coupling)
    with dm_control.load(obs_mode=obs_mode, coupling=coupling) as env:
        _assert_spec_matches_box(env.action_spec(), ref.action_space)
        obs_spec = env.observation_spec()
        if obs_mode == "flat":
            _assert_spec_matches_box(obs_spec, ref.observation_space)
            assert obs_spec.shape == (43,)
        else:
            assert isinstance(obs_spec, dict)
            assert set(obs_spec) == set(ref.observation_space.spaces)
            for key, sub in ref.observation_space.spaces.items():
                _assert_spec_matches_box(obs_spec[key], sub)
                assert obs_spec[key].name == key
        assert env.reward_spec() == specs.Array((), np.float64)
        d = env.discount_spec()
        assert isinstance(d, specs.BoundedArray) and d.shape == () and d.dtype == np.float64
        assert (float(d.minimum), float(d.maximum)) == (0.0, 1.0)
    ref.close()


def test_spec_from_space_rejects_other_spaces():
    with pytest.raises(TypeError, match="not supported"):
        dm_control.spec_from_space(gym.spaces.Discrete(3))
    unbounded = dm_control.spec_from_space(gym.spaces.Box(-np.inf, np.inf, (2,)))
    assert type(unbounded) is specs.Array


# ---------------------------------------------------------------- seeding
def _rollout(env: dm_env.Environment, n: int, action_seed: int = 1) -> list[np.ndarray]:
    rng = np.random.default_rng(action_seed)
    spec = env.action_spec()
    out = [env.reset().observation]
    for _ in range(n):
        out.append(env.step(rng.uniform(-1, 1, spec.shape).astype(spec.dtype)).observation)
    return out


def test_same_seed_gives_identical_trajectories():
    with dm_control.load(seed=3) as a, dm_control.load(seed=3) as b, \
            dm_control.load(seed=4) as c:
        for _episode in range(2):  # the second episode is reproducible too
            ta, tb, tc = _rollout(a, 20), _rollout(b, 20), _rollout(c, 20)
            for oa, ob in zip(ta, tb, strict=True):
                np.testing.assert_array_equal(oa, ob)
            assert a.gym_info["tilt_deg"] == b.gym_info["tilt_deg"]
            assert a.gym_info["tilt_deg"] != c.gym_info["tilt_deg"]  # the seed matters
            assert not all(np.array_equal(oa, oc) for oa, oc in zip(ta, tc, strict=True))


def test_seeding_follows_the_gymnasium_env():
    """Episode k equals episode k of the Gymnasium env reset with the seed once."""
    ref = gym.make(MAIN)
    with dm_control.load(seed=5) as env:
        for episode in range(2):
            obs, info = ref.reset(seed=5 if episode == 0 else None)
            ts = env.reset()
            np.testing.assert_array_equal(ts.observation, obs)
            assert env.gym_info["tilt_deg"] == info["tilt_deg"]
            for _ in range(10):
                a = np.full(1, 0.2, np.float32)
                obs, r, *_ = ref.step(a)
                ts = env.step(a)
                np.testing.assert_array_equal(ts.observation, obs)
                assert ts.reward == r
    ref.close()


def test_fixed_tilt_and_tilt_range():
    with dm_control.load(PRIM2, seed=0, roll_deg=7.5, pitch_deg=-1.0) as env:
        for _ in range(2):
            env.reset()
            assert (env.gym_info["tilt_deg"], env.gym_info["pitch_deg"]) == (7.5, -1.0)
    with dm_control.load(seed=0, roll_range_deg=(2.0, 3.0)) as env:
        env.reset()
        assert 2.0 <= env.gym_info["tilt_deg"] <= 3.0


# ---------------------------------------------------------------- episode ends
def test_full_episode_ends_with_termination():
    with dm_control.load(PRIM2, seed=0, roll_deg=5.0) as env:
        ts = env.reset()
        assert ts.first() and ts.reward is None and ts.discount is None
        n = 0
        while True:
            ts = env.step(_zero_action(env))
            n += 1
            if ts.last():
                break
            assert ts.mid() and ts.discount == 1.0
            assert n < 10_000
        assert n == _gym_prim2_steps()
        assert ts.step_type is dm_env.StepType.LAST
        assert ts.discount == 0.0  # terminated: the skill completed
        assert isinstance(ts.reward, float)
        assert not env.gym_info["sim_unstable"]
        assert "is_success" in env.gym_info
        # dm_env convention: the next step starts a new episode and ignores the action
        assert env.step(None).first()
        assert env.step(_zero_action(env)).mid()


def test_truncation_has_discount_one():
    with dm_control.load(seed=0, max_episode_steps=3) as env:
        env.reset()
        steps = [env.step(_zero_action(env)) for _ in range(3)]
        assert [s.step_type for s in steps] == [dm_env.StepType.MID] * 2 + [dm_env.StepType.LAST]
        assert steps[-1].discount == 1.0


def test_step_before_reset_starts_an_episode():
    with dm_control.load(seed=0) as env:
        ts = env.step(None)  # the action is ignored
        assert ts.first() and ts.observation.shape == (43,)
        assert env.step(_zero_action(env)).mid()


# ---------------------------------------------------------------- errors, close
def test_errors_are_the_gymnasium_envs():
    with pytest.raises(TypeError, match="bogus"):
        dm_control.load(bogus=1)
    with pytest.raises(ValueError, match="obs_mode"):
        dm_control.load(obs_mode="pixels")
    with pytest.raises(ValueError, match="env_id"):
        dm_control.load("asm_envs/Nope-v0")
    with pytest.raises(ValueError, match="roll_deg"):
        dm_control.load(roll_deg=25.0)
    with pytest.raises(ValueError, match="seed"):
        dm_control.load(seed=-1)
    with dm_control.load(seed=0) as env:
        env.reset()
        with pytest.raises(ValueError, match="NaN"):
            env.step(np.array([np.nan], np.float32))


def test_close_closes_the_gymnasium_env(monkeypatch):
    env = dm_control.load()
    calls = []
    inner_close = env.gym_env.close
    monkeypatch.setattr(env.gym_env, "close", lambda: (calls.append(1), inner_close()))
    env.close()
    env.close()  # idempotent
    assert calls == [1]


# ---------------------------------------------------------------- import isolation
def test_import_asm_envs_does_not_import_dm_env():
    code = (
        "import sys, gymnasium as gym\n"
        "import asm_envs\n"
        "gym.make('asm_envs/TiltBoardScraping-v2').close()\n"
        "bad = [m for m in ('dm_env', 'dm_control') if m in sys.modules]\n"
        "assert not bad, bad\n"
        "import asm_envs.dm_control\n"
        "assert 'dm_env' in sys.modules\n"
        "assert 'dm_control' not in sys.modules  # the adapter needs dm_env only\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
