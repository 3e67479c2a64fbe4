"""Which electrodes move, and which way: the mean-``dS`` pattern and its statistics.

The sign-blind statistics of :mod:`.tactile_stats` (RMS, top-6 share, PCA) do not say
*which* electrodes carry the deviation, nor whether they rise or fall. This module
measures that, for a real trial or for simulated demos, from plain arrays:

* :func:`mean_ds_pattern`: the per-electrode mean of ``dS = S_actual - S_expected`` over
  a primitive, a 38-vector [counts];
* :func:`pattern_cosine`: the cosine of two such patterns (after
  :func:`align_channels` has put them in one channel order, by name);
* :func:`fluctuation_share`: RMS(x - its 1 s centred moving average) / RMS(x) for one
  electrode's ``dS`` x at 100 Hz, with 1 s trimmed at each end, i.e. how much of the
  deviation varies faster than about 1 Hz;
* :func:`pinned_fractions`: per channel, the fraction of samples within 2 % of the
  film law's saturation limit (a pinned electrode carries no information);
* :func:`pattern_statistics`: all of them per primitive, as a dict;
* :func:`pattern_rows` and :func:`format_pattern_rows`: a real trial against the
  simulated demos at its tilt, with the targets of :data:`PATTERN_TARGETS`.

Channel order is the caller's: every function takes the channel ``names`` it is given
(``CHANNEL_NAMES`` for a real trial, LF first; ``SIM_CHANNEL_NAMES`` for the simulator,
whose finger 0 is RF) and finds electrodes by name. The saturation limits are arguments
(for the simulator: ``asm_envs.sim.tactile.film_response_range``), so this module stays
on its floor: it imports numpy and :mod:`asm_envs._checks` only.

Nothing here fits or tunes anything; it only measures.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from asm_envs._checks import check_finite, require

__all__ = [
    "PATTERN_TARGETS",
    "align_channels",
    "fluctuation_share",
    "format_pattern_rows",
    "mean_ds_pattern",
    "pattern_cosine",
    "pattern_rows",
    "pattern_statistics",
    "pinned_fractions",
]

#: The targets of issue 21, item 3, on the *simulated* values at a real trial's tilt:
#: pattern cosine with the real trial, the strongest electrode and its sign, its share
#: of the ``dS`` power, how many times its mirror image it is, the largest pinned
#: fraction over channels (primitives 2-3 pooled), the top electrode's fluctuation share
#: (primitive 3 only), and the RMS of ``dS`` as a ratio to the real trial's (applied at
#: tilts other than the one issue 10's absolute bands were set at).
PATTERN_TARGETS: Mapping[str, Any] = MappingProxyType({
    "cosine_min": 0.7,
    "strongest": "RF6",
    "strongest_sign": 1,
    "electrode_share_min": 0.5,
    "asymmetry_min": 3.0,
    "pinned_max": 0.10,
    "fluctuation": (0.03, 0.3),
    "fluctuation_primitives": (3,),
    "rms_ratio": (0.5, 2.0),
})

_Arrays = np.ndarray | Sequence[np.ndarray]


# ---------------------------------------------------------------------------- basics
def _as_2d(ds: Any, name: str = "ds") -> np.ndarray:
    a = np.asarray(ds, dtype=np.float64)
    require(f"{name}.shape", a.shape, a.ndim == 2 and a.shape[0] >= 1, "(k >= 1, n_channels)")
    require(name, "non-finite values", bool(np.all(np.isfinite(a))), "finite values")
    return a


def _demos(x: _Arrays, name: str) -> list[np.ndarray]:
    """One array (one demo) or a sequence of arrays (several demos), as a list."""
    if isinstance(x, np.ndarray):
        return [_as_2d(x, name)]
    out = [_as_2d(a, f"{name}[{j}]") for j, a in enumerate(x)]
    require(name, len(out), len(out) >= 1, "an array or a non-empty sequence of arrays")
    width = {a.shape[1] for a in out}
    require(f"{name} channels", sorted(width), len(width) == 1, "one channel count")
    return out


def mean_ds_pattern(ds: np.ndarray) -> np.ndarray:
    """The per-electrode mean of ``dS`` over a primitive.

    Parameters
    ----------
    ds : ndarray, shape (k, n_channels)
        Sensor-trace deviation of one primitive, one row per sample [counts].

    Returns
    -------
    ndarray, shape (n_channels,)
        Mean of each channel over the samples [counts].
    """
    return _as_2d(ds).mean(axis=0)


def pattern_cosine(a: np.ndarray, b: np.ndarray) -> float:
    """Cosine of two patterns, ``a . b / (|a| |b|)`` (dimensionless, in [-1, 1]).

    Both must be in the same channel order (see :func:`align_channels`). The cosine is
    not centred: a pattern's sign and which channels carry it both count.

    Parameters
    ----------
    a, b : ndarray, shape (n_channels,)
        E.g. two :func:`mean_ds_pattern` outputs [counts].

    Returns
    -------
    float
        0.0 if either pattern is all zeros (it points nowhere).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    require("pattern sizes", (a.size, b.size), a.size == b.size and a.size >= 1,
            "two vectors of one size")
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na == 0.0 or nb == 0.0:
        return 0.0
    return float(np.clip(a @ b / (na * nb), -1.0, 1.0))


