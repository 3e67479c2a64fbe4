"""The tactile panel of the env's frames: both BioTacs' electrode maps, coloured by ``dS``.

What it draws
-------------
:func:`draw_tactile_panel` draws one map per finger, labelled ``LF`` and ``RF`` (the
calibration's finger map, ``docs/architecture.md``, section "Tactile channels": finger 0,
channels 0-18, is the right finger RF; finger 1, channels 19-37, the left finger LF). Each
of the 19 electrodes is a disc at its place on the skin, numbered as in the BioTac manual
and coloured by its deviation ``dS = S_actual - S_expected`` [counts] on a diverging scale
(blue below, white at, red above the expectation; :func:`diverging_colors`), with a colour
bar in counts. Saturated electrodes (:func:`saturated_electrodes`) get a black ring.
:func:`draw_overlay_strip` draws the strip of numbers that goes under the panel: the
primitive and its phase, the coupling term applied [rad], the roll misalignment [deg] and
the paint removed. :func:`draw_tactile_column` stacks the two.

The maps
--------
The electrode layout is the package's (:func:`asm_envs.sim.tactile.load_electrodes`, from
``asm_envs/data/biotac_electrodes.csv``), in the BioTac sensor frame (``docs/architecture.md``,
section "The BioTac sensor frame"). Each finger's skin is unrolled about the sensor's long
axis: down the map is the sensor's +x (the distal tip, at the bottom, as the fingers point
down at the board), across it the arc ``R atan2(y, -z)`` around the face, with ``R``
:data:`UNROLL_RADIUS_MM`. Both maps are drawn with world +x to the right, as the env's
``contact`` camera sees the hand, so the two fingers' lateral electrodes on the same side of
the blade sit on the same side of their maps (the fingers face each other, so finger 1's map
is finger 0's mirrored).

Only numpy and Pillow (which matplotlib, the ``viz`` extra, brings) are used; Pillow is
imported on the first drawing, so the env imports this module only when it draws a panel.
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from asm_envs._checks import check_all_finite, check_finite, check_int, check_shape, fail
from asm_envs.constants import ADC_MAX_COUNTS, ELECTRODES_PER_FINGER, N_FINGERS, N_TACTILE_CHANNELS
from asm_envs.sim.scene import finger_sensor_rotation
from asm_envs.sim.tactile import TactileConfig, load_electrodes

if TYPE_CHECKING:
    from PIL import ImageFont

__all__ = [
    "DEFAULT_VMAX_COUNTS",
    "FINGER_LABELS",
    "PRIMITIVE_NAMES",
    "SATURATION_FRACTION",
    "UNROLL_RADIUS_MM",
    "PanelLayout",
    "diverging_colors",
    "draw_overlay_strip",
    "draw_tactile_column",
    "draw_tactile_panel",
    "panel_layout",
    "saturated_electrodes",
]

#: Labels of the fingers, by simulated finger (finger 0 is the real robot's right finger).
FINGER_LABELS: tuple[str, ...] = ("RF", "LF")
#: Fingers from left to right in the panel: LF, then RF (the real trial's order).
_FINGER_ORDER = (1, 0)
#: Names of the skill's primitives (the env's docstring), by primitive number.
PRIMITIVE_NAMES: dict[int, str] = {1: "down to contact", 2: "rotate to flat contact",
                                   3: "scrape along +y"}
#: ``|dS|`` at the ends of the colour scale [counts]: the coupled primitives' ``dS`` spans
#: about +-40 counts at 10 deg, a lost contact or a hard press some hundreds.
DEFAULT_VMAX_COUNTS = 200.0
#: Fraction of the film's response range (:func:`asm_envs.sim.tactile.film_response_range`)
#: beyond which an electrode counts as saturated. The filtered reading only approaches the
#: closed film's value, so "at the limit" needs a margin.
SATURATION_FRACTION = 0.95
#: Radius of the skin's unrolling about the sensor's long axis [mm]: about the distance of
#: the electrodes from it, so the map keeps their spacing.
UNROLL_RADIUS_MM = 5.0
#: Electrode disc radius as a fraction of the smallest electrode spacing on the map.
_DISC_FRACTION = 0.40
#: Margin of the finger's outline around the outermost discs [mm].
_OUTLINE_MARGIN_MM = 1.1

# Colours (RGB, 0-255).
_BACKGROUND = (255, 255, 255)
_FINGER_FILL = (232, 228, 222)
_FINGER_EDGE = (178, 172, 164)
_DISC_EDGE = (105, 105, 105)
_RING = (0, 0, 0)
_TEXT = (30, 30, 30)
_TEXT_DIM = (110, 110, 110)
_STRIP_BACKGROUND = (32, 35, 41)
_STRIP_TEXT = (236, 238, 242)
_STRIP_DIM = (150, 156, 166)
_REMOVED_BAR = (96, 186, 124)  # paint removed: not the paint's blue, which means paint left
_BAR_TRACK = (70, 75, 85)

#: ColorBrewer's RdBu, reversed (blue for negative), with a pure white centre, so that
#: ``dS = 0`` is white. 11 stops from -vmax to +vmax.
_DIVERGING = np.array([
    (5, 48, 97), (33, 102, 172), (67, 147, 195), (146, 197, 222), (209, 229, 240),
    (255, 255, 255),
    (253, 219, 199), (244, 165, 130), (214, 96, 77), (178, 24, 43), (103, 0, 31),
], dtype=np.float64)


def diverging_colors(values: npt.ArrayLike, vmax: float = DEFAULT_VMAX_COUNTS
                     ) -> npt.NDArray[np.uint8]:
    """Blue-white-red colours of ``values`` on the scale ``[-vmax, vmax]``.

    Parameters
    ----------
    values : array_like of float
        Values [counts]; beyond ``+-vmax`` they take the end colours.
    vmax : float
        Half-range of the scale [counts], > 0.

    Returns
    -------
    ndarray of uint8, shape (``values.shape``, 3)
        RGB: negative blue, zero white (255, 255, 255), positive red.
    """
    vmax = check_finite("vmax", vmax, low=0.0, low_open=True)
    t = np.clip(np.asarray(values, dtype=np.float64) / vmax, -1.0, 1.0)
    pos = (t + 1.0) * 0.5 * (len(_DIVERGING) - 1)
    lo = np.minimum(np.floor(pos).astype(int), len(_DIVERGING) - 2)
    frac = (pos - lo)[..., None]
    rgb = _DIVERGING[lo] * (1.0 - frac) + _DIVERGING[lo + 1] * frac
    return np.rint(rgb).astype(np.uint8)


def saturated_electrodes(counts: npt.ArrayLike, baseline: npt.ArrayLike, *,
                         response_range: tuple[float, float] | None = None,
                         fraction: float = SATURATION_FRACTION) -> npt.NDArray[np.bool_]:
    """Which electrodes are saturated: their film closed or opened, or the ADC at its limit.

    An electrode's reading moves at most ``rise`` above its resting value (the skin has
    closed the fluid film) and ``fall`` below it (the film is fully open): the film's
    response range of the tactile model (``TactileConfig.response_range``; module
    docstring of :mod:`asm_envs.sim.tactile`, step 4). Beyond ``fraction`` of it, or at
    the 12-bit ADC's ends, the electrode no longer follows the load.

    Parameters
    ----------
    counts : array_like, shape (38,)
        Raw electrode counts, finger 0 first.
    baseline : array_like, shape (38,) or (2, 19)
        Resting counts of the electrodes (``ScrapingSim.tactile_model.baseline``).
    response_range : (float, float), optional
        Largest rise and deepest fall about rest [counts], both > 0; default: the
        default :class:`~asm_envs.sim.tactile.TactileConfig`'s.
    fraction : float
        Fraction of the range that counts as saturated, in (0, 1].

    Returns
    -------
    ndarray of bool, shape (38,)
    """
    check_shape("counts", counts, (N_TACTILE_CHANNELS,))
    base = np.asarray(baseline, dtype=np.float64).reshape(-1)
    check_shape("baseline", base, (N_TACTILE_CHANNELS,))
    if response_range is None:
        response_range = TactileConfig().response_range
    if isinstance(response_range, (str, bytes)) or not isinstance(
            response_range, (Sequence, np.ndarray)) or len(response_range) != 2:
        raise fail("response_range", response_range, "a (rise, fall) pair of counts > 0")
    rise, fall = (check_finite(f"response_range[{i}]", v, low=0.0, low_open=True)
                  for i, v in enumerate(response_range))
    fraction = check_finite("fraction", fraction, low=0.0, high=1.0, low_open=True)
    c = np.asarray(counts, dtype=np.float64)
    delta = c - base
    return ((delta >= fraction * rise) | (delta <= -fraction * fall)
            | (c <= 0.0) | (c >= ADC_MAX_COUNTS))


# ---------------------------------------------------------------------------- fonts
@functools.cache
def _font_file(bold: bool) -> str | None:
    """A DejaVu Sans file: matplotlib's copy (found without importing it), or the system's."""
    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    candidates = []
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin is not None:
        candidates.append(Path(spec.origin).parent / "mpl-data" / "fonts" / "ttf" / name)
    candidates.append(Path("/usr/share/fonts/truetype/dejavu") / name)
    for path in candidates:
        if path.is_file():
            return str(path)
    return None


@functools.cache
def _font(size: int, bold: bool = False) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """A scalable font of ``size`` px: DejaVu Sans if found, else Pillow's own."""
    from PIL import ImageFont

    path = _font_file(bold)
    if path is not None:
        try:
            return ImageFont.truetype(path, size)
        except (OSError, ImportError):  # a Pillow built without FreeType
            pass
    try:
        return ImageFont.load_default(size=size)  # Pillow >= 10.1 with FreeType
    except TypeError:  # older Pillow: the fixed bitmap font
        return ImageFont.load_default()


