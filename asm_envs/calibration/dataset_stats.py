"""The real trial and a simulated dataset as :class:`TactileRecording` lists, side by side.

:func:`real_recording` turns the authors' real corrected demonstration into a
:class:`~asm_envs.calibration.tactile_stats.TactileRecording`;
:func:`recordings_from_demo_records` does the same for the demos of a simulated dataset.
Both go through :func:`~asm_envs.calibration.tactile_stats.tactile_statistics`, and
:func:`compare` lays the two statistics tables next to each other with the calibration
bands (:data:`~asm_envs.calibration.tactile_stats.BANDS`), which apply to the simulated
values. :func:`format_comparison` prints the rows as a Markdown table.

This module works on plain arrays and duck-typed records: it does not import
:mod:`asm_envs.demos` or :mod:`asm_envs.datasets` (the calibration package sits below
both; see ``docs/architecture.md``, section "Floors").

Nothing here fits or tunes anything; it only measures.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from asm_envs.calibration.pattern import align_channels
from asm_envs.calibration.real_trial import (
    CHANNEL_NAMES,
    DEFAULT_TRIAL_ROLL_DEG,
    HAND208_ROLL_DEG,
    HAND208_TRIAL_PATH,
    RealTrial,
    expected_traces,
    load_real_trial,
)
from asm_envs.calibration.tactile_stats import (
    BANDS,
    TactileRecording,
    principal_variances,
    tactile_statistics,
)
from asm_envs.constants import ELECTRODES_PER_FINGER, ROLL_AXIS

__all__ = [
    "PUBLISHED_C_ROLL_STD",
    "REAL_ROLL_DEG",
    "SIM_CHANNEL_NAMES",
    "compare",
    "cumulative_variance",
    "format_comparison",
    "real_recording",
    "real_statistics",
    "shipped_trials_in_sim_order",
    "recordings_from_demo_records",
    "simulated_statistics",
]

#: Names of the simulated tactile channels, in the simulator's order.
#: This is the calibration's finger mapping: simulated finger 0 (channels 0-18) is the real
#: right finger RF, simulated finger 1 (channels 19-37) the real left finger LF (the
#: torsion signature at a positive tilt says so). The real trial's order is
#: :data:`~asm_envs.calibration.real_trial.CHANNEL_NAMES` (LF first).
SIM_CHANNEL_NAMES: tuple[str, ...] = tuple(
    f"{finger}{k}" for finger in ("RF", "LF") for k in range(1, ELECTRODES_PER_FINGER + 1))

#: Board roll of the real trial (setting 2), deg: the simulated demos compared with it.
REAL_ROLL_DEG: float = 2.5

#: Standard deviation of the real roll coupling term per primitive (2, 3), as published by
#: the authors with their data (their ``var_ground_truth``): constants, not recomputed
#: here (the one shipped trial does not carry the coupling term).
PUBLISHED_C_ROLL_STD: Mapping[int, float] = {2: 11.6, 3: 7.2}

_PRIMITIVES: tuple[int, ...] = (1, 2, 3)
_TOL: float = 1e-6


# ---------------------------------------------------------------------------- recordings
def real_recording(trial: RealTrial | None = None) -> TactileRecording:
    """The real trial as a recording: ``dS`` and raw counts of primitives 1-3 at 100 Hz.

    ``dS`` is :func:`~asm_envs.calibration.real_trial.expected_traces` at the electrode
    update rate; ``raw`` the logged counts of the same updates. ``c_roll`` is omitted (the
    trial does not carry the coupling term; see :data:`PUBLISHED_C_ROLL_STD`).

    Parameters
    ----------
    trial : RealTrial, optional
        Default :func:`~asm_envs.calibration.real_trial.load_real_trial` (the package copy).
    """
    trial = load_real_trial() if trial is None else trial
    traces = [e.at_update_rate() for e in expected_traces(trial)]
    return TactileRecording(dS={e.primitive: e.ds for e in traces},
                            raw={e.primitive: trial.primitive(e.primitive).tactile
                                 for e in traces},
                            label="real")


def shipped_trials_in_sim_order(primitives: Sequence[int] = (2, 3)
                                ) -> dict[float, dict[str, Any]]:
    """Both shipped real trials, keyed by their tilt [deg], in the simulator's channel order.

    Returns, per trial, ``"dS"``: primitive -> its ``dS`` (k, 38) [counts] with the columns
    in :data:`SIM_CHANNEL_NAMES` order, and ``"largest_rise"``: the largest rise of any
    electrode above its rest over primitives 1-3 [counts], rest being the first sample of
    primitive 1 (free air; the authors' offset is the mean of its first 5 samples). That
    rise is a measured lower bound on the sensor's range. ``"sound"``: a boolean mask, in
    the same order, of the channels that are sound on that trial
    (:attr:`~asm_envs.calibration.real_trial.RealTrial.sound_channels`), so that no target
    uses the hand-208 trial's duplicated LF channels.
    """
    out: dict[float, dict[str, Any]] = {}
    for tilt, path in ((DEFAULT_TRIAL_ROLL_DEG, None), (HAND208_ROLL_DEG, HAND208_TRIAL_PATH)):
        trial = load_real_trial(path)
        rec = real_recording(trial)
        rise = max(float((rec.raw[p] - rec.raw[1][0]).max()) for p in _PRIMITIVES)
        sound = set(trial.sound_channels)
        out[float(tilt)] = {
            "dS": {p: align_channels(rec.dS[p], CHANNEL_NAMES, SIM_CHANNEL_NAMES)
                   for p in primitives},
            "largest_rise": rise,
            "sound": np.array([n in sound for n in SIM_CHANNEL_NAMES])}
    return out


def real_statistics(trial: RealTrial | None = None, **kwargs: Any) -> dict[str, Any]:
    """:func:`tactile_statistics` of the real trial (its one demo is also the pooled set).

    ``kwargs`` go to :func:`tactile_statistics` (``n_top``, ``variance``, ...).
    """
    rec = real_recording(trial)
    return tactile_statistics([rec], pooled=[rec], channel_names=CHANNEL_NAMES, **kwargs)


def _raw_rows(raw: Mapping[str, Any], label: str) -> list[np.ndarray]:
    """Indices of the tactile samples of primitives 1-3 (the pairs' rows), per primitive.

    Tactile sample ``j`` belongs to the pose sample ``k_j = rint(t_tactile[j] / dt_pose)``
    taken at the same instant, and to primitive ``i`` when ``segments[i-1] <= k_j <
    segments[i]``: the rule of ``asm_envs.datasets.pairs.extract_pairs``.
    """
    t_pose = np.asarray(raw["t_pose"], dtype=np.float64)
    t_tac = np.asarray(raw["t_tactile"], dtype=np.float64)
    seg = np.asarray(raw["segments"], dtype=np.int64)
    if t_pose.ndim != 1 or t_pose.size < 2 or seg.shape != (4,):
        raise ValueError(f"{label}: raw t_pose must be (n >= 2,) and segments (4,); got "
                         f"{t_pose.shape} and {seg.shape}")
    dt = float(t_pose[1] - t_pose[0])
    k = np.rint(t_tac / dt).astype(np.int64)
    if np.any(np.abs(k * dt - t_tac) > _TOL):
        raise ValueError(f"{label}: tactile samples are not aligned with pose samples")
    return [np.flatnonzero((k >= seg[i]) & (k < seg[i + 1])) for i in range(3)]


def recordings_from_demo_records(records: Iterable[Any]) -> list[TactileRecording]:
    """One :class:`TactileRecording` per simulated demo (primitives 1-3, 100 Hz).

    Parameters
    ----------
    records : iterable
        Demo records, e.g. ``FeedbackDataset.demos`` (``asm_envs.datasets.DemoRecord``), or any
        objects with (duck typing):

        * ``.primitives``: mapping of primitive 1, 2, 3 to an object with ``.dS`` (k_i, 38)
          [counts] and ``.C_target`` (k_i, 3) (roll component in column 1);
        * ``.raw``: mapping with ``"t_pose"`` (n,), ``"t_tactile"`` (m,) [s], ``"tactile"``
          (m, 38) counts and ``"segments"`` ``[0, b1, b2, n]`` in pose samples;
        * optionally ``.demo_id`` (used as the label).

    Returns
    -------
    list of TactileRecording
        ``dS`` the pairs' deviation, ``raw`` the raw counts of the same tactile samples
        (those whose pose sample falls in the primitive, as the pairs are built), and
        ``c_roll = C_target[:, 1]``, per primitive 1-3.

    Raises
    ------
    ValueError
        If a record has no supervised pairs (a nominal demo), or its raw samples do not
        match its pairs row for row.
    """
    out = []
    for j, rec in enumerate(records):
        label = str(getattr(rec, "demo_id", f"demo {j}"))
        prims = rec.primitives
        missing = [i for i in _PRIMITIVES if i not in prims]
        if missing:
            raise ValueError(f"{label}: no supervised pairs for primitive(s) {missing} (a "
                             "nominal demo?); a corrected dataset is needed")
        tactile = np.asarray(rec.raw["tactile"], dtype=np.float64)
        rows = _raw_rows(rec.raw, label)
        dS, raw, c_roll = {}, {}, {}
        for i, sel in zip(_PRIMITIVES, rows, strict=True):
            d = np.asarray(prims[i].dS, dtype=np.float64)
            if len(sel) != len(d):
                raise ValueError(f"{label}: primitive {i} has {len(d)} pairs but {len(sel)} "
                                 "raw tactile samples")
            dS[i], raw[i] = d, tactile[sel]
            c_roll[i] = np.asarray(prims[i].C_target, dtype=np.float64)[:, ROLL_AXIS]
        out.append(TactileRecording(dS=dS, raw=raw, c_roll=c_roll, label=label))
    return out


def simulated_statistics(records: Sequence[Any], *, roll_deg: float = REAL_ROLL_DEG,
                         **kwargs: Any) -> dict[str, Any]:
    """:func:`tactile_statistics` of the simulated demos at ``roll_deg``, pooled PCA over all.

    Parameters
    ----------
    records : sequence
        Demo records as for :func:`recordings_from_demo_records`, each with ``.roll_deg``:
        the whole dataset (every setting).
    roll_deg : float
        Setting compared with the real trial (default its +2.5 deg).
    **kwargs
        Passed to :func:`tactile_statistics`.

    Returns
    -------
    dict
        The statistics of the demos at ``roll_deg`` (``dims_pooled`` over every record,
        channel names :data:`SIM_CHANNEL_NAMES`); each primitive row also holds
        ``c_roll_std_all``, the roll coupling term's std over every demo of the dataset,
        and the dict ``roll_deg`` and ``n_pooled``.

    Raises
    ------
    ValueError
        If no record is at ``roll_deg``.
    """
    records = list(records)
    recs = recordings_from_demo_records(records)
    mine = [r for r, d in zip(recs, records, strict=True)
            if abs(float(d.roll_deg) - roll_deg) < _TOL]
    if not mine:
        have = sorted({float(d.roll_deg) for d in records})
        raise ValueError(f"no simulated demo at {roll_deg:g} deg (the real trial's setting); "
                         f"the dataset has settings {have}")
    stats = tactile_statistics(mine, pooled=recs, channel_names=SIM_CHANNEL_NAMES, **kwargs)
    for prim, row in stats["primitives"].items():
        row["c_roll_std_all"] = float(np.concatenate([r.c_roll[prim] for r in recs]).std())
    stats["roll_deg"] = float(roll_deg)
    stats["n_pooled"] = len(recs)
    return stats


def cumulative_variance(x: np.ndarray) -> np.ndarray:
    """Cumulative variance share of the principal components of ``x`` (centred), (n_ch,)."""
    ev = principal_variances(x)
    total = float(ev.sum())
    return np.cumsum(ev) / total if total > 0 else np.zeros_like(ev)


# ---------------------------------------------------------------------------- comparison
#: Rows of :func:`compare`: (statistic key, label, per primitive?).
_ROWS: tuple[tuple[str, str, bool], ...] = (
    ("rms", "RMS of dS [counts]", True),
    ("top_share", "power share of the 6 strongest electrodes", True),
    ("pc1_share", "first-component share (one demo)", True),
    ("dims_one_demo", "PCA dims for 99 % (one demo)", True),
    ("dims_pooled", "PCA dims for 99 % (pooled)", True),
    ("white_noise", "white noise [counts]", True),
    ("strongest", "strongest electrodes (sign of mean dS)", True),
    ("loading_max", "primitive-1 loading: max excursion [counts]", False),
    ("loading_rising", "primitive-1 loading: rising share of the 6 largest", False),
    ("c_roll_std", "std of the roll coupling term", True),
)


def _strongest(row: Mapping[str, Any]) -> str:
    return " ".join(f"{e['name']}{'+' if e['sign'] > 0 else '-' if e['sign'] < 0 else '0'}"
                    for e in row["strongest"])


def _band(bands: Mapping[str, Any], key: str, prim: int | None) -> list[float] | None:
    if key not in bands:
        return None
    band = bands[key]
    if isinstance(band, Mapping):
        if prim not in band:
            return None
        band = band[prim]
    return [band[0], band[1]]


def compare(real_stats: Mapping[str, Any], sim_stats: Mapping[str, Any], *,
            bands: Mapping[str, Any] | None = None,
            real_c_roll_std: Mapping[int, float] | None = None) -> list[dict[str, Any]]:
    """Rows of the side-by-side table of two :func:`tactile_statistics` outputs.

    Parameters
    ----------
    real_stats : mapping
        Statistics of the real trial (:func:`real_statistics`).
    sim_stats : mapping
        Statistics of the simulated demos (:func:`simulated_statistics`; any
        :func:`tactile_statistics` output works, ``c_roll_std`` then being over its demos).
    bands : mapping, optional
        Calibration bands of the *simulated* values; default :data:`BANDS`.
    real_c_roll_std : mapping of int to float, optional
        The real roll coupling term's std per primitive; default
        :data:`PUBLISHED_C_ROLL_STD` (the authors' published values).

    Returns
    -------
    list of dict
        One row per statistic and primitive (``None`` for the primitive-1 loading): keys
        ``statistic`` (key), ``label``, ``primitive``, ``real``, ``simulated`` (float, int
        or, for ``strongest``, a string of names with the sign of their mean ``dS``),
        ``band`` (``[low, high]`` or None), ``inside`` (simulated value in the band, or
        None without a band) and ``note`` (where a value comes from, or ``""``).
        Statistics missing from either side are skipped.
    """
    bands = BANDS if bands is None else bands
    real_c = PUBLISHED_C_ROLL_STD if real_c_roll_std is None else real_c_roll_std
    prims = [p for p in real_stats["primitives"] if p in sim_stats["primitives"]]
    rows: list[dict[str, Any]] = []

    def add(key: str, label: str, prim: int | None, real: Any, sim: Any, note: str = ""
            ) -> None:
        band = _band(bands, key, prim) if key != "strongest" else None
        inside = None if band is None else bool(band[0] <= sim <= band[1])
        rows.append({"statistic": key, "label": label, "primitive": prim, "real": real,
                     "simulated": sim, "band": band, "inside": inside, "note": note})

    for key, label, per_prim in _ROWS:
        if not per_prim:
            rl, sl = real_stats.get("loading"), sim_stats.get("loading")
            if rl is None or sl is None:
                continue
            name = {"loading_max": "max_excursion", "loading_rising": "rising_share"}[key]
            add(key, label, None, rl[name], sl[name])
            continue
        for prim in prims:
            r, s = real_stats["primitives"][prim], sim_stats["primitives"][prim]
            if key == "strongest":
                add(key, label, prim, _strongest(r), _strongest(s))
            elif key == "c_roll_std":
                sim_c = s.get("c_roll_std_all", s.get("c_roll_std"))
                if sim_c is None or prim not in real_c:
                    continue
                where = ("all demos of the dataset" if "c_roll_std_all" in s
                         else "the compared demos")
                add(key, label, prim, float(real_c[prim]), sim_c,
                    f"real: the authors' published var_ground_truth std; simulated: {where}")
            elif key in r and key in s:
                note = ""
                if key == "dims_pooled":
                    note = ("real: its one demo; simulated: every demo of the dataset"
                            if "n_pooled" in sim_stats else "")
                add(key, label, prim, r[key], s[key], note)
    return rows


def _fmt(v: Any, key: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if key.startswith("dims") or isinstance(v, (int, np.integer)):
        return f"{float(v):g}"
    a = abs(float(v))
    return f"{v:.3f}" if a < 1 else f"{v:.2f}" if a < 10 else f"{v:.1f}"


def format_comparison(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows of :func:`compare` as a Markdown table (notes as footnotes below it)."""
    header = ["statistic", "prim", "real", "simulated", "band", "inside"]
    notes: list[str] = []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        label = r.get("label", r["statistic"])
        if r.get("note"):
            if r["note"] not in notes:
                notes.append(r["note"])
            label += f" [{notes.index(r['note']) + 1}]"
        key = r["statistic"]
        band = ("-" if r["band"] is None
                else f"{r['band'][0]:g} .. {r['band'][1]:g}")
        inside = "-" if r["inside"] is None else ("yes" if r["inside"] else "**no**")
        prim = "1" if r["primitive"] is None else str(r["primitive"])
        lines.append("| " + " | ".join([label, prim, _fmt(r["real"], key),
                                        _fmt(r["simulated"], key),
                                        band, inside]) + " |")
    if notes:
        lines.append("")
        lines += [f"[{k}] {n}  " for k, n in enumerate(notes, start=1)]
    return "\n".join(lines).rstrip()
