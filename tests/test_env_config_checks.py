"""Configuration checks of the envs and the simulator (issue 14, failure 8 and item 6).

Every case of failure 8 was accepted (and gave inf observations or silently other
primitives) or failed cryptically (``AttributeError``, ``ZeroDivisionError``, an error
inside ``dict()``). Each now raises :class:`asm_envs.errors.ConfigError` (a
``ValueError``) in the one format ``"{name}={value!r} ...; allowed: {allowed}"``.

The property test draws kwargs from wide ranges (NaN, inf, zero, negative, huge, wrong
types): the env either raises that error at construction, or runs 50 steps with finite
observations.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from asm_envs.envs import TiltBoardScrapingEnv
from asm_envs.errors import ConfigError
from asm_envs.sim import ForceControlConfig, RollControlConfig, SceneConfig, SimConfig
from asm_envs.sim.tactile import TactileConfig
from asm_envs.skills import load_default_skill

SKILL = load_default_skill()  # shared: building an env then costs ~15 ms, not a file load
NAN = float("nan")
#: The one message format of asm_envs._checks.
FORMAT = re.compile(r"^[\w.\[\]' ]+=.+ (is out of range|is not supported|is not a number|"
                    r"is not an integer|is not a tuple of primitives|is not numeric|"
                    r"has unknown keys .*|is not a \(low, high\) pair); allowed: .+", re.S)


def _env(**kwargs: Any) -> TiltBoardScrapingEnv:
    return TiltBoardScrapingEnv(skill=SKILL, **kwargs)


def _assert_names(exc: pytest.ExceptionInfo[ConfigError], name: str, value: Any) -> None:
    text = str(exc.value)
    assert FORMAT.match(text), text
    assert text.startswith(f"{name}={value!r}"), text


# ---------------------------------------------------------------------------- failure 8
@pytest.mark.parametrize(("kwargs", "name", "value"), [
    (dict(tactile_scale=1e-300), "tactile_scale", 1e-300),  # gave inf observations
    (dict(episode_primitives="3"), "episode_primitives", "3"),  # became (3,)
    (dict(episode_primitives=(2.7,)), "episode_primitives", (2.7,)),  # became (2,)
    (dict(coupled_primitives="23"), "coupled_primitives", "23"),  # became (2, 3)
    (dict(sim_config={"control_hz": 300.0}), "sim_config", {"control_hz": 300.0}),
    (dict(orientation_scale=1e4), "orientation_scale", 1e4),  # lost the tool (failure 5)
    (dict(roll_range_deg=("0", "5")), "roll_range_deg", "0"),  # strings were parsed
    (dict(width=64.0), "width", 64.0),
])
def test_env_kwargs_of_failure_8_are_rejected(kwargs: dict, name: str, value: Any) -> None:
    with pytest.raises(ConfigError) as exc:
        _env(**kwargs)
    _assert_names(exc, name, value)


@pytest.mark.parametrize(("build", "name", "value"), [
    (lambda: SimConfig(edge_load_threshold=NAN), "edge_load_threshold", NAN),
    (lambda: SceneConfig(board_friction=NAN), "board_friction", NAN),
    (lambda: SimConfig(settle_time=-1), "settle_time", -1),
    (lambda: SimConfig(control_hz=0), "control_hz", 0),  # was ZeroDivisionError
    (lambda: SceneConfig(hand_kp_lin=0), "hand_kp_lin", 0),  # was ZeroDivisionError
    (lambda: SimConfig(scene={"timestep": 0.001}), "scene", {"timestep": 0.001}),
    (lambda: SceneConfig(n_edge=10**6), "n_edge", 10**6),  # a million-geom model
    (lambda: SceneConfig(edge_solimp=(0.9, 0.95)), "edge_solimp", (0.9, 0.95)),
    (lambda: SimConfig(paint_length=1e6), "paint_length", 1e6),  # a 1e9-cell grid
    (lambda: TactileConfig(normal_gain=math.inf), "normal_gain", math.inf),
    (lambda: ForceControlConfig(kp=math.inf), "kp", math.inf),
    (lambda: RollControlConfig(target_torque=NAN), "target_torque", NAN),
])
def test_sim_config_fields_of_failure_8_are_rejected(build, name: str, value: Any) -> None:
    with pytest.raises(ConfigError) as exc:
        build()
    text = str(exc.value)
    assert FORMAT.match(text), text
    # NaN's repr is "nan"; the message shows the value as the user passed it
    assert text.startswith(f"{name}={value!r}"), text


def test_sim_config_in_an_env_is_checked_against_the_skill() -> None:
    """A valid SimConfig whose control rate is not the skill's names the field."""
    with pytest.raises(ConfigError) as exc:
        _env(sim_config=SimConfig(control_hz=600.0))
    _assert_names(exc, "sim_config.control_hz", 600.0)
    assert "300 Hz" in str(exc.value)
    env = _env(sim_config=SimConfig(settle_time=0.5, edge_load_threshold=0.02))
    assert env.sim.config.settle_time == 0.5
    env.close()