def _pil() -> Any:
    """Pillow's ``Image`` and ``ImageDraw`` modules, with a clear error when it is missing."""
    try:
        from PIL import Image, ImageDraw
    except ImportError as exc:  # pragma: no cover - Pillow comes with the viz extra
        raise ImportError("the tactile panel needs Pillow: pip install 'asm-envs[viz]' "
                          "(or pip install pillow)") from exc
    return Image, ImageDraw


# ---------------------------------------------------------------------------- layout
@functools.cache
def _unrolled_mm() -> tuple[np.ndarray, float]:
    """Map coordinates (across, down) [mm] of the 38 channels, and the disc radius [mm].

    Across is world +x (as the ``contact`` camera sees the hand): each finger's sensor y
    runs along world +x or -x (:func:`asm_envs.sim.scene.finger_sensor_rotation`).
    """
    pos, _ = load_electrodes()
    p = pos * 1e3
    arc = UNROLL_RADIUS_MM * np.arctan2(p[:, 1], -p[:, 2])
    out = np.empty((N_TACTILE_CHANNELS, 2))
    for f in range(N_FINGERS):
        sign = math.copysign(1.0, finger_sensor_rotation(f)[0, 1])
        rows = slice(f * ELECTRODES_PER_FINGER, (f + 1) * ELECTRODES_PER_FINGER)
        out[rows, 0] = sign * arc
        out[rows, 1] = p[:, 0]
    one = out[:ELECTRODES_PER_FINGER]
    gap = np.hypot(*(one[:, None, :] - one[None, :, :]).transpose(2, 0, 1))
    gap[np.diag_indices(ELECTRODES_PER_FINGER)] = np.inf
    return out, _DISC_FRACTION * float(gap.min())


