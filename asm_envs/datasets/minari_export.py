"""Export a corrected-demo dataset as a Minari dataset for ``TiltBoardScraping-v2``.

Each corrected demo becomes one episode at the env's 100 Hz step rate:

* observations come from the env's own observation function
  (:meth:`ScrapingTask.observation_from_tactile`, the env's task) applied to the demo's
  recorded tactile counts, so they are exactly what the env would have shown the agent;
  in a dataset collected with sessions, whose ``dS`` is the deviation from each demo's
  own session's ``S_expected`` (metadata ``session_randomization["dS_reference"]``), the
  observation's ``dS`` is the demo's recorded one, as the env with ``randomize_sessions``
  shows it;
* actions are the demo's ``C_target`` in the env's normalised action units
  (:meth:`ScrapingTask.action_from_coupling`), zero in uncoupled primitives, and
  clipped to the action space (the count of clipped entries is in the episode metadata);
* rewards come from the task's reward function (:meth:`ScrapingTask.reward_terms`)
  applied to the recorded contact and paint metrics.

The conversions need no simulator (:class:`~asm_envs.envs.task.ScrapingTask`); the env is
made only for Minari's record of the environment.

Minari stores datasets under ``$MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from asm_envs._checks import require
from asm_envs.datasets.hdf5 import DemoRecord, load_dataset
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.envs.task import ScrapingTask, task_of
from asm_envs.skills import SkillMemory

ENV_ID = "asm_envs/TiltBoardScraping-v2"


def demo_episode(env: ScrapingTask | Any, demo: DemoRecord, tactile_every: int = 3, *,
                 recorded_ds: bool = False) -> dict[str, Any]:
    """Observations (T+1), actions (T), rewards (T) of one demo in the env's units.

    Parameters
    ----------
    env : ScrapingTask, or a TiltBoardScrapingEnv (or a wrapper of it)
        The task (flat observations) whose functions define the spaces, or an env whose
        task it is.
    demo : DemoRecord
        A corrected demo with supervised pairs.
    tactile_every : int
        Pose samples per tactile sample (300 Hz / 100 Hz).
    recorded_ds : bool
        Put the demo's recorded ``dS`` (its pairs, in order) in the observations instead of
        the counts minus the task's ``S_expected``: for a demo of its own session, whose
        ``dS`` was taken against that session's ``S_expected``. Default False.

    Returns
    -------
    dict
        ``observations`` (T+1, 43) float32, ``actions`` (T, n) float32, ``rewards`` (T,),
        ``n_clipped`` (int).
    """
    task = task_of(env)
    seg = np.asarray(demo.raw["segments"], dtype=np.int64)
    tactile = np.asarray(demo.raw["tactile"])
    metrics = np.asarray(demo.raw["metrics"])
    m = tactile.shape[0]
    k = np.arange(m) * tactile_every  # pose sample of each tactile sample
    prim = np.searchsorted(seg[1:3], k, side="right") + 1
    start = seg[prim - 1]
    sample = (k - start) // tactile_every
    obs = np.stack([
        task.observation_from_tactile(tactile[j], int(prim[j]), int(sample[j]))
        for j in range(m)
    ])
    if recorded_ds:
        # every tactile sample is a pair of exactly one primitive, in time order
        ds = np.concatenate([demo.primitives[i].dS for i in (1, 2, 3)])
        require("demo dS rows", ds.shape, ds.shape == (m, task.n_channels),
                f"one pair per tactile sample ({m}, {task.n_channels})")
        obs[:, :task.n_channels] = ds / task.tactile_scale
    n_act = int(np.prod(task.action_space.shape or ()))  # a Box: its shape is never None
    actions = np.zeros((m - 1, n_act), dtype=np.float32)
    for i in (2, 3):
        if i not in task.coupled_primitives:
            continue
        pairs = demo.primitives[i]
        rows = np.flatnonzero(prim[: m - 1] == i)
        coupling = np.zeros((len(rows), 6))
        coupling[:, 3:] = pairs.C_target[sample[rows]]
        actions[rows] = np.stack([task.action_from_coupling(c) for c in coupling])
    clipped = np.clip(actions, -1.0, 1.0)
    n_clipped = int(np.count_nonzero(clipped != actions))
    col = {name: METRIC_NAMES.index(name) for name in METRIC_NAMES}
    # The reward of step j uses the state reached after it: pose sample k[j + 1].
    after = np.minimum(k[1:], metrics.shape[0] - 1)
    paint = metrics[:, col["paint_removed"]]
    rewards = np.array([
        sum(task.reward_terms(
            paint_delta=float(paint[after[j]] - paint[k[j]]),
            flat_contact=float(metrics[after[j], col["flat_contact_fraction"]]),
            misalignment_deg=float(metrics[after[j], col["misalignment_deg"]]),
            action=clipped[j],
            primitive=int(prim[j]),
        ))
        for j in range(m - 1)
    ])
    return {"observations": obs.astype(np.float32), "actions": clipped, "rewards": rewards,
            "n_clipped": n_clipped}


def export_minari(dataset_path: str | Path, name: str, *, skill: SkillMemory | None = None,
                  author: str = "asm-envs scripted demonstrator") -> str:
    """Write the corrected demos of a dataset file as the Minari dataset ``name``.

    Parameters
    ----------
    dataset_path : path-like
        A corrected dataset (``OUT/dataset.h5`` of ``asm-envs collect``).
    name : str
        Minari dataset id, e.g. ``"asm_envs/scraping/corrected-v0"``.
    skill : SkillMemory, optional
        The skill the demos executed (default: the shipped one); must be the dataset's.
    author : str
        Recorded as the dataset's author.

    Returns
    -------
    str
        The dataset id, loadable with ``minari.load_dataset(name)``.
    """
    import minari  # optional dependency (the ``data`` extra): imported only when exporting
    from minari.data_collector import EpisodeBuffer

    ds = load_dataset(dataset_path)
    env = gym.make(ENV_ID, skill=skill)
    task = task_of(env)
    digest = ds.metadata.get("skill_digest")
    if digest is not None and digest != task.skill.digest():
        raise ValueError(
            f"{dataset_path}: recorded with skill {digest[:12]}..., but the env runs skill "
            f"{task.skill.digest()[:12]}...; pass the dataset's skill"
        )
    sessions = ds.metadata.get("session_randomization")
    per_session = isinstance(sessions, dict) and sessions.get("dS_reference") == "session"
    buffers = []
    total_clipped = 0
    for idx, demo in enumerate(ds.demos):
        ep = demo_episode(task, demo, recorded_ds=per_session)
        total_clipped += ep["n_clipped"]
        T = ep["actions"].shape[0]
        buffers.append(EpisodeBuffer(
            id=idx,
            seed=int(demo.seed),
            options={"roll_deg": float(demo.roll_deg)},
            observations=ep["observations"],
            actions=ep["actions"],
            rewards=list(ep["rewards"]),
            terminations=[False] * (T - 1) + [True],
            truncations=[False] * T,
            infos={},
        ))
    minari.create_dataset_from_buffers(
        dataset_id=name,
        buffer=buffers,
        env=env,
        eval_env=ENV_ID,
        algorithm_name="scripted corrective demonstrator (C_target as actions)",
        author=author,
        description=(
            "Corrected scraping demonstrations of asm-envs at settings "
            f"{ds.settings_deg} deg; actions are C_target (eq. OriDMPCouplingTermExtraction) "
            f"in normalised units; {total_clipped} action entries clipped to [-1, 1]."
        ),
    )
    env.close()
    return name


__all__ = ["ENV_ID", "demo_episode", "export_minari"]