def align_channels(x: np.ndarray, names: Sequence[str], to_names: Sequence[str]
                   ) -> np.ndarray:
    """Reorder the last axis of ``x`` from channel order ``names`` into ``to_names``.

    E.g. a simulated pattern (``SIM_CHANNEL_NAMES``, RF first) into the real trial's
    order (``CHANNEL_NAMES``, LF first), so that the two can be compared element-wise.

    Parameters
    ----------
    x : ndarray, shape (..., n_channels)
        Any per-channel values, in the order ``names``.
    names, to_names : sequence of str
        The same channel names, in two orders.

    Returns
    -------
    ndarray, shape (..., n_channels)
    """
    names, to_names = list(names), list(to_names)
    require("channel names", (len(names), len(to_names)),
            sorted(names) == sorted(to_names) and len(set(names)) == len(names),
            "two orders of the same unique names")
    x = np.asarray(x)
    require("x.shape", x.shape, x.ndim >= 1 and x.shape[-1] == len(names),
            f"(..., {len(names)})")
    return x[..., [names.index(n) for n in to_names]]


def fluctuation_share(x: np.ndarray, *, rate_hz: float = 100.0, window_s: float = 1.0,
                      trim_s: float = 1.0) -> float | None:
    """``RMS(x - its centred moving average) / RMS(x)`` over the trimmed samples.

    The share of one electrode's deviation that varies faster than the moving average
    follows (about 1 Hz for the 1 s default): near 0 for a smooth step, near 1 for
    zero-mean fluctuation. The moving average is centred, over ``2 round(window_s
    rate_hz / 2) + 1`` samples (101 at 100 Hz, so that it is symmetric). Both RMS are
    over the samples left after trimming ``round(trim_s rate_hz)`` at each end, where
    the average never runs past the data.

    Parameters
    ----------
    x : ndarray, shape (k,)
        One electrode's ``dS`` [counts], sampled at ``rate_hz``.
    rate_hz : float, default 100
        Sample rate of ``x`` [Hz]; the BioTac electrodes update at 100 Hz.
    window_s : float, default 1
        Length of the moving average [s].
    trim_s : float, default 1
        Time trimmed at each end [s]; at least half the window.

    Returns
    -------
    float or None
        Dimensionless, >= 0. None if fewer than 2 samples are left after trimming (the
        primitive is shorter than ``2 trim_s`` plus a sample) or ``x`` is zero there.

    Notes
    -----
    On the authors' two real trials (primitive 3, RF6) this gives 0.32 and 0.10 at the
    100 Hz update rate (0.32 and 0.10 too on the 300 Hz rows at ``rate_hz=300``). Issue 21
    quotes 0.21 and 0.05: those are the 300 Hz rows read as 100 Hz samples
    (``rate_hz=100`` on 300 Hz data, a 1/3 s window and trim). The first trial's 0.32
    lies outside the issue's target band 0.03-0.3.
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    require("x", "non-finite values", bool(np.all(np.isfinite(x))), "finite values")
    rate_hz = check_finite("rate_hz", rate_hz, low=0.0, low_open=True)
    window_s = check_finite("window_s", window_s, low=0.0, low_open=True)
    trim_s = check_finite("trim_s", trim_s, low=0.0)
    half = int(round(0.5 * window_s * rate_hz))
    trim = int(round(trim_s * rate_hz))
    require("trim_s", trim_s, trim >= half, f">= window_s / 2 = {0.5 * window_s:g} s")
    n = x.size
    if n - 2 * trim < 2:
        return None
    width = 2 * half + 1
    c = np.concatenate([[0.0], np.cumsum(x)])
    ma = (c[width:] - c[:-width]) / width  # ma[j] is centred on sample j + half
    kept = x[trim:n - trim]
    smooth = ma[trim - half:n - trim - half]
    denom = float(np.sqrt(np.mean(kept**2)))
    if denom == 0.0:
        return None
    return float(np.sqrt(np.mean((kept - smooth) ** 2)) / denom)


def pinned_fractions(counts: _Arrays, saturation: tuple[Any, Any], *,
                     tolerance: float = 0.02) -> np.ndarray:
    """Per channel, the fraction of samples within ``tolerance`` of a saturation limit.

    A sample is pinned when the electrode's response above rest, ``delta``, is at least
    ``(1 - tolerance) rise`` or at most ``-(1 - tolerance) fall``: within 2 % (default)
    of the film law's largest rise or deepest fall.

    Parameters
    ----------
    counts : ndarray, shape (k, n_channels), or sequence of such
        The response relative to each electrode's resting value [counts] (for the
        simulator, the raw counts minus ``BioTacArray.baseline``); several arrays (demos,
        primitives) are pooled.
    saturation : (rise, fall)
        Largest rise and deepest fall of the response [counts], both > 0, scalars or
        per-channel arrays (n_channels,): for the simulator
        ``asm_envs.sim.tactile.film_response_range(film_counts, divider_ratio)``.
    tolerance : float, default 0.02
        Distance to the limit, as a fraction of it, in [0, 1).

    Returns
    -------
    ndarray, shape (n_channels,)
        Fractions in [0, 1].
    """
    x = np.concatenate(_demos(counts, "counts"))
    tolerance = check_finite("tolerance", tolerance, low=0.0, high=1.0, high_open=True)
    require("saturation", saturation, len(saturation) == 2, "a (rise, fall) pair")
    rise, fall = (np.broadcast_to(np.asarray(v, dtype=np.float64), (x.shape[1],))
                  for v in saturation)
    require("saturation", saturation,
            bool(np.all(rise > 0) and np.all(fall > 0) and np.all(np.isfinite(rise))
                 and np.all(np.isfinite(fall))), "finite limits > 0")
    pinned = (x >= (1.0 - tolerance) * rise) | (x <= -(1.0 - tolerance) * fall)
    return pinned.mean(axis=0)


# ---------------------------------------------------------------------------- statistics
def _index(names: Sequence[str], name: str) -> int | None:
    return list(names).index(name) if name in names else None


def _channel(i: int | None, names: Sequence[str], mean: np.ndarray, share: np.ndarray
             ) -> dict[str, Any] | None:
    """One channel's row: its name, mean ``dS`` [counts], sign and power share."""
    if i is None:
        return None
    return {"channel": i, "name": names[i], "mean": float(mean[i]),
            "sign": int(np.sign(mean[i])), "power_share": float(share[i])}