@dataclass(frozen=True)
class PanelLayout:
    """Where :func:`draw_tactile_panel` puts things, in pixels (x right, y down).

    Attributes
    ----------
    centres : ndarray, shape (38, 2)
        Electrode disc centres ``(x, y)``, by channel (finger 0's 19 first).
    radius : float
        Disc radius [px].
    ring : float
        Width of the saturation ring around a disc [px].
    label_boxes : dict of str to (int, int, int, int)
        ``(x0, y0, x1, y1)`` of the finger labels ``"LF"`` and ``"RF"``.
    colorbar : (int, int, int, int)
        ``(x0, y0, x1, y1)`` of the colour bar; its top is ``+vmax``.
    label_size, small_size : int
        Font sizes of the finger labels and of the small text [px].
    outline : tuple of (float, float, float, float)
        Per map, left to right: the finger outline's centre ``(x, y)`` and half width
        and height [px].
    """

    centres: np.ndarray
    radius: float
    ring: float
    label_boxes: dict[str, tuple[int, int, int, int]]
    colorbar: tuple[int, int, int, int]
    label_size: int
    small_size: int
    outline: tuple[tuple[float, float, float, float], ...]


@functools.lru_cache(maxsize=64)
def panel_layout(width: int = 640, height: int = 360) -> PanelLayout:
    """The layout of a ``width`` x ``height`` panel (see :class:`PanelLayout`).

    Parameters
    ----------
    width, height : int
        Panel size [px], each in [64, 8192].
    """
    w = check_int("width", width, 64, 8192)
    h = check_int("height", height, 64, 8192)
    mm, r_mm = _unrolled_mm()
    label = max(10, min(64, round(0.085 * h)))
    small = max(8, min(40, round(0.05 * h)))
    top = round(1.75 * label)
    bottom = round(2.0 * small)
    cb_col = max(round(0.15 * w), 5 * small)  # the colour bar's column, tick labels included
    pad = max(4, round(0.02 * w))
    maps_w = w - cb_col - 2 * pad
    col_w = maps_w / N_FINGERS
    map_h = h - top - bottom
    # the outline of one finger's map [mm]: the discs and a margin
    one = mm[:ELECTRODES_PER_FINGER]
    half_across = float(np.abs(one[:, 0]).max()) + r_mm + _OUTLINE_MARGIN_MM
    down_lo = float(one[:, 1].min()) - r_mm - _OUTLINE_MARGIN_MM
    down_hi = float(one[:, 1].max()) + r_mm + _OUTLINE_MARGIN_MM
    scale = min(0.9 * col_w / (2.0 * half_across), 0.97 * map_h / (down_hi - down_lo))  # px/mm
    cy = top + 0.5 * map_h
    mid_down = 0.5 * (down_lo + down_hi)
    centres = np.empty((N_TACTILE_CHANNELS, 2))
    label_boxes: dict[str, tuple[int, int, int, int]] = {}
    outline = []
    for col, f in enumerate(_FINGER_ORDER):
        cx = pad + (col + 0.5) * col_w
        rows = slice(f * ELECTRODES_PER_FINGER, (f + 1) * ELECTRODES_PER_FINGER)
        centres[rows, 0] = cx + mm[rows, 0] * scale
        centres[rows, 1] = cy + (mm[rows, 1] - mid_down) * scale
        outline.append((cx, cy, half_across * scale, 0.5 * (down_hi - down_lo) * scale))
        label_boxes[FINGER_LABELS[f]] = (round(cx - 1.5 * label), round(0.2 * label),
                                         round(cx + 1.5 * label), round(1.55 * label))
    radius = r_mm * scale
    bar_w = max(6, round(0.16 * cb_col))
    bar_x0 = w - cb_col + round(0.12 * cb_col)
    bar = (bar_x0, round(top + 0.5 * small), bar_x0 + bar_w, round(h - bottom - 0.5 * small))
    return PanelLayout(centres=centres, radius=radius, ring=max(2.0, 0.2 * radius),
                       label_boxes=label_boxes, colorbar=bar, label_size=label,
                       small_size=small, outline=tuple(outline))


