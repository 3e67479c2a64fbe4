"""The model file format: versioned, atomic writes and checked reads of a plain payload.

This module is the file-format layer under the model classes: it writes and reads a
*plain dict* of tensors and containers and knows nothing of the families.
:meth:`FeedbackModel.save <feedback_models.model.FeedbackModel.save>` builds the
payload from a fitted model, and the classmethod :meth:`FeedbackModel.load
<feedback_models.model.FeedbackModel.load>` looks the recorded family up among the
classes (each family class registers itself under its ``family`` id) and rebuilds
the model from the checked payload.

File format (``FORMAT_VERSION = 2``): one ``torch.save`` of a plain dict::

    {
      "format": "asm_envs.feedback_models",
      "format_version": 2,
      "family": "pmnn" | "ffnn" | "pca_rbf" | "ae_rbf",
      "config": {FeedbackModel.config: constructor kwargs with the training
                 knobs flattened in; arrays stored as float64 tensors},
      "dims": {"n_inputs": D, "n_outputs": M},
      "normalizer": {name: float64 tensor},
      "state": {name: tensor},            # learned weights of the family
      "meta": {plain values},             # e.g. the PCA dimension of AE+RBF
      "history": TrainingHistory.as_dict() or None,
      "checksums": {"state/W1": sha256, ...},   # every tensor, by its path in the dict
      "header_sha256": sha256,                   # everything else (dims, config, ...)
    }

On load the checksums are verified (version 2; version 1 files load with a warning), the
dims, the normaliser (positive finite scales) and every tensor (finite) are validated, and
the file must be a regular file whose zip entries fit its size.

Only tensors, dicts, lists, tuples, str, int, float, bool and None, so the
file loads with ``torch.load(weights_only=True)``: loading never unpickles
arbitrary objects. Files are written to a temporary file in the destination
directory and moved into place with ``os.replace``, so a crash never leaves
a half-written model under the final name.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from asm_envs.atomic import atomic_path
from asm_envs.errors import DataError
from asm_envs.safe_io import array_sha256, check_zip_sizes

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "MAX_INPUTS", "MAX_OUTPUTS", "SUPPORTED_VERSIONS",
           "check_finite_tensors", "config_from_file", "model_dims", "read_model_file",
           "write_model_file"]

FORMAT_NAME = "asm_envs.feedback_models"
FORMAT_VERSION = 2
SUPPORTED_VERSIONS = (1, 2)
#: Largest input width / output count a model file may declare.
MAX_INPUTS = 4096
MAX_OUTPUTS = 64
_SIGNED = ("checksums", "header_sha256")


def _skeleton(obj: Any, prefix: str, tensors: dict[str, torch.Tensor]) -> Any:
    """``obj`` with every tensor replaced by its path (collected into ``tensors``)."""
    if isinstance(obj, torch.Tensor):
        tensors[prefix] = obj
        return f"<tensor {prefix}>"
    if isinstance(obj, dict):
        return {str(k): _skeleton(v, f"{prefix}/{k}", tensors) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_skeleton(v, f"{prefix}/{i}", tensors) for i, v in enumerate(obj)]
    return obj


def _signature(payload: dict[str, Any]) -> tuple[dict[str, str], str]:
    """Per-tensor SHA-256 and the SHA-256 of the rest of ``payload``."""
    tensors: dict[str, torch.Tensor] = {}
    skeleton = _skeleton({k: v for k, v in payload.items() if k not in _SIGNED}, "", tensors)
    sums = {k: array_sha256(t.detach().cpu().contiguous().numpy()) for k, t in tensors.items()}
    text = json.dumps(skeleton, sort_keys=True, default=repr, allow_nan=True)
    return sums, hashlib.sha256(text.encode()).hexdigest()


def _plain_config(config: Mapping[str, Any]) -> dict[str, Any]:
    """A model config with arrays as float64 tensors and numpy scalars as Python ones."""
    out: dict[str, Any] = {}
    for k, v in config.items():
        if isinstance(v, np.ndarray):
            out[k] = torch.from_numpy(np.array(v, dtype=np.float64))
        elif isinstance(v, np.generic):
            out[k] = v.item()
        else:
            out[k] = v
    return out


def config_from_file(config: Mapping[str, Any]) -> dict[str, Any]:
    """The inverse of the writer's config conversion: tensors back to float64 arrays."""
    return {k: (v.numpy().copy() if isinstance(v, torch.Tensor) else v)
            for k, v in config.items()}


