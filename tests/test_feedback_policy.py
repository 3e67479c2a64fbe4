"""CouplingPolicy: a fitted model as an env policy, in the env's action units."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from feedback_models.policy import CouplingPolicy


@pytest.fixture(scope="module")
def env():
    e = gym.make("asm_envs/TiltBoardScraping-v2")
    yield e
    e.close()


def test_action_is_the_model_output_in_env_units(env, fitted_model):
    model = fitted_model()
    policy = CouplingPolicy({2: model, 3: model}, env)
    base = env.unwrapped
    rng = np.random.default_rng(1)
    for prim in (2, 3):
        obs = np.zeros(43, dtype=np.float32)
        obs[:38] = rng.normal(0, 0.05, 38)
        obs[38], obs[39] = 0.6, -2.0
        obs[40 + prim - 1] = 1.0
        c = model.predict_one(obs[:38].astype(np.float64) * base.tactile_scale, 0.6, -2.0)[0]
        want = np.clip(c / base.orientation_scale, -1, 1)
        np.testing.assert_allclose(policy(obs), [want], rtol=1e-5, atol=1e-7)
    # No model for primitive 1, and u = 0 gives C = 0: the nominal plan either way.
    obs[40:] = (1, 0, 0)
    assert np.all(policy(obs) == 0)
    obs[40:] = (0, 1, 0)
    obs[39] = 0.0
    np.testing.assert_allclose(policy(obs), 0.0, atol=1e-12)


def test_bundle_round_trip_and_bad_bundles(env, tmp_path, fitted_model):
    model = fitted_model(2)
    policy = CouplingPolicy({2: model}, env)
    policy.save(tmp_path / "b")
    again = CouplingPolicy.load(tmp_path / "b", env)
    obs = np.zeros(43, dtype=np.float32)
    obs[:38] = 0.03
    obs[38:40] = (0.4, -1.5)
    obs[41] = 1.0
    np.testing.assert_array_equal(policy(obs), again(obs))
    index = tmp_path / "b" / "policy.json"
    doc = json.loads(index.read_text())
    doc["version"] = 99
    index.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="version"):
        CouplingPolicy.load(tmp_path / "b", env)
    with pytest.raises(ValueError, match="bundle"):
        CouplingPolicy.load(tmp_path, env)
    with pytest.raises(ValueError, match="primitives"):
        CouplingPolicy({4: model}, env)


def test_dict_observations_decode_like_flat_ones(env, fitted_model):
    model = fitted_model(4)
    policy = CouplingPolicy({2: model, 3: model}, env)
    denv = gym.make("asm_envs/TiltBoardScraping-v2", obs_mode="dict")
    try:
        dpolicy = CouplingPolicy({2: model, 3: model}, denv)
        obs = np.zeros(43, dtype=np.float32)
        obs[:38] = np.linspace(-0.2, 0.3, 38)
        obs[38:40] = (0.5, -1.0)
        obs[41] = 1.0
        dobs = {"dS": obs[:38], "phase": obs[38:40], "primitive": obs[40:]}
        assert np.any(policy(obs) != 0)
        np.testing.assert_array_equal(policy(obs), dpolicy(dobs))
    finally:
        denv.close()


def test_bundle_factory_evaluates_like_the_policy_itself(env, tmp_path, fitted_model):
    from asm_envs.evaluation import TIMING_FIELDS, evaluate, rollout_policy
    from feedback_models.closed_loop import bundle_factory

    model = fitted_model(5)
    CouplingPolicy({2: model, 3: model}, env).save(tmp_path / "b")
    factory = bundle_factory(tmp_path / "b")
    (rec,) = evaluate({"pmnn": factory}, [7.5], [2], progress=False, keep_traces=True)
    direct = rollout_policy(env, CouplingPolicy.load(tmp_path / "b", env), tilt_deg=7.5,
                            seed=2, name="pmnn", keep_traces=True)
    def numbers(r):
        return {k: v for k, v in r.scalars().items() if k not in TIMING_FIELDS}

    assert numbers(rec) == numbers(direct)
    np.testing.assert_array_equal(rec.trace_coupling, direct.trace_coupling)
    assert np.any(rec.trace_coupling != 0)
    with pytest.raises(ValueError, match="not a coupling-policy bundle"):
        bundle_factory(tmp_path)
