"""Learned feedback models as env policies: observation -> coupling-term action.

:class:`CouplingPolicy` holds one model per coupled primitive (the paper learns primitives
2 and 3 separately) and maps a ``TiltBoardScraping`` observation (flat or dict, decoded by
the env's ``decode_observation``) to an action in the env's normalised units, step by step,
with ``predict_one`` (no torch call per step).
Its bundle file is a directory with one model file per primitive and a small JSON index.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.constants import ROLL_AXIS

from .model import FeedbackModel

BUNDLE_VERSION = 1
_INDEX = "policy.json"


class CouplingPolicy:
    """Feedback models ``C = h(dS)`` driving a ``TiltBoardScraping`` env.

    Parameters
    ----------
    models : mapping of int to FeedbackModel
        One fitted model per coupled primitive (e.g. ``{2: pmnn2, 3: pmnn3}``), each with
        a 1-D output (the roll coupling term, rad) or a 3-D one (orientation, rad).
    env : gymnasium.Env
        The ``TiltBoardScraping`` env (or a wrapper of it) whose action scaling and
        observation layout (``decode_observation``: ``dS`` in counts, ``p``, ``u``, the
        primitive) the policy uses; flat or dict observations.

    Notes
    -----
    In a primitive without a model the action is zero (the nominal plan).
    """

    def __init__(self, models: Mapping[int, FeedbackModel], env) -> None:
        base = env.unwrapped
        if not callable(getattr(base, "decode_observation", None)):
            raise ValueError(f"env={base!r} has no decode_observation; CouplingPolicy needs a "
                             "TiltBoardScraping env")
        bad = [k for k in models if k not in (1, 2, 3)]
        if bad:
            raise ValueError(f"models has primitives {bad}; allowed: 1, 2, 3")
        self.models = dict(models)
        self.env = base
        self._zero = np.zeros(base.action_space.shape, dtype=np.float32)
        for prim, model in self.models.items():
            if model.n_outputs not in (1, 3):
                raise ValueError(
                    f"model of primitive {prim} has {model.n_outputs} outputs; allowed: 1 "
                    "(roll) or 3 (orientation)"
                )

    def coupling(self, obs: np.ndarray | dict) -> tuple[int, np.ndarray]:
        """The primitive and the 6-D coupling ``[pos (m), rot (rad)]`` for one observation."""
        dS, p, u, prim = self.env.decode_observation(obs)
        c = np.zeros(6)
        model = self.models.get(prim)
        if model is None:
            return prim, c
        out = model.predict_one(dS, p, u)
        if out.shape[0] == 1:
            c[3 + ROLL_AXIS] = out[0]
        else:
            c[3:] = out
        return prim, c

    def __call__(self, obs: np.ndarray | dict, info: dict | None = None) -> np.ndarray:
        """Action for one observation, clipped to the action space (``info`` is unused)."""
        prim, c = self.coupling(obs)
        if prim not in self.models:
            return self._zero.copy()
        return np.clip(self.env.action_from_coupling(c), -1.0, 1.0)

    # ------------------------------------------------------------------ files
    def save(self, directory: str | os.PathLike) -> Path:
        """Write the models and a JSON index into ``directory`` (created if missing)."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        files = {}
        for prim, model in sorted(self.models.items()):
            name = f"prim{prim}.pt"
            model.save(out / name)
            files[str(prim)] = name
        index = {"format": "asm_envs.coupling_policy", "version": BUNDLE_VERSION,
                 "models": files}
        atomic_write_json(out / _INDEX, index)
        return out

    @staticmethod
    def load_models(directory: str | os.PathLike) -> dict[int, FeedbackModel]:
        """Read the per-primitive models of a bundle written by :meth:`save`."""
        path = Path(directory)
        index_file = path / _INDEX
        if not index_file.exists():
            raise ValueError(f"{path}: not a coupling-policy bundle (no {_INDEX})")
        try:
            index = json.loads(index_file.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{index_file}: unreadable index ({exc})") from None
        if index.get("format") != "asm_envs.coupling_policy":
            raise ValueError(f"{index_file}: format={index.get('format')!r} is not a policy")
        if index.get("version") != BUNDLE_VERSION:
            raise ValueError(
                f"{index_file}: version={index.get('version')!r} is not supported; this "
                f"feedback_models reads version {BUNDLE_VERSION}"
            )
        return {int(k): FeedbackModel.load(path / v) for k, v in index["models"].items()}

    @classmethod
    def load(cls, directory: str | os.PathLike, env) -> CouplingPolicy:
        """A policy for ``env`` from a bundle written by :meth:`save`."""
        return cls(cls.load_models(directory), env)


__all__ = ["BUNDLE_VERSION", "CouplingPolicy"]
