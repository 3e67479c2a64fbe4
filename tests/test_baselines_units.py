"""baselines: PI2 on toy costs, the PMNN actor and the residual at initialisation, errors."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from baselines.pi2 import pi2_bb_update, pi2_time_update, reps_weights  # noqa: E402


def test_reps_weights_respect_the_order_and_sum_to_one():
    p = reps_weights(np.array([3.0, 1.0, 2.0]), kl_bound=0.5)
    assert p.sum() == pytest.approx(1.0)
    assert p[1] > p[2] > p[0]
    assert np.allclose(reps_weights(np.ones(4)), 0.25)


def test_pi_bb_converges_on_a_quadratic():
    rng = np.random.default_rng(0)
    target = rng.uniform(-1, 1, 6)
    theta, sigma = np.zeros(6), 0.5
    for _ in range(80):
        eps = rng.standard_normal((16, 6)) * sigma
        costs = np.sum((theta + eps - target) ** 2, axis=1)
        theta = pi2_bb_update(theta, eps, costs, kl_bound=1.0)
        sigma *= 0.95
    assert np.sum((theta - target) ** 2) < 1e-2 * np.sum(target ** 2)


def test_per_time_step_pi2_converges_on_a_quadratic_tracking_cost():
    rng = np.random.default_rng(1)
    T, n = 60, 5
    centers = np.linspace(0, T - 1, n)
    g = np.exp(-0.5 * ((np.arange(T)[:, None] - centers) / 6.0) ** 2)
    g /= g.sum(axis=1, keepdims=True)
    y = g @ rng.uniform(-1, 1, n)  # a reachable trajectory
    theta, sigma = np.zeros(n), 0.4
    err0 = np.mean((g @ theta - y) ** 2)
    for _ in range(60):
        eps = rng.standard_normal((12, n)) * sigma
        costs = ((g @ (theta + eps).T).T - y) ** 2  # (K, T) per-step cost
        theta = pi2_time_update(theta, eps, costs, g, kl_bound=1.0)
        sigma *= 0.95
    assert np.mean((g @ theta - y) ** 2) < 0.02 * err0


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    """A small PMNN-100 bundle on synthetic data (no env episodes needed to train it)."""
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from feedback_models.data import SupervisedSet
    from feedback_models.pmnn import PMNN
    from feedback_models.policy import CouplingPolicy
    from feedback_models.training import TrainingConfig

    rng = np.random.default_rng(0)
    models = {}
    for prim in (2, 3):
        n = 400
        ds = rng.normal(0, 30, (n, 38))
        p = rng.uniform(0, 1, n)
        u = -rng.uniform(0, 2, n)
        c = (ds[:, :3].sum(1) * 0.05 * u)[:, None]
        m = PMNN(hidden=(8,), training=TrainingConfig(max_steps=50, eval_every=10), seed=prim)
        s = SupervisedSet(ds, p, u, c)
        m.fit(s, s)
        models[prim] = m
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    out = CouplingPolicy(models, env).save(tmp_path_factory.mktemp("b") / "bundle")
    env.close()
    return out


@pytest.fixture(scope="module")
def observations():
    """Observations of primitives 1-3 of one nominal episode (every 7th step)."""
    import gymnasium as gym

    import asm_envs  # noqa: F401

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    obs, _ = env.reset(seed=0, options={"roll_deg": 10.0})
    out, done, k = [], False, 0
    while not done:
        if k % 7 == 0:
            out.append(obs)
        obs, _, term, trunc, _ = env.step(np.zeros(1, np.float32))
        done, k = term or trunc, k + 1
    env.close()
    return np.stack(out)


def test_pmnn_actor_reproduces_the_coupling_policy_at_initialisation(bundle, observations):
    import gymnasium as gym
    from stable_baselines3 import PPO

    from baselines.ppo_pmnn import PMNNActorCriticPolicy
    from feedback_models.policy import CouplingPolicy

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    model = PPO(PMNNActorCriticPolicy, env, seed=0, device="cpu", n_steps=64, batch_size=32,
                policy_kwargs={"bundle": str(bundle)})
    ref = CouplingPolicy.load(bundle, env)
    expected = np.stack([ref(o) for o in observations])
    got, _ = model.predict(observations, deterministic=True)
    assert np.abs(expected).max() > 1e-3  # the PMNN is not trivially zero here
    # float64 head, float32 action: equal up to the float32 rounding of the action
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-7)
    # and the round trip back to a bundle is the same policy
    back = model.policy.to_coupling_policy(env)
    np.testing.assert_array_equal(np.stack([back(o) for o in observations]), expected)
    env.close()


def test_residual_is_zero_at_initialisation(bundle, observations):
    import gymnasium as gym
    from stable_baselines3 import SAC

    from baselines.residual_sac import ResidualPolicy, ResidualWrapper, zero_residual
    from feedback_models.policy import CouplingPolicy

    raw = gym.make("asm_envs/TiltBoardScraping-v2")
    base = CouplingPolicy.load(bundle, raw)
    env = ResidualWrapper(raw, base, alpha=0.3)
    model = SAC("MlpPolicy", env, seed=0, device="cpu", learning_starts=0)
    zero_residual(model)
    res, _ = model.predict(observations, deterministic=True)
    assert np.all(res == 0.0)
    pol = ResidualPolicy(base, model, 0.3)
    np.testing.assert_array_equal(np.stack([pol(o) for o in observations]),
                                  np.stack([base(o) for o in observations]))
    raw.close()


#: Actions drawn per observation by the initial-noise test: with ~20 observations the
#: measured std is within about 1 / sqrt(2 * 2000 * 20) = 0.1 % of the true one.
NOISE_SAMPLES = 2000
#: Residual SAC's initial action std may differ from PPO-PMNN's by this fraction. The two
#: are equal by construction up to sampling error and clipping at +-1 (none here); the
#: old initialisation (SAC's log_std layer at PyTorch's default) was ~2.4 times noisier.
NOISE_RTOL = 0.05


def _sampled_std(actions: np.ndarray, n_obs: int) -> float:
    """Mean over observations of the std of the actions sampled at each one."""
    return float(np.asarray(actions).reshape(NOISE_SAMPLES, n_obs).std(axis=0, ddof=1).mean())


def _residual_std(model, base_actions: np.ndarray, obs: np.ndarray, alpha: float) -> float:
    """Std of the combined action ``clip(base + alpha * residual)`` the env would receive."""
    from baselines.residual_sac import combine

    res, _ = model.predict(np.tile(obs, (NOISE_SAMPLES, 1)), deterministic=False)
    a = combine(base_actions[None], np.asarray(res).reshape(NOISE_SAMPLES, len(obs), 1),
                alpha)
    return _sampled_std(a, len(obs))


def test_residual_sac_starts_as_quiet_as_ppo_pmnn(bundle, observations):
    """Measured on the env's observations: actions sampled from both initial policies,
    built from the real hyperparameter file, have the same std about their mean."""
    import math

    import gymnasium as gym
    from stable_baselines3 import SAC

    from baselines.config import load_hyperparams, sb3_kwargs
    from baselines.ppo_pmnn import build_ppo_pmnn
    from baselines.residual_sac import ResidualWrapper, build_residual_sac, zero_residual
    from feedback_models.policy import CouplingPolicy

    obs = observations[::3]
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    ppo = build_ppo_pmnn(env, load_hyperparams("ppo_pmnn"), bundle, seed=0)
    acts, _ = ppo.predict(np.tile(obs, (NOISE_SAMPLES, 1)), deterministic=False)
    ppo_std = _sampled_std(acts, len(obs))
    assert ppo_std == pytest.approx(math.exp(-3.0), rel=NOISE_RTOL)  # its log_std_init

    hp = load_hyperparams("residual_sac")
    alpha = float(hp["method"]["alpha"])
    renv = ResidualWrapper(env, CouplingPolicy.load(bundle, env), alpha)
    base = np.stack([renv.base(o) for o in obs])
    assert np.abs(base).max() + 5 * ppo_std < 1.0  # no clipping: the stds compare as such
    sac_std = _residual_std(build_residual_sac(renv, hp, seed=0), base, obs, alpha)
    assert sac_std == pytest.approx(ppo_std, rel=NOISE_RTOL)

    # the old initialisation fails this test: log_std_init reached SAC, which ignores it
    kwargs = sb3_kwargs(hp)
    kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], "log_std_init": -3.0}
    old = SAC(hp["policy"], renv, seed=0, device="cpu", **kwargs)
    zero_residual(old)
    old_std = _residual_std(old, base, obs, alpha)
    assert old_std > (1 + 10 * NOISE_RTOL) * ppo_std
    env.close()


def test_an_ignored_sac_log_std_init_is_an_error(bundle):
    import gymnasium as gym

    from asm_envs.errors import ConfigError
    from baselines.config import load_hyperparams, merge
    from baselines.residual_sac import ResidualWrapper, build_residual_sac
    from feedback_models.policy import CouplingPolicy

    env = gym.make("asm_envs/TiltBoardScraping-v2")
    renv = ResidualWrapper(env, CouplingPolicy.load(bundle, env), 0.2)
    hp = merge(load_hyperparams("residual_sac"), {"policy_kwargs": {"log_std_init": -3.0}})
    with pytest.raises(ConfigError, match=r"log_std_init=-3\.0 has no effect.*use_sde"):
        build_residual_sac(renv, hp, seed=0)
    env.close()


def test_kernel_weights_policy_matches_the_episodic_env():
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from asm_envs.evaluation import rollout_policy
    from baselines.episodic import KernelWeightsPolicy

    # float32: the episodic env's action dtype, and what the searches hand both envs
    w = np.random.default_rng(3).uniform(-0.3, 0.3, 50).astype(np.float32)
    epi = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2")
    epi.reset(seed=5, options={"roll_deg": 7.5})
    _, _, _, _, info = epi.step(w)
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    rec = rollout_policy(env, KernelWeightsPolicy(w, env), tilt_deg=7.5, seed=5)
    # one class computes the actions in both envs, from the observation's phase, so the
    # episodes are the same bits on any machine (issue 20), not only close
    assert rec.paint_removed == info["paint_removed"]
    assert rec.episode_return == info["episode_return"]
    assert rec.steps == info["episode_length"]
    env.close()
    epi.close()


def test_bad_names_give_clear_errors():
    from baselines.config import get_preset, load_hyperparams
    from baselines.registry import get_method

    with pytest.raises(ValueError, match="is not a method; allowed"):
        get_method("dqn")
    with pytest.raises(ValueError, match="is not a preset; allowed"):
        get_preset("huge")
    with pytest.raises(ValueError, match="is not a method; allowed"):
        load_hyperparams("dqn")
    with pytest.raises(ValueError, match="no such file"):
        load_hyperparams("ppo", "/nonexistent.yml")


def test_every_method_has_hyperparameters_and_a_budget_in_every_preset():
    from baselines.config import PRESETS, load_hyperparams
    from baselines.registry import METHODS

    for m in METHODS:
        hp = load_hyperparams(m)
        assert {"env_id", "n_timesteps", "method", "policy_kwargs"} <= set(hp)
        for p in PRESETS.values():
            assert m in p.budgets, (p.name, m)


def test_the_override_file_merges_over_the_rows(tmp_path):
    """``hyperparams.yml`` (or ``--hyperparams``) is an RL-Zoo-format override file: an
    entry is merged over the method's row (``method`` and ``policy_kwargs`` key by key),
    the methods it does not name keep their rows, and the shipped file overrides nothing."""
    from baselines.config import DEFAULT_HYPERPARAMS, load_hyperparams, read_overrides
    from baselines.registry import get_method

    assert read_overrides(DEFAULT_HYPERPARAMS) == {}
    row = get_method("ppo").hyperparams
    assert load_hyperparams("ppo") == {**row, "method": {}}
    hp = tmp_path / "hp.yml"
    hp.write_text("ppo:\n  learning_rate: 1.0e-4\n  policy_kwargs: {net_arch: [8]}\n"
                  "cmaes:\n  method: {popsize: 2}\n")
    ppo = load_hyperparams("ppo", hp)
    assert ppo["learning_rate"] == 1e-4 and ppo["n_steps"] == row["n_steps"]
    assert ppo["policy_kwargs"] == {"net_arch": [8], "log_std_init": -1.0}
    assert load_hyperparams("cmaes", hp)["method"] == {"sigma0": 0.2, "popsize": 2}
    assert load_hyperparams("sac", hp) == load_hyperparams("sac")
    assert get_method("ppo").hyperparams["learning_rate"] == 3e-4  # the row is untouched
    hp.write_text("dqn: {n_timesteps: 3}\n")
    with pytest.raises(ValueError, match="not methods; allowed"):
        load_hyperparams("ppo", hp)