def pattern_statistics(
    ds_by_prim: Mapping[int, _Arrays],
    *,
    names: Sequence[str],
    saturation: tuple[Any, Any] | None = None,
    counts_by_prim: Mapping[int, _Arrays] | None = None,
    rate_hz: float = 100.0,
    electrode: str = "RF6",
    mirror: str = "LF16",
    window_s: float = 1.0,
    trim_s: float = 1.0,
    pinned_primitives: Sequence[int] = (2, 3),
    pinned_tolerance: float = 0.02,
    pinned_levels: Sequence[float] = (0.1, 0.9),
) -> dict[str, Any]:
    """The electrode-pattern statistics of a recording, per primitive.

    Parameters
    ----------
    ds_by_prim : mapping of int to ndarray (k, n_channels) or a sequence of such
        ``dS`` per primitive [counts] at ``rate_hz``: one demo, or several demos of one
        setting (pooled: their samples are concatenated, except for the fluctuation
        share, which is per demo and then the median).
    names : sequence of str
        Channel names in the order of the columns (e.g. ``CHANNEL_NAMES`` for a real
        trial, ``SIM_CHANNEL_NAMES`` for the simulator).
    saturation : (rise, fall), optional
        The film law's saturation limits [counts] (see :func:`pinned_fractions`); with
        ``counts_by_prim`` it gives the pinned-electrode statistic, else that is None.
    counts_by_prim : mapping of int to ndarray or a sequence of such, optional
        The response relative to rest [counts] of the same samples as ``ds_by_prim``,
        for the primitives ``pinned_primitives``.
    rate_hz : float, default 100
        Sample rate of ``dS`` [Hz] (the fluctuation share's window is in seconds).
    electrode : str, default "RF6"
        The electrode the real trials' deviation sits on.
    mirror : str, default "LF16"
        Its mirror image on the other finger.
    window_s, trim_s : float, default 1
        Moving-average length and trim of :func:`fluctuation_share` [s].
    pinned_primitives : sequence of int, default (2, 3)
        Primitives pooled into the pinned fractions.
    pinned_tolerance : float, default 0.02
        See :func:`pinned_fractions`.
    pinned_levels : sequence of float, default (0.1, 0.9)
        Fractions at which the pinned channels are counted.

    Returns
    -------
    dict
        ``{"names": [...], "primitives": {prim: row}, "pinned": dict or None}``. Each
        ``row`` has ``n_demos``, ``n_samples``, ``pattern`` (the pooled mean ``dS`` per
        channel, counts, in ``names`` order), ``rms`` (of ``dS`` over channels and
        samples, counts), ``strongest`` (the channel of largest ``|mean dS|``: ``channel``,
        ``name``, ``mean`` [counts], ``sign``, ``power_share``: its ``sum dS^2`` over the
        sum over every channel), ``electrode`` and ``mirror`` (``name``, ``mean``,
        ``power_share``; None if not in ``names``), ``ratio`` (``electrode`` mean over
        ``mirror`` mean; None if either is missing or the mirror's mean is 0),
        ``fluctuation_share`` (of the strongest channel; median over demos; None if
        every demo is too short) and ``fluctuation_share_per_demo``. ``pinned`` has
        ``primitives``, ``tolerance``, ``fraction`` (per channel), ``max``, ``max_name``
        and ``n_over`` (level -> number of channels above it).
    """
    names = [str(n) for n in names]
    require("ds_by_prim", len(ds_by_prim), len(ds_by_prim) >= 1, ">= 1 primitive")
    i_el, i_mi = _index(names, electrode), _index(names, mirror)
    out: dict[str, Any] = {"names": names, "primitives": {}, "pinned": None}
    for prim in sorted(ds_by_prim):
        demos = _demos(ds_by_prim[prim], f"ds_by_prim[{prim}]")
        require(f"ds_by_prim[{prim}] channels", demos[0].shape[1],
                demos[0].shape[1] == len(names), f"{len(names)} (one per name)")
        x = np.concatenate(demos)
        mean = x.mean(axis=0)
        power = np.sum(x**2, axis=0)
        total = max(float(power.sum()), 1e-300)
        top = int(np.argmax(np.abs(mean)))
        fl = [fluctuation_share(d[:, top], rate_hz=rate_hz, window_s=window_s,
                                trim_s=trim_s) for d in demos]
        fl_ok = [v for v in fl if v is not None]
        ratio = None
        if i_el is not None and i_mi is not None and mean[i_mi] != 0.0:
            ratio = float(mean[i_el] / mean[i_mi])
        out["primitives"][int(prim)] = {
            "n_demos": len(demos),
            "n_samples": int(x.shape[0]),
            "pattern": [float(v) for v in mean],
            "rms": float(np.sqrt(np.mean(x**2))),
            "strongest": _channel(top, names, mean, power / total),
            "electrode": _channel(i_el, names, mean, power / total),
            "mirror": _channel(i_mi, names, mean, power / total),
            "ratio": ratio,
            "fluctuation_share": float(np.median(fl_ok)) if fl_ok else None,
            "fluctuation_share_per_demo": fl,
        }
    if saturation is not None and counts_by_prim is not None:
        parts: list[np.ndarray] = []
        for prim in pinned_primitives:
            require("counts_by_prim", sorted(counts_by_prim), prim in counts_by_prim,
                    f"a mapping holding primitives {list(pinned_primitives)}")
            parts += _demos(counts_by_prim[prim], f"counts_by_prim[{prim}]")
        frac = pinned_fractions(parts, saturation, tolerance=pinned_tolerance)
        require("counts_by_prim channels", frac.size, frac.size == len(names),
                f"{len(names)} (one per name)")
        k = int(np.argmax(frac))
        out["pinned"] = {
            "primitives": [int(p) for p in pinned_primitives],
            "tolerance": float(pinned_tolerance),
            "fraction": [float(v) for v in frac],
            "max": float(frac[k]),
            "max_name": names[k],
            "n_over": {f"{lv:g}": int(np.sum(frac > lv)) for lv in pinned_levels},
        }
    return out


