"""One evaluated episode: :class:`EpisodeRecord`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

__all__ = ["TIMING_FIELDS", "EpisodeRecord"]


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Metrics (and, optionally, per-step traces) of one evaluated episode.

    Attributes
    ----------
    policy : str
        Name of the policy (the key of its factory).
    tilt_deg : float
        Board roll [deg].
    seed : int
        Episode seed (``env.reset(seed=...)``).
    misalignment_p3_mean_deg, misalignment_p3_max_deg : float
        Mean and max of ``|info["roll_misalignment_deg"]|`` over the steps of primitive 3
        [deg] (NaN if the episode has none).
    flat_contact : float
        Mean ``info["flat_contact"]`` over the steps of primitives 2 and 3 (NaN if none).
    paint_removed : float
        Fraction of the path scraped at the end.
    success : bool
        ``info["is_success"]`` of the last step.
    unstable : bool
        ``info["sim_unstable"]`` of the last step (the physics diverged).
    tool_lost : bool
        ``info["tool_lost"]`` of the last step (the tool slipped out of the grasp; the
        episode was truncated there).
    episode_return : float
        Sum of the rewards.
    steps : int
        Env steps taken.
    wall_time_s : float
        Wall time of ``reset`` and all steps [s] (not the env's and policy's construction).
    latency_median_us : float
        Median wall time of one policy call [us] (NaN if no step).
    trace_t, trace_coupling, trace_ds, trace_primitive : ndarray or None
        Per env step (with ``keep_traces``, else None): time [s], roll coupling term the
        action applies [rad] (0 outside the coupled primitives), ``dS`` of
        :data:`TRACE_ELECTRODE` [counts] and the primitive.

    Notes
    -----
    Records compare by identity (``eq=False``: the traces are arrays); compare
    :meth:`scalars` instead.
    """

    policy: str
    tilt_deg: float
    seed: int
    misalignment_p3_mean_deg: float
    misalignment_p3_max_deg: float
    flat_contact: float
    paint_removed: float
    success: bool
    unstable: bool
    tool_lost: bool
    episode_return: float
    steps: int
    wall_time_s: float
    latency_median_us: float
    trace_t: np.ndarray | None = None
    trace_coupling: np.ndarray | None = None
    trace_ds: np.ndarray | None = None
    trace_primitive: np.ndarray | None = None

    def scalars(self) -> dict[str, Any]:
        """The fields other than the traces, as a JSON-friendly dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if not f.name.startswith("trace_")}


#: Fields of :class:`EpisodeRecord` that vary from run to run (timings).
TIMING_FIELDS = ("wall_time_s", "latency_median_us")

