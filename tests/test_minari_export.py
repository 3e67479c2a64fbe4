"""The Minari export of corrected demos: loads, and its spaces and data match the env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import asm_envs  # noqa: F401
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import ROLL_AXIS, load_dataset
from asm_envs.datasets.minari_export import demo_episode, export_minari
from asm_envs.skills import load_default_skill

minari = pytest.importorskip("minari")


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("mds")
    return collect_dataset(out, settings_deg=(5.0, 10.0), demos_per_setting=2, seed=4,
                           skill=load_default_skill(), progress=False)


def test_export_loads_with_matching_spaces(small_dataset, tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    name = export_minari(small_dataset, "asm_envs/scraping/test-v0")
    ds = minari.load_dataset(name)
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    assert ds.total_episodes == 4
    assert ds.observation_space == env.observation_space
    assert ds.action_space == env.action_space
    for ep in ds.iterate_episodes():
        assert ep.observations.shape[0] == ep.actions.shape[0] + 1
        assert all(env.observation_space.contains(o) for o in ep.observations)
        assert all(env.action_space.contains(a) for a in ep.actions)
        assert ep.terminations[-1] and not ep.truncations.any()
    env.close()


def test_episode_uses_the_env_observation_and_action_functions(small_dataset):
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    base = env.unwrapped
    demo = load_dataset(small_dataset).demos[-1]
    ep = demo_episode(base, demo)
    seg = demo.raw["segments"]
    # The first step of primitive 3 (a tactile sample, since boundaries land on them).
    j = seg[2] // 3
    want = base.observation_from_tactile(demo.raw["tactile"][j], 3, 0)
    np.testing.assert_array_equal(ep["observations"][j], want)
    np.testing.assert_allclose(ep["observations"][j][38:40], (1.0, 0.0))
    c = np.zeros(6)
    c[3 + ROLL_AXIS] = demo.primitives[3].C_target[0, ROLL_AXIS]
    np.testing.assert_allclose(ep["actions"][j], np.clip(base.action_from_coupling(c), -1, 1))
    # Primitive 1 is not coupled: the demo's action there is the nominal plan's, zero.
    assert np.all(ep["actions"][: seg[1] // 3] == 0)
    assert np.isfinite(ep["rewards"]).all() and ep["rewards"].sum() > 0
    env.close()
