"""Gymnasium / SB3 API conformance of every registered id, registration, spaces, errors."""

from __future__ import annotations

import copy
import inspect
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import asm_envs
from asm_envs.envs import TiltBoardScrapingEnv

MAIN = "asm_envs/TiltBoardScraping-v2"
INFO_KEYS = {"roll_misalignment_deg", "paint_removed", "flat_contact", "tilt_deg", "primitive",
             "is_success", "reward_paint", "reward_flat_contact", "reward_misalignment",
             "reward_action", "sim_unstable", "action_clipped"}


@pytest.fixture(scope="module")
def env():
    e = gym.make(MAIN)
    yield e
    e.close()


@pytest.mark.parametrize("env_id", asm_envs.ENV_IDS)
def test_checkers_pass_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        e = gym.make(env_id)
        gym_check_env(e.unwrapped, skip_render_check=True)
        sb3_check_env(e.unwrapped)
        e.close()


@pytest.mark.parametrize("env_id", asm_envs.ENV_IDS[:2])
def test_dict_observation_mode_passes_checkers(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = gym.make(env_id, obs_mode="dict")
        gym_check_env(e.unwrapped, skip_render_check=True)
        sb3_check_env(e.unwrapped)
    obs, _ = e.reset(seed=0)
    assert set(obs) == {"dS", "phase", "primitive", "tactile", "pose", "wrench", "time"}
    flat = gym.make(env_id)
    fobs, _ = flat.reset(seed=0)
    np.testing.assert_array_equal(obs["dS"], fobs[:38])
    np.testing.assert_array_equal(obs["phase"], fobs[38:40])


def test_registration_in_a_fresh_interpreter():
    """gym.make("asm_envs:...") imports the module itself; importing it stays cheap."""
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'asm_envs' not in sys.modules\n"
        "env = gym.make('asm_envs:asm_envs/TiltBoardScraping-v2')\n"
        "obs, info = env.reset(seed=0)\n"
        "print(obs.shape, env.spec.id)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "(43,) asm_envs/TiltBoardScraping-v2" in out
    code = ("import sys, asm_envs, gymnasium as gym\n"
            "gym.register_envs(asm_envs)\n"
            "heavy = [m for m in sys.modules if m.split('.')[0] in ('torch', 'mujoco')"
            " or m.startswith(('asm_envs.envs', 'asm_envs.sim'))]\n"
            "assert not heavy, heavy\n"
            "assert all(i in gym.registry for i in asm_envs.ENV_IDS)\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_spaces_and_metadata(env):
    u = env.unwrapped
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    assert env.observation_space.shape == (43,) and env.observation_space.dtype == np.float32
    assert env.metadata["render_fps"] == 100 == round(1 / u.dt)
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"}
    for coupling, n in (("orientation", 3), ("pose", 6)):
        assert gym.make(MAIN, coupling=coupling).action_space.shape == (n,)
    ep = gym.make("asm_envs/TiltBoardScrapingEpisodic-v2")
    assert ep.action_space.shape == (2 * 25,)


def test_reset_observation_and_info(env):
    obs, info = env.reset(seed=3, options={"roll_deg": 7.5, "pitch_deg": 0.0})
    assert env.observation_space.contains(obs)
    assert obs[38] == 1.0 and obs[39] == 0.0  # p = 1, u = 0 at the start
    np.testing.assert_array_equal(obs[40:], [1, 0, 0])
    assert INFO_KEYS <= set(info) and info["tilt_deg"] == 7.5
    # obs is dS / tactile_scale of the sim's counts against S_expected
    u = env.unwrapped
    expect = (u.sim.tactile - u.skill.expected_tactile(1)[0]) / u.tactile_scale
    np.testing.assert_allclose(obs[:38], expect, rtol=1e-6)
    ds, p, uu, prim = u.decode_observation(obs)
    np.testing.assert_allclose(ds, u.sim.tactile - u.skill.expected_tactile(1)[0], atol=1e-3)
    assert (p, uu, prim) == (1.0, 0.0, 1)
    # the action <-> coupling-term mapping is the documented scale
    np.testing.assert_allclose(u.coupling_from_action([0.5]), [0, 0, 0, 0, 30.0, 0])
    np.testing.assert_allclose(u.action_from_coupling([0, 0, 0, 0, 30.0, 0]), [0.5])


def test_bad_kwargs_are_rejected_with_clear_messages():
    cases = [
        (dict(roll_range_deg=(0.0, 25.0)), r"roll_range_deg.*\[-20.0, 20.0\]"),
        (dict(tilt_distribution="discrete", settings_deg=(5.0, -30.0)), r"settings_deg.*-30"),
        (dict(coupling="yaw"), r"coupling='yaw'.*'roll', 'orientation', 'pose'"),
        (dict(obs_mode="pixels"), r"obs_mode='pixels'.*'flat', 'dict'"),
        (dict(tilt_distribution="normal"), r"tilt_distribution='normal'"),
        (dict(episode_primitives=(1, 3)), r"episode_primitives.*contiguous"),
        (dict(coupled_primitives=(4,)), r"coupled_primitives"),
        (dict(tactile_scale=0.0), r"tactile_scale=0.0.*\[0.001"),
        (dict(misalignment_cost_weight=-1.0), r"misalignment_cost_weight=-1.0"),
        (dict(render_mode="video"), r"render_mode='video'"),
        (dict(skill=42), r"skill=42"),
    ]
    for kwargs, pattern in cases:
        with pytest.raises(ValueError, match=pattern):
            TiltBoardScrapingEnv(**kwargs)
    e = TiltBoardScrapingEnv()
    with pytest.raises(ValueError, match=r"roll_deg.*\[-20.0, 20.0\]"):
        e.reset(seed=0, options={"roll_deg": 21.0})
    with pytest.raises(ValueError, match="unknown keys"):
        e.reset(seed=0, options={"yaw_deg": 1.0})


def test_actions_nan_raises_clipping_counted(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))
    _, _, _, _, info = env.step(np.array([3.0], dtype=np.float32))
    assert info["action_clipped"] == 1 and info["action_clipped_total"] == 1
    _, _, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    assert info["action_clipped"] == 0 and info["action_clipped_total"] == 1


def _same_info(x: dict, y: dict) -> None:
    """Equal infos (``coupling`` and ``dS`` are arrays, so ``==`` cannot compare them)."""
    assert x.keys() == y.keys()
    for key in x:
        np.testing.assert_array_equal(x[key], y[key])


def test_seeded_determinism():
    a, b = gym.make(MAIN), gym.make(MAIN)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, size=(300, 1)).astype(np.float32)
    oa, ia = a.reset(seed=11)
    ob, ib = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    _same_info(ia, ib)
    for act in acts:
        ra = a.step(act)
        rb = b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
        _same_info(ra[4], rb[4])
    oc, ic = b.reset(seed=12)
    assert ic["tilt_deg"] != ia["tilt_deg"]  # the tilt is drawn from the seed
    assert 0.0 <= ic["tilt_deg"] <= 10.0