def test_reset_options_and_actions_are_checked() -> None:
    env = _env(episode_primitives=(2,))
    with pytest.raises(ConfigError) as exc:
        env.reset(seed=0, options="roll_deg")  # failed inside dict()
    _assert_names(exc, "options", "roll_deg")
    with pytest.raises(ConfigError, match=r"options=.*has unknown keys \['yaw_deg'\]"):
        env.reset(seed=0, options={"yaw_deg": 1.0})
    env.reset(seed=0)
    # a string action was parsed as the number 0.5
    for bad in ("0.5", ["0.5"], np.array([0.5 + 1j]), np.array(["0.5"], dtype=object)):
        with pytest.raises(ConfigError, match=r"^action=.* is not numeric; allowed: numbers"):
            env.step(bad)
    with pytest.raises(ConfigError, match=r"action.shape=\(2,\) is out of range"):
        env.step([0.1, 0.2])
    # what Box(-1, 1, (1,), float32).contains can cast is accepted: floats, ints, bools
    for ok in (np.array([0.5], np.float32), [0.5], np.array([1], np.int64),
               np.array([True]), 0.25):
        env.step(ok)
    env.close()


# ---------------------------------------------------------------------------- property
def _wide(default: float) -> st.SearchStrategy[Any]:
    """Mostly near ``default`` (6 decades), else any float (NaN, inf, huge), or junk."""
    near = st.floats(-3.0, 3.0).map(lambda e: default * 10.0**e)
    return st.one_of(
        near, near, near,
        st.floats(),
        near.map(lambda v: -v),
        st.sampled_from([0, -1, 1e-300, 1e300, True, "1", None, (1.0,)]),
    )


_PRIMS = [(1, 2, 3), (2,), (3,), (2, 3), (1, 2), (), "3", "23", (2.7,), (1, 3), (3, 2),
          [2, 3], (0,), (4,), 3, (True,)]
_TILT = st.tuples(_wide(5.0), _wide(10.0)) | st.sampled_from([(0.0, 10.0), (-20.0, 20.0)])
#: Env kwargs, then ``sim.`` (SimConfig) and ``scene.`` (SceneConfig) fields.
KWARGS: dict[str, st.SearchStrategy[Any]] = {
    "tactile_scale": _wide(100.0),
    "orientation_scale": _wide(60.0),
    "position_scale": _wide(1.0),
    "paint_reward_weight": _wide(10.0),
    "misalignment_cost_weight": _wide(0.2),
    "action_cost_weight": _wide(0.1),
    "success_paint_fraction": _wide(0.9),
    "success_misalignment_deg": _wide(1.0),
    "tool_lost_mm": _wide(20.0),
    "episode_primitives": st.sampled_from(_PRIMS),
    "coupled_primitives": st.sampled_from(_PRIMS),
    "coupling": st.sampled_from(["roll", "orientation", "pose", "yaw", 4]),
    "obs_mode": st.sampled_from(["flat", "dict", "pixels"]),
    "roll_range_deg": _TILT,
    "pitch_range_deg": _TILT,
    "sim.control_hz": st.sampled_from([300.0, 300, 600.0, 0, -300.0, 450.0, NAN, math.inf]),
    "sim.settle_time": _wide(1.0),
    "sim.edge_load_threshold": _wide(0.01),
    "scene.board_friction": _wide(0.3),
    "scene.hand_kp_lin": _wide(3000.0),
    "scene.hand_kp_rot": _wide(30.0),
    "scene.grip_force": _wide(6.0),
}
#: 1-3 of the kwargs (few at a time, so most draws test one bad value, not the first).
DRAWS = st.lists(st.sampled_from(sorted(KWARGS)), min_size=1, max_size=3, unique=True
                 ).flatmap(lambda keys: st.fixed_dictionaries({k: KWARGS[k] for k in keys}))


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(drawn=DRAWS)
def test_any_kwargs_raise_the_config_error_or_run_finite(drawn: dict[str, Any]) -> None:
    env_kw = {k: v for k, v in drawn.items() if "." not in k}
    sim_kw = {k[4:]: v for k, v in drawn.items() if k.startswith("sim.")}
    scene_kw = {k[6:]: v for k, v in drawn.items() if k.startswith("scene.")}
    try:
        sim_config = None
        if sim_kw or scene_kw:
            sim_config = SimConfig(scene=SceneConfig(**scene_kw), **sim_kw)
        env = _env(sim_config=sim_config, **env_kw)
    except ValueError as exc:
        assert isinstance(exc, ConfigError), repr(exc)
        assert FORMAT.match(str(exc)), str(exc)
        event("rejected at construction")
        return
    event("built and ran")
    rng = np.random.default_rng(0)
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(50):
            assert _finite(obs)
            action = rng.uniform(-1.5, 1.5, env.action_space.shape).astype(np.float32)
            obs, reward, terminated, truncated, _ = env.step(action)
            assert math.isfinite(reward)
            if terminated or truncated:
                obs, _ = env.reset(seed=1)
        assert _finite(obs)
    finally:
        env.close()


def _finite(obs: Any) -> bool:
    if isinstance(obs, dict):
        return all(bool(np.isfinite(v).all()) for v in obs.values())
    return bool(np.isfinite(obs).all())
