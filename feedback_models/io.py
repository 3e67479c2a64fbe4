"""Versioned, atomic save/load of feedback models.

File format (``FORMAT_VERSION = 1``): one ``torch.save`` of a plain dict::

    {
      "format": "asm_envs.feedback_models",
      "format_version": 1,
      "family": "pmnn" | "ffnn" | "pca_rbf" | "ae_rbf",
      "config": {FeedbackModel.config: constructor kwargs with the training
                 knobs flattened in; arrays stored as float64 tensors},
      "dims": {"n_inputs": D, "n_outputs": M},
      "normalizer": {name: float64 tensor},
      "state": {name: tensor},            # learned weights of the family
      "meta": {plain values},             # e.g. the PCA dimension of AE+RBF
      "history": TrainingHistory.as_dict() or None,
    }

Only tensors, dicts, lists, tuples, str, int, float, bool and None, so the
file loads with ``torch.load(weights_only=True)``: loading never unpickles
arbitrary objects. Files are written to a temporary file in the destination
directory and moved into place with ``os.replace``, so a crash never leaves
a half-written model under the final name.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from asm_envs.atomic import atomic_path

from .data import Normalizer, TrainingHistory
from .model import FeedbackModel

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "SUPPORTED_VERSIONS", "load_model", "save_model"]

FORMAT_NAME = "asm_envs.feedback_models"
FORMAT_VERSION = 1
SUPPORTED_VERSIONS = (1,)


def _plain_config(config: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in config.items():
        if isinstance(v, np.ndarray):
            out[k] = torch.from_numpy(np.array(v, dtype=np.float64))
        elif isinstance(v, np.generic):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def _config_from_file(config: dict[str, Any]) -> dict[str, Any]:
    return {k: (v.numpy().copy() if isinstance(v, torch.Tensor) else v)
            for k, v in config.items()}


def save_model(model: FeedbackModel, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` atomically (temp file + ``os.replace``).

    Parameters
    ----------
    model : FeedbackModel
        A fitted model.
    path : str or PathLike
        Destination; its directory is created if missing.

    Raises
    ------
    RuntimeError
        If the model is not fitted.
    """
    if not model.is_fitted:
        raise RuntimeError(f"{type(model).__name__}: fit() before save()")
    path = Path(path)
    payload = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "family": model.family,
        "config": _plain_config(model.config),
        "dims": {"n_inputs": int(model.n_inputs), "n_outputs": int(model.n_outputs)},
        "normalizer": model.normalizer.to_state(),
        "state": model._get_state(),
        "meta": {a: getattr(model, a) for a in model._meta_attrs},
        "history": None if model.history is None else model.history.as_dict(),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())


def load_model(path: str | os.PathLike[str],
               expected: type[FeedbackModel] | None = None) -> FeedbackModel:
    """Load a model written by :func:`save_model`.

    Parameters
    ----------
    path : str or PathLike
    expected : FeedbackModel subclass, optional
        If given, the file must hold this family.

    Returns
    -------
    FeedbackModel
        A fitted model of the family recorded in the file.

    Raises
    ------
    ValueError
        Naming the file: unreadable / truncated / not a model file, unknown
        format version, unknown or unexpected family, or missing/ill-shaped
        tensors.
    FileNotFoundError
        If ``path`` does not exist.
    """
    # The registry imports every family module, which import this module's caller.
    from .registry import model_classes

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such feedback-model file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, garbage bytes, or a pickle with foreign objects
        raise ValueError(f"{path}: not a readable feedback-model file (truncated, corrupt, or "
                         f"containing objects other than plain tensors/containers): "
                         f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_NAME:
        raise ValueError(f"{path}: not a feedback-model file (missing format marker "
                         f"{FORMAT_NAME!r})")
    version = payload.get("format_version")
    if version not in SUPPORTED_VERSIONS:
        raise ValueError(f"{path}: unsupported format_version {version!r}; this code reads "
                         f"{list(SUPPORTED_VERSIONS)}")
    family = payload.get("family")
    classes = model_classes()
    if family not in classes:
        raise ValueError(f"{path}: unknown model family {family!r}; known: {sorted(classes)}")
    cls = classes[family]
    if expected is not None and cls is not expected and not issubclass(cls, expected):
        raise ValueError(f"{path}: holds family {family!r} ({cls.__name__}), expected "
                         f"{expected.family!r} ({expected.__name__})")
    try:
        model = cls.from_config(_config_from_file(payload["config"]))
        dims = payload["dims"]
        model._n_inputs = int(dims["n_inputs"])
        model._n_outputs = int(dims["n_outputs"])
        model._normalizer = Normalizer.from_state(payload["normalizer"])
        model._set_state(payload["state"])
        for k, v in payload.get("meta", {}).items():
            if k in cls._meta_attrs:
                setattr(model, k, v)
        hist = payload.get("history")
        model.history = None if hist is None else TrainingHistory.from_dict(hist)
        model._fast = model._build_fast()
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"{path}: malformed {family!r} model file: {exc}") from exc
    return model
