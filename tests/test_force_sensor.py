"""A second, trivial tactile sensor (4 force channels) runs through the whole chain.

``SimConfig(tactile=ForceSensorConfig())`` chooses :class:`FingertipForceSensor`; its
channel count (4, not the BioTac's 38) must flow to the simulator's samples, the skill's
``S_expected`` (fitted for it with ``asm_envs.demos.build_skill``), the env's spaces
(``gym.make``), a collected dataset (``asm_envs.datasets.collect_dataset``) and a feedback
model's training (a PMNN on a tiny budget), which then drives the env.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.constants import ADC_MAX_COUNTS
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import load_dataset
from asm_envs.demos import build_skill
from asm_envs.envs.task import ScrapingTask
from asm_envs.sim import ForceSensorConfig, ScrapingSim, SimConfig, TactileSensor
from asm_envs.sim.force_sensor import FingertipForceSensor
from asm_envs.sim.sensor import BioTacSensor, build_sensor, register_sensor

N = 4  # channels of the force sensor with two fingers


@pytest.fixture(scope="module")
def config() -> SimConfig:
    return SimConfig(tactile=ForceSensorConfig())


@pytest.fixture(scope="module")
def skill(config):
    # the skill takes its sensor-trace DMP's size from the traces: no constant to patch
    return build_skill(seed=0, n_demos=3, n_unrolls=2, progress=False, sim=ScrapingSim(config))


def test_the_config_chooses_the_sensor(config):
    sim = ScrapingSim(config)
    assert isinstance(sim.tactile_model, FingertipForceSensor)
    assert isinstance(sim.tactile_model, TactileSensor)
    assert isinstance(ScrapingSim().tactile_model, BioTacSensor)
    assert isinstance(ScrapingSim().tactile_model, TactileSensor)
    assert sim.tactile_model.channel_names == ("f0_normal", "f0_shear", "f1_normal",
                                               "f1_shear")
    sim.reset(seed=0)
    assert sim.tactile.shape == (N,) and sim.tactile.dtype == np.int32
    # the grip presses each finger with about 6 N: normal counts well above the offset
    off = config.tactile.offset_counts
    assert np.all(sim.tactile[[0, 2]] > off + 300) and np.all(sim.tactile <= ADC_MAX_COUNTS)


def test_an_unregistered_config_is_refused():
    with pytest.raises(ValueError, match="registered sensor config"):
        SimConfig(tactile=object())
    with pytest.raises(ValueError, match="shear_axis"):
        ForceSensorConfig(shear_axis=3)


def test_a_registered_subclass_builds_its_base_sensor():
    class Tuned(ForceSensorConfig):
        pass

    sensor = build_sensor(Tuned(noise_std_counts=0.0), np.zeros((2, 3)), np.zeros((2, 3)))
    assert isinstance(sensor, FingertipForceSensor) and sensor.n_channels == N
    with pytest.raises(ValueError, match="config_type"):
        register_sensor("not a type", print)  # type: ignore[arg-type]


def test_the_skill_and_the_env_take_the_sensor_s_channels(config, skill):
    assert skill.expected_tactile(2).shape[1] == N
    env = gym.make("asm_envs/TiltBoardScraping-v2", skill=skill, sim_config=config)
    assert env.observation_space.shape == (N + 5,)
    assert isinstance(env.unwrapped.task, ScrapingTask) and env.unwrapped.task.n_channels == N
    obs, info = env.reset(seed=0, options={"roll_deg": 5.0})
    assert obs.shape == (N + 5,) and info["dS"].shape == (N,)
    done, n = False, 0
    while not done:
        obs, r, term, trunc, info = env.step(np.zeros(1, np.float32))
        assert env.observation_space.contains(obs)
        n += 1
        done = term or trunc
    assert term and not info["sim_unstable"] and n > 900
    env.close()
    dict_env = gym.make("asm_envs/TiltBoardScraping-v2", skill=skill, sim_config=config,
                        obs_mode="dict")
    obs, _ = dict_env.reset(seed=0)
    assert obs["dS"].shape == obs["tactile"].shape == (N,)
    dict_env.close()


def test_a_skill_of_another_sensor_is_refused(config, skill):
    with pytest.raises(ValueError, match="channels"):
        gym.make("asm_envs/TiltBoardScraping-v2", skill=skill)  # BioTac sim, 4-ch skill
    with pytest.raises(ValueError, match="channels"):
        gym.make("asm_envs/TiltBoardScraping-v2", sim_config=config)  # 38-ch skill


@pytest.mark.slow
def test_dataset_and_pmnn_training_with_the_force_sensor(config, skill, tmp_path):
    from feedback_models import PMNN, CouplingPolicy, SupervisedSet, TrainingConfig

    path = collect_dataset(tmp_path / "ds", settings_deg=(5.0, 10.0), demos_per_setting=1,
                           seed=0, skill=skill, sim=ScrapingSim(config), progress=False,
                           backend="serial")
    ds = load_dataset(path)
    assert all(d.raw["tactile"].shape[1] == N for d in ds.demos)
    assert ds.metadata["simulator"]["config"]["tactile"]["sensor"] == "fingertip_force"
    models = {}
    for prim in (2, 3):
        rows = ds.primitive(prim)
        assert rows.dS.shape[1] == N
        data = SupervisedSet(rows.dS, rows.p, rows.u, rows.C[:, 1:2])
        model = PMNN(hidden=(8,), n_phase=10,
                     training=TrainingConfig(max_steps=20, eval_every=10, patience=5),
                     seed=0)
        model.fit(data, data)
        models[prim] = model
    env = gym.make("asm_envs/TiltBoardScraping-v2", skill=skill, sim_config=config)
    policy = CouplingPolicy(models, env)
    obs, info = env.reset(seed=1, options={"roll_deg": 5.0})
    done = False
    while not done:
        a = policy(obs, info)
        assert a.shape == (1,) and np.isfinite(a).all()
        obs, r, term, trunc, info = env.step(a)
        done = term or trunc
    assert term and not info["sim_unstable"]
    env.close()