def _coverage(dist: np.ndarray, radius: float) -> np.ndarray:
    """Anti-aliased coverage of a disc of ``radius`` [px] at the distances ``dist`` [px]."""
    return np.clip(radius + 0.5 - dist, 0.0, 1.0)


def _rounded_box_distance(x: np.ndarray, y: np.ndarray, cx: float, cy: float, hw: float,
                          hh: float, r_tip: float, r_base: float) -> np.ndarray:
    """Signed distance [px] to a box with rounder corners at the bottom (the fingertip)."""
    px, py = np.abs(x - cx), y - cy
    r = np.where(py > 0.0, r_tip, r_base)
    qx, qy = px - hw + r, np.abs(py) - hh + r
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    return np.minimum(np.maximum(qx, qy), 0.0) + outside - r


@dataclass(frozen=True)
class _Static:
    """The parts of a panel that do not change between frames."""

    image: np.ndarray  # (H, W, 3) uint8
    boxes: tuple[tuple[slice, slice], ...]  # per channel: the disc's bounding box
    dist: tuple[np.ndarray, ...]  # per channel: distance to the centre over its box [px]
    digits: tuple[np.ndarray, ...]  # per channel: the number's coverage over its box


@functools.lru_cache(maxsize=8)  # a resized window asks for new sizes: keep a few
def _static(width: int, height: int, vmax: float, labels: bool) -> _Static:
    """Background, finger outlines, colour bar and labels; disc boxes and numbers."""
    Image, ImageDraw = _pil()
    lay = panel_layout(width, height)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64) + 0.5
    img = np.empty((height, width, 3), dtype=np.float64)
    img[:] = _BACKGROUND
    for cx, cy, hw, hh in lay.outline:
        d = _rounded_box_distance(xx, yy, cx, cy, hw, hh, r_tip=0.75 * hw, r_base=0.3 * hw)
        edge = np.clip(1.0 - np.abs(d + 0.5), 0.0, 1.0)[..., None]
        inside = np.clip(0.5 - d, 0.0, 1.0)[..., None]
        img = img * (1.0 - inside) + np.array(_FINGER_FILL) * inside
        img = img * (1.0 - edge) + np.array(_FINGER_EDGE) * edge
    x0, y0, x1, y1 = lay.colorbar
    ramp = np.linspace(vmax, -vmax, y1 - y0)
    img[y0:y1, x0:x1] = diverging_colors(ramp, vmax)[:, None, :]
    pil = Image.fromarray(np.rint(img).astype(np.uint8))
    draw = ImageDraw.Draw(pil)
    small = _font(lay.small_size)
    draw.rectangle((x0 - 1, y0 - 1, x1, y1), outline=_DISC_EDGE)
    for v in (vmax, 0.5 * vmax, 0.0, -0.5 * vmax, -vmax):
        y = y0 + (vmax - v) / (2.0 * vmax) * (y1 - y0 - 1)
        draw.line((x1, y, x1 + 4, y), fill=_DISC_EDGE)
        text = "0" if v == 0.0 else f"{v:+.0f}"
        draw.text((x1 + 7, y), text, font=small, fill=_TEXT, anchor="lm")
    if labels:
        big = _font(lay.label_size, bold=True)
        for name, (bx0, by0, bx1, by1) in lay.label_boxes.items():
            draw.text((0.5 * (bx0 + bx1), 0.5 * (by0 + by1)), name, font=big, fill=_TEXT,
                      anchor="mm")
        # the colour bar's title and the saturation key share the bar's column
        draw.text((0.5 * (x0 + x1), 0.5 * (lay.label_boxes["LF"][1]
                                          + lay.label_boxes["LF"][3])),
                  "dS", font=_font(lay.small_size, bold=True), fill=_TEXT, anchor="mm")
        draw.text((0.5 * (x0 + x1), y0 - 0.15 * lay.small_size), "counts", font=small,
                  fill=_TEXT_DIM, anchor="md")
        tip_y = height - 0.95 * lay.small_size
        for cx, _, _, _ in lay.outline:
            draw.text((cx, tip_y), "tip", font=small, fill=_TEXT_DIM, anchor="mm")
        # the saturation key, right-aligned under the colour bar
        r = 0.36 * lay.small_size
        key_x1 = width - max(3, round(0.01 * width))
        text_x0 = key_x1 - draw.textlength("saturated", font=small)
        kx = text_x0 - 1.5 * r
        draw.ellipse((kx - r, tip_y - r, kx + r, tip_y + r), fill=_BACKGROUND, outline=_RING,
                     width=max(2, round(0.4 * r)))
        draw.text((text_x0, tip_y), "saturated", font=small, fill=_TEXT, anchor="lm")
    base = np.asarray(pil, dtype=np.uint8)
    # per channel: the disc's box, distances, and its number's coverage
    boxes, dists, digits = [], [], []
    outer = lay.radius + lay.ring + 1.5
    num_font = _font(max(7, round(0.95 * lay.radius)), bold=True)
    for ch in range(N_TACTILE_CHANNELS):
        cx, cy = lay.centres[ch]
        ys = slice(max(0, math.floor(cy - outer)), min(height, math.ceil(cy + outer)))
        xs = slice(max(0, math.floor(cx - outer)), min(width, math.ceil(cx + outer)))
        boxes.append((ys, xs))
        dists.append(np.hypot(xx[ys, xs] - cx, yy[ys, xs] - cy).astype(np.float32))
        mask = Image.new("L", (xs.stop - xs.start, ys.stop - ys.start), 0)
        if labels and lay.radius >= 6.0:
            ImageDraw.Draw(mask).text((cx - xs.start, cy - ys.start),
                                      str(ch % ELECTRODES_PER_FINGER + 1), font=num_font,
                                      fill=255, anchor="mm")
        digits.append(np.asarray(mask, dtype=np.float32)[..., None] / 255.0)
    return _Static(image=base, boxes=tuple(boxes), dist=tuple(dists), digits=tuple(digits))