def test_pickle_round_trip(env):
    clone = pickle.loads(pickle.dumps(env))
    assert clone.spec.id == MAIN and clone.unwrapped.spec.id == MAIN
    o1, _ = env.reset(seed=5)
    o2, _ = clone.reset(seed=5)
    np.testing.assert_array_equal(o1, o2)
    for _ in range(20):
        r1, r2 = env.step(np.array([0.3], np.float32)), clone.step(np.array([0.3], np.float32))
        np.testing.assert_array_equal(r1[0], r2[0])
        assert r1[1] == r2[1]


@pytest.mark.parametrize(("env_id", "kwargs"), [
    (MAIN, dict(coupling="orientation", roll_range_deg=(2.0, 6.0), obs_mode="dict",
                tactile_scale=50.0, render_mode="rgb_array", width=32, height=24)),
    ("asm_envs/TiltBoardScrapingEpisodic-v2",
     dict(phase_velocity_modulated=True, episode_primitives=(3,), coupled_primitives=(3,))),
])
def test_pickle_and_deepcopy_rebuild_from_the_kwargs(env_id, kwargs):
    """EzPickle: a copy is rebuilt with the same kwargs and spec, and behaves the same."""
    e = gym.make(env_id, **kwargs)
    u = e.unwrapped
    assert u._ezpickle_args == () and {k: u._ezpickle_kwargs[k] for k in kwargs} == kwargs
    o_ref, i_ref = e.reset(seed=9)
    e.step(e.action_space.sample())  # the copies do not carry the episode state
    for clone in (pickle.loads(pickle.dumps(e)), pickle.loads(pickle.dumps(u)),
                  copy.deepcopy(e), copy.deepcopy(u)):
        c = clone.unwrapped
        assert type(c) is type(u) and c is not u
        assert getattr(c, "inner", c).sim is not getattr(u, "inner", u).sim
        assert c._ezpickle_kwargs == u._ezpickle_kwargs
        assert c.spec == u.spec and c.spec.kwargs == u.spec.kwargs
        assert c.render_mode == u.render_mode
        obs, info = clone.reset(seed=9)
        if isinstance(obs, dict):
            assert obs.keys() == o_ref.keys()
            for key in obs:
                np.testing.assert_array_equal(obs[key], o_ref[key])
        else:
            np.testing.assert_array_equal(obs, o_ref)
        assert info.keys() == i_ref.keys()
        for key in info:  # info["coupling"] and info["dS"] are arrays
            np.testing.assert_array_equal(info[key], i_ref[key])
        clone.close()
    e.close()


