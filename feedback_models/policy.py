"""Learned feedback models as env policies: observation -> coupling-term action.

:class:`CouplingPolicy` holds one model per coupled primitive (the paper learns primitives
2 and 3 separately) and maps a ``TiltBoardScraping`` observation (flat or dict, decoded by
the env's ``decode_observation``) to an action in the env's normalised units, step by step,
with ``predict_one`` (no torch call per step).
Its bundle is a directory with one model file per primitive and a small JSON index,
``policy.json``, which is the commit point of a save (bundle version 2):

- the model files are content-addressed (``prim2-<sha256[:16]>.pt``) and written first;
- the index, naming each file with its full SHA-256, replaces the old one atomically;
- only then are files that the new index does not name removed.

A reader therefore sees the old bundle or the new one, never a mix, even if a save is
killed; the next save removes what a killed one left. Index entries must be plain file
names inside the bundle (no ``/``, ``..`` or symlinks out of it), and every file's SHA-256
is checked before it is loaded. Version-1 bundles (fixed names, no checksums) load with a
warning.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json, remove_stale_temps
from asm_envs.constants import ROLL_AXIS
from asm_envs.errors import DataError
from asm_envs.output_lock import output_lock
from asm_envs.safe_io import file_sha256, read_json_file

from .model import FeedbackModel

BUNDLE_VERSION = 2
READABLE_BUNDLE_VERSIONS = (1, 2)
_INDEX = "policy.json"
_FORMAT = "asm_envs.coupling_policy"
# Model files a save may leave behind: content-addressed, fixed (version 1) and staging.
_MODEL_FILE = re.compile(r"^(\.?prim[123](-[0-9a-f]{16})?(\.staging)?\.pt)$")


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
        base = getattr(env, "unwrapped", env)
        # the env's ScrapingTask converts the units (or ``env`` is a task itself)
        task = getattr(base, "task", base)
        if not callable(getattr(task, "decode_observation", None)):
            raise ValueError(f"env={base!r} has no decode_observation; CouplingPolicy needs a "
                             "TiltBoardScraping env or its ScrapingTask")
        bad = [k for k in models if k not in (1, 2, 3)]
        if bad:
            raise ValueError(f"models has primitives {bad}; allowed: 1, 2, 3")
        self.models = dict(models)
        self.env = base
        self.task = task
        self._zero = np.zeros(task.action_space.shape, dtype=np.float32)
        for prim, model in self.models.items():
            if model.n_outputs not in (1, 3):
                raise ValueError(
                    f"model of primitive {prim} has {model.n_outputs} outputs; allowed: 1 "
                    "(roll) or 3 (orientation)"
                )

    def coupling(self, obs: np.ndarray | dict) -> tuple[int, np.ndarray]:
        """The primitive and the 6-D coupling ``[pos (m), rot (rad)]`` for one observation."""
        dS, p, u, prim = self.task.decode_observation(obs)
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
        return np.clip(self.task.action_from_coupling(c), -1.0, 1.0)

    # ------------------------------------------------------------------ files
    def save(self, directory: str | os.PathLike) -> Path:
        """Write the models and the JSON index into ``directory`` (created if missing).

        Atomic as a whole (see the module docstring) and locked against a concurrent writer
        (:func:`asm_envs.output_lock.output_lock`).
        """
        out = Path(directory)
        with output_lock(out):
            models: dict[str, dict[str, str]] = {}
            for prim, model in sorted(self.models.items()):
                staging = out / f".prim{prim}.staging.pt"
                model.save(staging)
                digest = file_sha256(staging)
                name = f"prim{prim}-{digest[:16]}.pt"
                os.replace(staging, out / name)
                models[str(prim)] = {"file": name, "sha256": digest}
            atomic_write_json(out / _INDEX, {"format": _FORMAT, "version": BUNDLE_VERSION,
                                             "models": models})
            keep = {m["file"] for m in models.values()}
            for entry in out.iterdir():
                if _MODEL_FILE.match(entry.name) and entry.name not in keep:
                    entry.unlink(missing_ok=True)
            remove_stale_temps(out / _INDEX, suffix=".tmp")
        return out

    @staticmethod
    def load_models(directory: str | os.PathLike) -> dict[int, FeedbackModel]:
        """Read the per-primitive models of a bundle written by :meth:`save`, verified.

        Raises
        ------
        DataError
            If the index is missing or malformed, names a file outside the bundle, or a
            file's SHA-256 differs from the index (a ``ValueError``).
        """
        path = Path(directory)
        index_file = path / _INDEX
        if not path.is_dir():
            raise DataError(path, "is not a coupling-policy bundle (not a directory)")
        if not index_file.exists():
            raise DataError(path, f"is not a coupling-policy bundle (no {_INDEX})")
        index = read_json_file(index_file)
        if index.get("format") != _FORMAT:
            raise DataError(index_file, f"expected {_FORMAT!r}", field="format",
                            value=index.get("format"))
        version = index.get("version")
        if isinstance(version, bool) or version not in READABLE_BUNDLE_VERSIONS:
            raise DataError(index_file, f"is not supported; this feedback_models reads "
                                        f"versions {READABLE_BUNDLE_VERSIONS}",
                            field="version", value=version)
        entries = index.get("models")
        if not isinstance(entries, dict) or not entries:
            raise DataError(index_file, "expected a non-empty object {primitive: file}",
                            field="models", value=entries)
        if version < 2:
            warnings.warn(f"{path}: policy bundle version 1 carries no checksums; re-save it "
                          "(CouplingPolicy.save) to upgrade", UserWarning, stacklevel=3)
        root = os.path.realpath(path)
        out = {}
        for key, entry in entries.items():
            if key not in ("1", "2", "3"):
                raise DataError(index_file, "primitive keys are '1', '2' or '3'",
                                field=f"models/{key}")
            name, digest = _entry(index_file, key, entry, version)
            target = path / name
            if os.path.dirname(os.path.realpath(target)) != root:
                raise DataError(index_file, "resolves outside the bundle", field=f"models/{key}",
                                value=name)
            if digest is not None and file_sha256(target) != digest:
                raise DataError(target, "SHA-256 differs from the bundle index: the file is "
                                        "damaged or from another save")
            out[int(key)] = FeedbackModel.load(target)
        return out

    @classmethod
    def load(cls, directory: str | os.PathLike, env) -> CouplingPolicy:
        """A policy for ``env`` from a bundle written by :meth:`save`."""
        return cls(cls.load_models(directory), env)


def _entry(index_file: Path, key: str, entry: Any, version: int) -> tuple[str, str | None]:
    """``(file name, sha256 or None)`` of one index entry, checked to be a plain name."""
    if version < 2:
        name, digest = entry, None
    elif isinstance(entry, dict):
        name, digest = entry.get("file"), entry.get("sha256")
        if not (isinstance(digest, str) and re.fullmatch(r"[0-9a-f]{64}", digest)):
            raise DataError(index_file, "expected a SHA-256 hex digest",
                            field=f"models/{key}/sha256", value=digest)
    else:
        raise DataError(index_file, "expected {'file': ..., 'sha256': ...}",
                        field=f"models/{key}", value=entry)
    if not (isinstance(name, str) and name == os.path.basename(name)
            and name not in ("", ".", "..") and "\\" not in name):
        raise DataError(index_file, "must be a plain file name inside the bundle",
                        field=f"models/{key}", value=name)
    return name, digest


__all__ = ["BUNDLE_VERSION", "CouplingPolicy"]