def draw_tactile_panel(ds: npt.ArrayLike, *, saturated: npt.ArrayLike | None = None,
                       vmax: float = DEFAULT_VMAX_COUNTS, width: int = 640,
                       height: int = 360, labels: bool = True) -> npt.NDArray[np.uint8]:
    """Both fingers' electrode maps coloured by ``dS`` (see the module docstring).

    Parameters
    ----------
    ds : array_like, shape (38,)
        Tactile deviation ``S_actual - S_expected`` [counts], finger 0 (RF) first.
    saturated : array_like of bool, shape (38,), optional
        Electrodes to ring in black (:func:`saturated_electrodes`); default none.
    vmax : float
        ``|dS|`` at the ends of the colour scale [counts], > 0.
    width, height : int
        Panel size [px], each in [64, 8192].
    labels : bool
        Draw the finger labels, the electrode numbers, the colour bar's title and the
        saturation key (off: the discs, outlines and colour bar only).

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
        The panel; :func:`panel_layout` says where each electrode is.
    """
    vmax = check_finite("vmax", vmax, low=0.0, high=1e6, low_open=True)
    width = check_int("width", width, 64, 8192)
    height = check_int("height", height, 64, 8192)
    check_shape("ds", ds, (N_TACTILE_CHANNELS,))
    values = np.asarray(ds, dtype=np.float64)
    check_all_finite("ds", values)
    if saturated is None:
        sat = np.zeros(N_TACTILE_CHANNELS, dtype=bool)
    else:
        check_shape("saturated", saturated, (N_TACTILE_CHANNELS,))
        sat = np.asarray(saturated, dtype=bool)
    static = _static(width, height, vmax, bool(labels))
    lay = panel_layout(width, height)
    img = static.image.copy()  # uint8: only the discs' boxes are blended in float
    colors = diverging_colors(values, vmax).astype(np.float32)
    # dark discs get white numbers, light ones black (relative luminance, Rec. 709)
    light = colors @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32) > 140.0
    ring = np.array(_RING, np.float32)
    edge = np.array(_DISC_EDGE, np.float32)
    for ch in range(N_TACTILE_CHANNELS):
        ys, xs = static.boxes[ch]
        d = static.dist[ch]
        region = img[ys, xs].astype(np.float32)
        rim = lay.radius + (lay.ring if sat[ch] else 1.0)
        a = _coverage(d, rim)[..., None]
        region = region * (1.0 - a) + (ring if sat[ch] else edge) * a
        a = _coverage(d, lay.radius)[..., None]
        region = region * (1.0 - a) + colors[ch] * a
        a = static.digits[ch]
        text = np.array(_TEXT if light[ch] else (255, 255, 255), np.float32)
        img[ys, xs] = np.rint(region * (1.0 - a) + text * a)
    return img