def test_ezpickle_records_every_constructor_keyword():
    """The kwargs EzPickle stores are the whole signature (nothing lost on unpickling)."""
    e = TiltBoardScrapingEnv()
    params = set(inspect.signature(TiltBoardScrapingEnv.__init__).parameters) - {"self"}
    assert set(e._ezpickle_kwargs) == params
    assert e._ezpickle_kwargs == {
        name: p.default for name, p in inspect.signature(TiltBoardScrapingEnv.__init__)
        .parameters.items() if name != "self"}
    e.close()


def test_async_vector_env():
    venv = gym.make_vec(MAIN, 4, vectorization_mode="async")
    try:
        obs, info = venv.reset(seed=0)
        assert obs.shape == (4, 43) and obs.dtype == np.float32
        assert len(set(info["tilt_deg"].tolist())) == 4  # independent draws
        for _ in range(5):
            obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
        assert rew.shape == (4,) and not term.any() and not trunc.any()
    finally:
        venv.close()


def test_blow_up_truncates_instead_of_raising():
    e = TiltBoardScrapingEnv()
    e.reset(seed=0)
    for _ in range(3):
        e.step(np.zeros(1, np.float32))
    e.sim.sim_unstable = True  # what the simulator reports on a divergence
    obs, reward, term, trunc, info = e.step(np.zeros(1, np.float32))
    assert trunc and not term and info["sim_unstable"] and not info["is_success"]
    assert np.isfinite(reward) and e.observation_space.contains(obs)
    with pytest.raises(RuntimeError, match="reset"):
        e.step(np.zeros(1, np.float32))
    obs, info = e.reset(seed=1)
    assert not info["sim_unstable"]


def test_reward_weights_scale_their_terms():
    base = TiltBoardScrapingEnv(episode_primitives=(2,))
    heavy = TiltBoardScrapingEnv(episode_primitives=(2,), misalignment_cost_weight=1.0,
                                 flat_contact_reward_weight=0.0, action_cost_weight=0.5)
    act = np.array([0.4], np.float32)
    base.reset(seed=4, options={"roll_deg": 6.0})
    heavy.reset(seed=4, options={"roll_deg": 6.0})
    for _ in range(30):
        rb, ib = base.step(act)[1::3]
        rh, ih = heavy.step(act)[1::3]
    assert ih["reward_misalignment"] == pytest.approx(5.0 * ib["reward_misalignment"])
    assert ih["reward_flat_contact"] == 0.0
    assert ih["reward_action"] == pytest.approx(5.0 * ib["reward_action"])
    assert ib["reward_action"] == pytest.approx(-0.1 * 0.4**2 * 0.01, rel=1e-6)
    assert ih["reward_paint"] == ib["reward_paint"]


def test_discrete_tilt_distribution():
    e = TiltBoardScrapingEnv(tilt_distribution="discrete", settings_deg=(2.5, 7.5),
                             pitch_range_deg=(-1.0, 1.0))
    seen = {e.reset(seed=s)[1]["tilt_deg"] for s in range(8)}
    assert seen == {2.5, 7.5}
    _, info = e.reset(seed=0, options={"roll_deg": -3.0, "pitch_deg": 0.5})
    assert (info["tilt_deg"], info["pitch_deg"]) == (-3.0, 0.5)
    assert abs(e.reset(seed=3)[1]["pitch_deg"]) <= 1.0