# ---------------------------------------------------------------------------- real vs sim
def _sign(s: int) -> str:
    return "+" if s > 0 else "-" if s < 0 else "0"


def pattern_rows(real: Mapping[str, Any], sim: Mapping[str, Any] | None, *,
                 apply_rms_ratio: bool = True, targets: Mapping[str, Any] | None = None,
                 other_real: Mapping[str, Any] | None = None,
                 other_label: str = "the other real trial",
                 no_sim_note: str = "no simulated demos at this tilt",
                 unsound: Sequence[str] = ()
                 ) -> list[dict[str, Any]]:
    """Rows of the pattern table: a real trial against the simulated demos at its tilt.

    Parameters
    ----------
    real : mapping
        :func:`pattern_statistics` of the real trial.
    sim : mapping or None
        :func:`pattern_statistics` of the simulated demos at the trial's tilt (any
        channel order: patterns are aligned by name), or None when there are none: each
        row then has ``simulated = None`` and the note ``no_sim_note``.
    apply_rms_ratio : bool, default True
        Give the RMS row the band ``targets["rms_ratio"]`` times the real RMS (issue 21
        sets it at 6.25 deg; at 2.5 deg issue 10's absolute band applies instead).
    targets : mapping, optional
        Default :data:`PATTERN_TARGETS`.
    other_real : mapping, optional
        :func:`pattern_statistics` of another real trial: the cosine row's ``real``
        value is then the cosine between the two real trials (else None).
    other_label : str
        How the cosine row's note names ``other_real``.
    no_sim_note : str
        Note of the rows when ``sim`` is None.
    unsound : sequence of str, optional
        The real trial's faulty channels (``RealTrial.faults.unsound``): the cosines run
        over the other channels only, and a ratio to an unsound mirror electrode is
        reported without a target, so no target rests on a wiring fault (issue 30).

    Returns
    -------
    list of dict
        Keys ``statistic``, ``label``, ``primitive`` (int, or ``"2-3"`` for the pinned
        fraction), ``real``, ``simulated``, ``band`` (``[low, high]`` with None for an
        open end, a string for the strongest electrode, or None), ``band_text``,
        ``inside`` (the simulated value meets the target; None without a band or a
        simulated value) and ``note``.
    """
    t = PATTERN_TARGETS if targets is None else targets
    rows: list[dict[str, Any]] = []
    bad = {str(n) for n in unsound}
    keep = np.array([n not in bad for n in real["names"]])
    sound_note = (f"over the {int(keep.sum())} sound channels (left out: "
                  f"{', '.join(n for n in real['names'] if n in bad)})" if bad else "")

    def add(key: str, label: str, prim: int | str, rv: Any, sv: Any, band: Any,
            band_text: str, inside: bool | None, note: str = "") -> None:
        if isinstance(band, list) and isinstance(rv, (int, float)) and not (
                (band[0] is None or rv >= band[0]) and (band[1] is None or rv <= band[1])):
            # A target the real robot itself misses is worth knowing before fitting to it.
            note = "; ".join(n for n in (note, "the real trial itself is outside the target")
                             if n)
        if sim is None:
            sv, inside = None, None
            note = "; ".join(n for n in (no_sim_note, note) if n)
        rows.append({"statistic": key, "label": label, "primitive": prim, "real": rv,
                     "simulated": sv, "band": band, "band_text": band_text,
                     "inside": None if band is None or sv is None else inside,
                     "note": note})

    want = f"{t['strongest']}{_sign(t['strongest_sign'])}"
    for prim, r in real["primitives"].items():
        s = None if sim is None else sim["primitives"].get(prim)
        if sim is not None and s is None:
            continue
        cos = None
        if sim is not None and s is not None:
            cos = pattern_cosine(np.asarray(r["pattern"])[keep],
                                 align_channels(np.asarray(s["pattern"]), sim["names"],
                                                real["names"])[keep])
        cos_r, cos_note = None, sound_note
        if other_real is not None and prim in other_real["primitives"]:
            cos_r = pattern_cosine(np.asarray(r["pattern"])[keep], align_channels(
                np.asarray(other_real["primitives"][prim]["pattern"]), other_real["names"],
                real["names"])[keep])
            cos_note = "; ".join(n for n in (f"real: the cosine with {other_label}",
                                             sound_note) if n)
        add("cosine", "cosine of the mean-dS pattern with the real trial", prim, cos_r, cos,
            [t["cosine_min"], None], f">= {t['cosine_min']:g}",
            cos is not None and cos >= t["cosine_min"], cos_note)

        def top(row: Mapping[str, Any]) -> str:
            e = row["strongest"]
            return f"{e['name']}{_sign(e['sign'])} ({e['mean']:+.0f})"

        st = None if s is None else top(s)
        add("strongest", "strongest electrode by abs(mean dS) (sign, mean)", prim, top(r), st,
            want, want, s is not None and s["strongest"]["name"] == t["strongest"]
            and s["strongest"]["sign"] == t["strongest_sign"])
        el = r["electrode"]
        if el is not None:
            sh = None if s is None or s["electrode"] is None else s["electrode"]["power_share"]
            lo = t["electrode_share_min"]
            add("electrode_share", f"{el['name']}'s share of the dS power", prim,
                el["power_share"], sh, [lo, None], f">= {lo:g}", sh is not None and sh >= lo)
        if el is not None and r["mirror"] is not None:
            def asym(row: Mapping[str, Any]) -> str:
                return (f"{row['ratio']:.2f}" if row["ratio"] is not None else "inf") + (
                    f" ({row['electrode']['mean']:+.0f} vs {row['mirror']['mean']:+.0f})")

            ok = None
            sv = None
            if s is not None and s["electrode"] is not None and s["mirror"] is not None:
                e, m = s["electrode"]["mean"], s["mirror"]["mean"]
                # "RF6 >= 3x LF16" with RF6 rising: a mirror that falls does not rescue
                # an electrode that is not 3x its size.
                ok = e > 0.0 and e >= t["asymmetry_min"] * abs(m)
                sv = asym(s)
            k = t["asymmetry_min"]
            mname = r["mirror"]["name"]
            if mname in bad:
                # the mirror is a faulty channel on this trial: reported, not a target
                add("asymmetry", f"{el['name']} / {mname} (mean dS)", prim, asym(r), sv,
                    None, "- (mirror unsound)", None,
                    f"{mname} is an unsound channel of this trial: no target")
            else:
                add("asymmetry", f"{el['name']} / {mname} (mean dS)", prim, asym(r), sv,
                    [k, None], f"{el['name']} > 0 and >= {k:g}x abs({mname})", ok)
        fl_r = r["fluctuation_share"]
        fl_s = None if s is None else s["fluctuation_share"]
        banded = prim in t["fluctuation_primitives"]
        lo, hi = t["fluctuation"]
        short = [w for w, v, row in (("real", fl_r, r), ("simulated", fl_s, s))
                 if row is not None and v is None]
        add("fluctuation_share", "top electrode's share of fluctuation above 1 Hz", prim,
            fl_r, fl_s, [lo, hi] if banded else None, f"{lo:g} .. {hi:g}" if banded else "-",
            fl_s is not None and lo <= fl_s <= hi,
            " and ".join(short) + ": too short to trim 1 s at each end" if short else "")
        rms_s = None if s is None else s["rms"]
        if apply_rms_ratio:
            a, b = t["rms_ratio"]
            band = [a * r["rms"], b * r["rms"]]
            add("rms", "RMS of dS [counts]", prim, r["rms"], rms_s, band,
                f"{band[0]:.1f} .. {band[1]:.1f} ({a:g}-{b:g}x real)",
                rms_s is not None and band[0] <= rms_s <= band[1])
        else:
            add("rms", "RMS of dS [counts]", prim, r["rms"], rms_s, None,
                "issue 10's band (table above)", None)
    pin = None if sim is None else sim.get("pinned")
    if sim is None or pin is not None:
        mx = None if pin is None else pin["max"]
        note = ""
        if pin is not None:
            over = ", ".join(f"{n} above {lv}" for lv, n in pin["n_over"].items())
            note = (f"simulated: largest on {pin['max_name']}; channels pinned for a share "
                    f"of the samples: {over}; real: the BioTac's saturation is not known")
        tol = 100 * (pin["tolerance"] if pin is not None else 0.02)
        add("pinned", f"largest pinned fraction over channels (within {tol:g} % of "
            "saturation)", "2-3", None, mx, [None, t["pinned_max"]],
            f"<= {t['pinned_max']:g}", mx is not None and mx <= t["pinned_max"], note)
    return rows


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    a = abs(float(v))
    if not math.isfinite(a):
        return str(v)
    return f"{v:.3f}" if a < 1 else f"{v:.2f}" if a < 10 else f"{v:.1f}"


def format_pattern_rows(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows of :func:`pattern_rows` as a Markdown table (notes as footnotes)."""
    header = ["pattern statistic", "prim", "real", "simulated", "target", "inside"]
    notes: list[str] = []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        label = r["label"]
        if r.get("note"):
            if r["note"] not in notes:
                notes.append(r["note"])
            label += f" [{notes.index(r['note']) + 1}]"
        inside = "-" if r["inside"] is None else ("yes" if r["inside"] else "**no**")
        lines.append("| " + " | ".join([label, str(r["primitive"]), _fmt(r["real"]),
                                        _fmt(r["simulated"]), r["band_text"], inside]) + " |")
    if notes:
        lines.append("")
        lines += [f"[{k}] {n}  " for k, n in enumerate(notes, start=1)]
    return "\n".join(lines).rstrip()
