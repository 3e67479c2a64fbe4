"""The demo PMNN: its bundle (built and cached if absent), its torch twin, warm-start retraining.

* :func:`ensure_demo_pmnn` returns a ``CouplingPolicy`` bundle of PMNN-100 trained on the
  corrected demos (``feedback_models.final.fit_final_models``, as
  ``asm-envs train-policy`` does), collecting the dataset first
  (``asm_envs.datasets.collect_dataset``, as ``asm-envs collect`` does) when
  there is none. Both are cached under ``cache_dir`` and reused when their skill digest
  matches the env's skill.
* :class:`PMNNHead` is a torch module computing exactly what ``CouplingPolicy`` computes
  from a flat observation (decoding, the PMNN's own input normalisation, the phase
  kernels, the output scale, the action scaling), with trainable weights initialised
  from the bundle, for the PPO actor.
* :func:`warm_start_copy` prepares a PMNN for retraining from another's weights and
  normaliser (``feedback_models``' ``init_from`` + ``fit(..., warm_start=True)``).
* :func:`train_reference` is the ``pmnn`` method: the bundle itself, 0 env episodes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from feedback_models.closed_loop import bundle_factory
from feedback_models.pmnn import PMNN
from feedback_models.policy import CouplingPolicy
from feedback_models.training import TrainingConfig

from .common import RunContext, TrainOutput

__all__ = ["PMNNHead", "ensure_demo_pmnn", "load_pmnns", "resolve_demo_pmnn",
           "train_reference", "warm_start_copy"]

N_CHANNELS = 38


def load_pmnns(bundle: str | os.PathLike) -> dict[int, PMNN]:
    """The per-primitive PMNNs of a bundle (roll output only).

    Raises
    ------
    ValueError
        If the bundle holds another family or a multi-output model.
    """
    models = CouplingPolicy.load_models(bundle)
    for prim, m in models.items():
        if not isinstance(m, PMNN) or m.n_outputs != 1:
            raise ValueError(f"{bundle}: primitive {prim} holds {type(m).__name__} with "
                             f"{m.n_outputs} outputs; allowed: a 1-output (roll) PMNN")
    return models  # type: ignore[return-value]


def train_reference(ctx: RunContext) -> TrainOutput:
    """The ``pmnn`` method: the demo PMNN bundle as it is, after 0 env episodes."""
    return TrainOutput(factory=bundle_factory(ctx.require_pmnn()), env_id=ctx.env_id,
                       episodes=0, steps=0)


def ensure_demo_pmnn(cache_dir: str | os.PathLike, *, dataset: str | os.PathLike | None = None,
                     demos_per_setting: int = 15, max_steps: int = 4000, seed: int = 0,
                     progress: bool = True) -> tuple[Path, Path]:
    """The demo PMNN-100 bundle and its dataset, built into ``cache_dir`` if needed.

    Parameters
    ----------
    cache_dir : path-like
        Holds ``dataset/dataset.h5`` (if collected here) and ``pmnn_100/``.
    dataset : path-like, optional
        A corrected dataset to train on; collected into the cache if None and absent.
    demos_per_setting : int
        Demos per setting (2.5, 5, 7.5, 10 deg) when collecting.
    max_steps : int
        RMSProp steps of the PMNN training (``Budget.max_steps``).
    seed : int
        Seed of the collection and the training.
    progress : bool
        Show progress bars.

    Returns
    -------
    (bundle, dataset) : tuple of Path

    Raises
    ------
    ValueError
        If ``dataset`` is given but missing, or was recorded with another skill.
    """
    from asm_envs.datasets.hdf5 import load_dataset, read_metadata
    from asm_envs.skills import load_default_skill
    from feedback_models.bench.protocol import Budget
    from feedback_models.final import fit_final_models

    cache = Path(cache_dir)
    skill = load_default_skill()
    if dataset is None:
        ds_path = cache / "dataset" / "dataset.h5"
        if ds_path.is_file() and read_metadata(ds_path).get("skill_digest") != skill.digest():
            import shutil

            shutil.rmtree(cache / "dataset")  # our own cache, stale since the skill changed
        if not ds_path.is_file():
            from asm_envs.datasets.collection import collect_dataset

            collect_dataset(cache / "dataset", demos_per_setting=int(demos_per_setting),
                            seed=int(seed), skill=skill, progress=progress)
    else:
        ds_path = Path(dataset)
        if not ds_path.is_file():
            raise ValueError(f"dataset={str(ds_path)!r}: no such file (collect it with "
                             "asm-envs collect, or leave it out to collect one)")
    digest = read_metadata(ds_path).get("skill_digest")
    if digest != skill.digest():
        raise ValueError(f"{ds_path}: recorded with skill {str(digest)[:12]}, the env runs "
                         f"{skill.digest()[:12]}; recollect it")
    bundle = cache / "pmnn_100"
    stamp = {"dataset": str(ds_path.resolve()), "skill_digest": digest,
             "max_steps": int(max_steps), "seed": int(seed)}
    stamp_file = bundle / "built_from.json"
    if (bundle / "policy.json").is_file() and stamp_file.is_file() and \
            json.loads(stamp_file.read_text()) == stamp:
        return bundle, ds_path
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from asm_envs.atomic import atomic_write_json

    models = fit_final_models(load_dataset(ds_path), family="pmnn_100", seed=int(seed),
                              budget=Budget(max_steps=int(max_steps)))
    env = gym.make("asm_envs/TiltBoardScraping-v2")
    CouplingPolicy(models, env).save(bundle)
    env.close()
    atomic_write_json(stamp_file, stamp)
    return bundle, ds_path


class PMNNHead(nn.Module):
    """The bundle's PMNNs as one torch module: flat observation -> normalised roll action.

    For each coupled primitive ``k`` (one-hot of the observation), in float64:
    ``dS = obs[:38] * tactile_scale``, ``x = (dS - x_mean) / x_std``,
    ``G = softmax(-h (p - c)^2) * u / u_scale`` (eq. CouplingTermPhaseModulator),
    ``y = sum_i w_i G_i (W_m tanh(W_l ... x + b) + b_m)_i``, ``C = c_scale * y`` [rad],
    ``a = C / orientation_scale``; ``a = 0`` in other primitives. The output is float32
    (SB3's action dtype), unclipped (SB3 clips to the action space).

    Parameters
    ----------
    models : mapping of int to PMNN
        Fitted 1-output PMNNs per primitive.
    tactile_scale : float
        Counts per unit of the observation's ``dS`` (the env's ``tactile_scale``).
    orientation_scale : float
        Coupling term per unit action [rad] (the env's ``orientation_scale``).
    """

    def __init__(self, models: Mapping[int, PMNN], *, tactile_scale: float,
                 orientation_scale: float) -> None:
        super().__init__()
        self.prims = tuple(sorted(int(k) for k in models))
        self.tactile_scale = float(tactile_scale)
        self.orientation_scale = float(orientation_scale)
        self.hidden = {}
        self.nets = nn.ModuleDict()
        for prim in self.prims:
            m = models[prim]
            nz = m.normalizer
            if nz is None:
                raise ValueError(f"model of primitive {prim} is not fitted")
            net = nn.Module()
            params = nn.ParameterDict({k: nn.Parameter(torch.from_numpy(v[0].copy()))
                                       for k, v in m.get_weights().items()})
            net.params = params
            for name, arr in (("x_mean", nz.x_mean), ("x_std", nz.x_std),
                              ("c_scale", nz.c_scale), ("centers", m.centers),
                              ("widths", m.widths)):
                net.register_buffer(name, torch.from_numpy(np.array(arr, dtype=np.float64)))
            net.register_buffer("u_scale", torch.tensor(float(nz.u_scale), dtype=torch.float64))
            self.nets[str(prim)] = net
            self.hidden[prim] = len(m.hidden)

    def _net(self, prim: int, ds: torch.Tensor, p: torch.Tensor, u: torch.Tensor
             ) -> torch.Tensor:
        net = self.nets[str(prim)]
        P = net.params
        h = (ds - net.x_mean) / net.x_std
        for i in range(self.hidden[prim]):
            h = torch.tanh(h @ P[f"W{i}"].T + P[f"b{i}"])
        a = h @ P["Wm"].T + P["bm"]
        g = torch.softmax(-net.widths * (p[:, None] - net.centers) ** 2, dim=-1) \
            * (u / net.u_scale)[:, None]
        return (g * a * P["w"]).sum(dim=-1) * net.c_scale[0]

    def roll_coupling(self, obs: torch.Tensor) -> torch.Tensor:
        """Roll coupling term [rad], (B,) float64."""
        x = obs.to(torch.float64)
        ds = x[:, :N_CHANNELS] * self.tactile_scale
        p, u = x[:, N_CHANNELS], x[:, N_CHANNELS + 1]
        prim = torch.argmax(x[:, N_CHANNELS + 2:N_CHANNELS + 5], dim=1) + 1
        out = torch.zeros(x.shape[0], dtype=torch.float64, device=x.device)
        for k in self.prims:
            mask = prim == k
            if bool(mask.any()):
                out = torch.where(mask, self._net(k, ds, p, u), out)
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Normalised action (B, 1) float32."""
        return (self.roll_coupling(obs) / self.orientation_scale)[:, None].to(torch.float32)

    def to_models(self, template: Mapping[int, PMNN]) -> dict[int, PMNN]:
        """Copies of ``template`` (the bundle's models) carrying this head's weights."""
        import copy

        out = {}
        for prim in self.prims:
            m = copy.deepcopy(template[prim])
            m.set_weights({k: v.detach().cpu().numpy()[None, ...]
                           for k, v in self.nets[str(prim)].params.items()})
            out[prim] = m
        return out


def resolve_demo_pmnn(preset: Any, *, cache: str | os.PathLike,
                      pmnn: str | os.PathLike | None = None,
                      dataset: str | os.PathLike | None = None, progress: bool = True
                      ) -> tuple[Path, Path | None]:
    """The demo PMNN and its dataset as a benchmark preset uses them.

    ``pmnn`` if given; else the PMNN-100 trained into ``cache/<preset.base>`` by
    :func:`ensure_demo_pmnn` from ``dataset``, or, when there is none and the preset is not
    ``smoke``, from ``runs/dataset/dataset.h5`` if that holds the default skill's demos,
    or else from demos collected into the cache.

    Parameters
    ----------
    preset : baselines.config.Preset
        Its ``name``, ``demo_demos_per_setting`` and ``demo_pmnn_steps``.
    cache : path-like
        Cache root (``runs/baselines_cache`` in the commands).
    pmnn : path-like, optional
        A CouplingPolicy bundle to use as it is.
    dataset : path-like, optional
        The corrected demo dataset.
    progress : bool

    Returns
    -------
    (bundle, dataset) : Path and Path or None
    """
    from asm_envs.datasets.hdf5 import read_metadata
    from asm_envs.skills import load_default_skill

    ds = None if dataset is None else Path(dataset)
    default = Path("runs/dataset/dataset.h5")
    if ds is None and default.is_file() and preset.name != "smoke" and \
            read_metadata(default).get("skill_digest") == load_default_skill().digest():
        ds = default
    if pmnn is not None:
        return Path(pmnn), ds
    # a preset that borrows another's budgets (validation) borrows its demo PMNN too
    return ensure_demo_pmnn(Path(cache) / preset.base, dataset=ds,
                            demos_per_setting=preset.demo_demos_per_setting,
                            max_steps=preset.demo_pmnn_steps, progress=progress)


def warm_start_copy(base: PMNN, *, training: TrainingConfig, seed: int = 0) -> PMNN:
    """An unfitted-looking copy of ``base`` to retrain from its weights and normaliser.

    ``feedback_models``' public warm start: a PMNN of ``base``'s architecture with the
    given training knobs and seed, :meth:`~feedback_models.model.TorchFeedbackModel.init_from`
    ``base``; call its ``fit(train, val, warm_start=True)``. It computes exactly what
    ``base`` computes until then, and is saved as an ordinary ``pmnn`` model file.

    Parameters
    ----------
    base : PMNN
        A fitted PMNN (left unchanged).
    training : TrainingConfig
        RMSProp knobs of the retraining.
    seed : int
        Seed of the mini-batches and dropout.

    Returns
    -------
    PMNN
    """
    model = PMNN(hidden=base.hidden, n_phase=base.n_phase, centers=base.centers,
                 widths=base.widths, training=training, seed=seed, num_threads=1)
    model.init_from(base)
    return model