def write_model_file(path: str | os.PathLike[str], content: Mapping[str, Any]) -> None:
    """Write a model payload to ``path`` atomically (temp file + ``os.replace``).

    Parameters
    ----------
    path : str or PathLike
        Destination; its directory is created if missing.
    content : mapping
        ``family``, ``config`` (plain values and arrays; arrays are stored as float64
        tensors), ``dims``, ``normalizer``, ``state``, ``meta`` and ``history``, as
        :meth:`FeedbackModel.save <feedback_models.model.FeedbackModel.save>` builds
        them. The format marker, the version and the checksums are added here.
    """
    payload: dict[str, Any] = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION}
    payload.update(content)
    payload["config"] = _plain_config(content["config"])
    payload["checksums"], payload["header_sha256"] = _signature(payload)
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())


def read_model_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read the payload of a model file, checking its container, version and checksums.

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    dict
        The payload (see the module docstring). Its family, tensors and dims are not
        checked yet: see :func:`check_finite_tensors` and :func:`model_dims`.

    Raises
    ------
    DataError
        Naming the file (a ``ValueError``): not a regular file, unreadable / truncated /
        not a model file, damaged (checksum), unknown format version.
    FileNotFoundError
        If ``path`` does not exist.

    Warns
    -----
    UserWarning
        For a version-1 file, which has no checksums.
    """
    path = Path(path)
    if not os.path.lexists(path):  # a dangling or looping symlink is a DataError below
        raise FileNotFoundError(f"{path}: no such feedback-model file")
    check_zip_sizes(path)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated zip, garbage bytes, or a pickle with foreign objects
        raise DataError(path, f"not a readable feedback-model file (truncated, corrupt, or "
                              f"containing objects other than plain tensors/containers): "
                              f"{type(exc).__name__}: {exc}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT_NAME:
        raise DataError(path, f"not a feedback-model file (missing format marker "
                              f"{FORMAT_NAME!r})", field="format")
    version = payload.get("format_version")
    if isinstance(version, bool) or version not in SUPPORTED_VERSIONS:
        raise DataError(path, f"is not supported; this code reads {list(SUPPORTED_VERSIONS)}",
                        field="format_version", value=version)
    if version >= 2:
        sums, header = _signature(payload)
        stored = payload.get("checksums")
        if not isinstance(stored, dict):
            raise DataError(path, "is missing", field="checksums")
        for key in sorted(set(sums) | set(stored)):
            if stored.get(key) != sums.get(key):
                raise DataError(path, "checksum mismatch: the file is damaged",
                                field=key.lstrip("/"))
        if payload.get("header_sha256") != header:
            raise DataError(path, "does not match the file's config, dims and metadata: the "
                                  "file is damaged", field="header_sha256")
    else:
        # stacklevel 3: the caller of FeedbackModel.load
        warnings.warn(f"{path}: model file version 1 carries no checksums, so damage cannot "
                      "be detected; re-save it to upgrade", UserWarning, stacklevel=3)
    return payload


def check_finite_tensors(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> None:
    """Raise a :class:`DataError` naming the first floating tensor with a NaN or an inf."""
    tensors: dict[str, torch.Tensor] = {}
    _skeleton(dict(payload), "", tensors)
    for key, t in tensors.items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise DataError(path, "holds NaN or inf; expected finite values",
                            field=key.lstrip("/"))


def model_dims(path: str | os.PathLike[str], payload: Mapping[str, Any]) -> tuple[int, int]:
    """``(n_inputs, n_outputs)`` of a payload, each an integer in ``[1, MAX_*]``.

    Raises
    ------
    DataError
        For a value out of range; a missing ``dims`` entry raises ``KeyError`` (the
        loader reports it as a malformed file).
    """
    dims = payload["dims"]
    n_in, n_out = dims["n_inputs"], dims["n_outputs"]
    for name, v, hi in (("n_inputs", n_in, MAX_INPUTS), ("n_outputs", n_out, MAX_OUTPUTS)):
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= hi:
            raise DataError(path, f"is out of range; allowed integers in [1, {hi}]",
                            field=f"dims/{name}", value=v)
    return n_in, n_out