def _number(value: float, spec: str) -> str:
    """``value`` formatted by ``spec``, or ``"--"`` if it is not finite (a diverged sim)."""
    return format(value, spec) if math.isfinite(value) else "--"


def _coupling_text(coupling_rad: float | Sequence[float]) -> str:
    c = np.atleast_1d(np.asarray(coupling_rad, dtype=np.float64)).tolist()
    if len(c) == 1:
        return f"C roll {_number(c[0], '+.1f')} rad"
    if len(c) != 3:
        raise fail("coupling_rad", coupling_rad, "a float (roll) or 3 floats (x, y, z)")
    return "C rot (" + ", ".join(_number(v, "+.1f") for v in c) + ") rad"


def draw_overlay_strip(*, primitive: int, phase: float, coupling_rad: float | Sequence[float],
                       misalignment_deg: float, paint_removed: float,
                       time_s: float | None = None, width: int = 640, height: int = 120
                       ) -> npt.NDArray[np.uint8]:
    """The strip of numbers under the tactile panel.

    Parameters
    ----------
    primitive : {1, 2, 3}
        Current primitive (named as in :data:`PRIMITIVE_NAMES`).
    phase : float
        Its phase ``p`` (1 -> 0 over the primitive).
    coupling_rad : float or sequence of float
        Coupling term applied [rad]: the roll (a float), or the rotation about world
        x, y, z (three floats).
    misalignment_deg : float
        Roll misalignment of the blade [deg]; shown as ``--`` if not finite (as the
        coupling term), since a diverged simulation can still be drawn.
    paint_removed : float
        Fraction of the path's paint removed, in [0, 1] (drawn as a bar).
    time_s : float, optional
        Time since the skill started [s].
    width, height : int
        Strip size [px], each in [64, 8192] and [24, 8192].

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    Image, ImageDraw = _pil()
    width = check_int("width", width, 64, 8192)
    height = check_int("height", height, 24, 8192)
    prim = check_int("primitive", primitive, 1, 3)
    p = check_finite("phase", phase)
    mis = float(misalignment_deg)
    paint = check_finite("paint_removed", paint_removed, low=0.0, high=1.0)
    img = Image.new("RGB", (width, height), _STRIP_BACKGROUND)
    draw = ImageDraw.Draw(img)
    head = f"P{prim} {PRIMITIVE_NAMES[prim]}"
    tail = f"p {p:.2f}" + ("" if time_s is None else f"   t {time_s:.2f} s")
    coupling = _coupling_text(coupling_rad)
    misaligned = f"roll misalignment {_number(mis, '+.2f')} deg"
    paint_text = f"paint removed {100.0 * paint:3.0f} %"
    # three lines in two columns: the largest font (<= height / 4.4) at which each fits
    size = max(8, min(48, round(height / 4.4)))
    while True:
        font, bold = _font(size), _font(size, bold=True)
        pad = max(4, round(0.6 * size))
        half = 0.5 * width - 1.5 * pad
        fits = (draw.textlength(head, font=bold) + draw.textlength(tail, font=font)
                <= width - 3 * pad
                and max(draw.textlength(t, font=font) for t in (coupling, misaligned,
                                                                 paint_text)) <= half)
        if fits or size <= 8:
            break
        size -= 1
    line = 1.3 * size
    col2 = 0.5 * width + 0.5 * pad
    y1 = 0.5 * (height - 2.0 * line)
    draw.text((pad, y1), head, font=bold, fill=_STRIP_TEXT, anchor="lm")
    draw.text((width - pad, y1), tail, font=font, fill=_STRIP_DIM, anchor="rm")
    y2 = y1 + line
    draw.text((pad, y2), coupling, font=font, fill=_STRIP_TEXT, anchor="lm")
    draw.text((col2, y2), misaligned, font=font, fill=_STRIP_TEXT, anchor="lm")
    y3 = y2 + line
    draw.text((pad, y3), paint_text, font=font, fill=_STRIP_TEXT, anchor="lm")
    bx0, bx1 = col2, width - pad
    bh = max(4, round(0.55 * size))
    draw.rectangle((bx0, y3 - bh / 2, bx1, y3 + bh / 2), fill=_BAR_TRACK)
    if paint > 0.0:
        draw.rectangle((bx0, y3 - bh / 2, bx0 + paint * (bx1 - bx0), y3 + bh / 2),
                       fill=_REMOVED_BAR)
    return np.asarray(img, dtype=np.uint8).copy()


def draw_tactile_column(ds: npt.ArrayLike, *, saturated: npt.ArrayLike | None = None,
                        primitive: int, phase: float, coupling_rad: float | Sequence[float],
                        misalignment_deg: float, paint_removed: float,
                        time_s: float | None = None, vmax: float = DEFAULT_VMAX_COUNTS,
                        width: int = 640, height: int = 480, strip_fraction: float = 0.25
                        ) -> npt.NDArray[np.uint8]:
    """:func:`draw_tactile_panel` above :func:`draw_overlay_strip`, ``width`` x ``height``.

    Parameters
    ----------
    ds, saturated, vmax
        As in :func:`draw_tactile_panel`.
    primitive, phase, coupling_rad, misalignment_deg, paint_removed, time_s
        As in :func:`draw_overlay_strip`.
    width, height : int
        Size of the whole column [px], each in [64, 8192] and [96, 8192].
    strip_fraction : float
        Fraction of ``height`` the strip takes, in [0.1, 0.5].

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    height = check_int("height", height, 96, 8192)
    frac = check_finite("strip_fraction", strip_fraction, low=0.1, high=0.5)
    strip_h = max(24, round(frac * height))
    panel = draw_tactile_panel(ds, saturated=saturated, vmax=vmax, width=width,
                               height=height - strip_h)
    strip = draw_overlay_strip(primitive=primitive, phase=phase, coupling_rad=coupling_rad,
                               misalignment_deg=misalignment_deg, paint_removed=paint_removed,
                               time_s=time_s, width=width, height=strip_h)
    return np.concatenate([panel, strip], axis=0)
