"""Side-by-side videos of episodes: labelled columns of the env's render panels.

What it makes
-------------
A frame of :func:`compose_side_by_side` puts one column per episode next to the others.
Each column is a title bar (the policy's name, a line saying what it is, and an accent
stripe in the colour the trace figures give that policy) above the env's
``render_panels`` stacked top to bottom (:func:`stack_panels`: the env composes its
panels left to right, which would make three episodes far too wide). A caption line
under the columns says what the video shows and at what speed (:func:`timing_text`).

:func:`write_gif` writes the frames as a GIF with one palette for the whole video (so
that a colour does not flicker between frames and the unchanged pixels compress), and
:func:`write_mp4` as an H.264 MP4 through imageio's ffmpeg plugin (``imageio-ffmpeg``,
in the ``viz`` extra); :func:`mp4_unavailable` says why it cannot, if it cannot. Both
hold the last frame for ``hold_last_s`` seconds, so that a looping GIF shows how each
episode ended before it starts again. :func:`write_side_by_side` does it all for a set
of episodes, and writes one frame as a PNG too.

:class:`FrameStore` keeps an episode's frames zlib-compressed: three episodes of 200
frames at 400 x 600 px are 430 MB raw, a few tens of MB compressed (the panels are mostly
flat colour).

Only numpy, Pillow and (for the MP4) imageio are used; the env's policies and rollouts are
the caller's (``asm-envs closed-loop``: ``feedback_models.closed_loop_video``).
"""

from __future__ import annotations

import functools
import importlib.util
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from asm_envs._checks import check_finite, check_int, fail, require
from asm_envs.atomic import atomic_path
from asm_envs.envs.tactile_panel import _font, _pil, diverging_colors

__all__ = [
    "CAPTION_HEIGHT",
    "COLUMN_PANELS",
    "HOLD_LAST_S",
    "TITLE_HEIGHT",
    "FrameStore",
    "VideoFiles",
    "caption_bar",
    "compose_side_by_side",
    "mp4_unavailable",
    "pad_episodes",
    "playback_speed",
    "scale_colors",
    "speed_text",
    "stack_panels",
    "timing_text",
    "title_bar",
    "write_gif",
    "write_mp4",
    "write_png",
    "write_side_by_side",
]

#: The env's ``render_panels`` of one column: the contact camera shows the blade's roll
#: against the board and the paint it leaves; the tactile panel what the fingertips feel.
COLUMN_PANELS: tuple[str, ...] = ("contact", "tactile")
#: Height of a column's title bar [px].
TITLE_HEIGHT = 48
#: Height of the caption line under the columns [px] (with a 48 px title bar and two
#: 300 px panels, the frame is 672 px high, a multiple of 16 as H.264 prefers).
CAPTION_HEIGHT = 24
#: How long the last frame is held at the end of a video [s].
HOLD_LAST_S = 1.5

_TITLE_BACKGROUND = (32, 35, 41)  # the tactile panel's strip: the bars read as one frame
_TITLE_TEXT = (236, 238, 242)
_TITLE_DIM = (165, 171, 181)
_SEPARATOR = (32, 35, 41)
_CAPTION_BACKGROUND = (245, 245, 245)
_CAPTION_TEXT = (40, 40, 40)
#: The GIF's transparent palette index: "as in the previous frame" (see write_gif).
_TRANSPARENT = 255


@dataclass(frozen=True)
class VideoFiles:
    """What :func:`write_side_by_side` wrote for one video.

    Attributes
    ----------
    gif : Path
        The GIF.
    mp4 : Path or None
        The MP4, or None if it was not written (``mp4_skipped`` says why).
    frames : int
        Frames of the video, the held last frame once.
    fps : float
        Frame rate [frames/s].
    timing : str
        Playback speed against the episode's time and how it is made
        (:func:`timing_text`).
    mp4_skipped : str or None
        Why there is no MP4.
    still : Path or None
        A PNG of one representative frame (full colour, not the GIF's palette), if one
        was written.
    """

    gif: Path
    mp4: Path | None
    frames: int
    fps: float
    timing: str
    mp4_skipped: str | None = None
    still: Path | None = None

    @property
    def paths(self) -> list[Path]:
        """The files written: the GIF, then the MP4 and the still if there are."""
        return [self.gif] + [p for p in (self.mp4, self.still) if p is not None]

    def describe(self) -> str:
        """One line per file: its path and size, and the timing (for a script to print)."""
        lines = [f"side-by-side video ({self.timing}; {self.frames} frames):"]
        for path in self.paths:
            lines.append(f"  {path} ({path.stat().st_size / 1e6:.1f} MB)")
        if self.mp4 is None and self.mp4_skipped:
            lines.append(f"  no MP4: {self.mp4_skipped}")
        return "\n".join(lines)


def playback_speed(every: int, fps: float, env_hz: float) -> float:
    """Playback speed of a video of every ``every``-th step of a ``env_hz`` env at ``fps``.

    Parameters
    ----------
    every : int
        Env steps per frame, >= 1.
    fps : float
        Frame rate of the video [frames/s], > 0.
    env_hz : float
        Env step rate [steps/s], > 0 (the scraping env's is 100 Hz).

    Returns
    -------
    float
        Episode seconds per video second: 1 is real time, 2 twice as fast.
    """
    every = check_int("every", every, 1)
    fps = check_finite("fps", fps, low=0.0, low_open=True)
    env_hz = check_finite("env_hz", env_hz, low=0.0, low_open=True)
    return every * fps / env_hz


def speed_text(speed: float) -> str:
    """``"real time"`` at speed 1 (within 0.5 %), else e.g. ``"2x real time"``."""
    speed = check_finite("speed", speed, low=0.0, low_open=True)
    if abs(speed - 1.0) <= 5e-3:
        return "real time"
    return f"{speed:.3g}x real time"


def timing_text(every: int, fps: float, env_hz: float) -> str:
    """How a video plays, e.g. ``"real time: every 5th step of the 100 Hz env at 20 fps"``.

    Parameters
    ----------
    every, fps, env_hz
        As in :func:`playback_speed`.
    """
    speed = speed_text(playback_speed(every, fps, env_hz))
    nth = {1: "every step", 2: "every 2nd step", 3: "every 3rd step"}.get(
        int(every), f"every {int(every)}th step")
    return f"{speed}: {nth} of the {env_hz:g} Hz env at {fps:g} fps"


def stack_panels(frame: npt.ArrayLike, n_panels: int) -> npt.NDArray[np.uint8]:
    """An env frame of ``n_panels`` panels side by side, restacked top to bottom.

    Parameters
    ----------
    frame : array_like of uint8, shape (H, n_panels * W, 3)
        A frame of ``env.render()`` (its panels are ``W`` x ``H`` each, left to right).
    n_panels : int
        Number of panels, >= 1 (``len(env.render_panels)``).

    Returns
    -------
    ndarray of uint8, shape (n_panels * H, W, 3)
    """
    img = np.asarray(frame)
    n = check_int("n_panels", n_panels, 1)
    if img.ndim != 3 or img.shape[2] != 3 or img.shape[1] % n:
        raise fail("frame.shape", img.shape, f"(H, {n} * W, 3): {n} panels side by side")
    return np.ascontiguousarray(np.concatenate(np.split(img, n, axis=1), axis=0))


def _fit_font(draw, text: str, width: float, size: int, *, bold: bool = False):
    """The largest font of at most ``size`` px in which ``text`` fits in ``width`` px."""
    while True:
        font = _font(size, bold=bold)
        if size <= 8 or draw.textlength(text, font=font) <= width:
            return font
        size -= 1


def title_bar(title: str, width: int, height: int = TITLE_HEIGHT, *, subtitle: str = "",
              accent: tuple[int, int, int] | None = None) -> npt.NDArray[np.uint8]:
    """A column's title bar: ``title`` in bold, ``subtitle`` under it, an accent stripe.

    Parameters
    ----------
    title : str
        The column's name, e.g. ``"PMNN-adapted"``; not empty.
    width, height : int
        Bar size [px], in [64, 8192] and [16, 1024].
    subtitle : str
        A line saying what the column is (empty: the title alone, centred).
    accent : (int, int, int), optional
        RGB of a stripe along the bar's top (the policy's colour in the trace figures).

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    Image, ImageDraw = _pil()
    width = check_int("width", width, 64, 8192)
    height = check_int("height", height, 16, 1024)
    require("title", title, isinstance(title, str) and bool(title.strip()), "a non-empty str")
    img = Image.new("RGB", (width, height), _TITLE_BACKGROUND)
    draw = ImageDraw.Draw(img)
    stripe = max(2, round(0.08 * height)) if accent is not None else 0
    if accent is not None:
        draw.rectangle((0, 0, width, stripe - 1), fill=tuple(int(c) for c in accent))
    pad = max(4, round(0.03 * width))
    room = width - 2 * pad
    inner = height - stripe
    if subtitle:
        big = _fit_font(draw, title, room, round(0.42 * inner), bold=True)
        small = _fit_font(draw, subtitle, room, round(0.27 * inner))
        draw.text((width / 2, stripe + 0.36 * inner), title, font=big, fill=_TITLE_TEXT,
                  anchor="mm")
        draw.text((width / 2, stripe + 0.78 * inner), subtitle, font=small, fill=_TITLE_DIM,
                  anchor="mm")
    else:
        big = _fit_font(draw, title, room, round(0.55 * inner), bold=True)
        draw.text((width / 2, stripe + inner / 2), title, font=big, fill=_TITLE_TEXT,
                  anchor="mm")
    return np.asarray(img, dtype=np.uint8).copy()


def caption_bar(text: str, width: int, height: int = CAPTION_HEIGHT) -> npt.NDArray[np.uint8]:
    """A one-line caption, centred, its font shrunk until it fits.

    Parameters
    ----------
    text : str
        The caption.
    width, height : int
        Bar size [px], in [64, 8192] and [12, 1024].

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    Image, ImageDraw = _pil()
    width = check_int("width", width, 64, 8192)
    height = check_int("height", height, 12, 1024)
    img = Image.new("RGB", (width, height), _CAPTION_BACKGROUND)
    draw = ImageDraw.Draw(img)
    font = _fit_font(draw, text, width - 2 * max(4, round(0.01 * width)), round(0.58 * height))
    draw.text((width / 2, height / 2), text, font=font, fill=_CAPTION_TEXT, anchor="mm")
    return np.asarray(img, dtype=np.uint8).copy()


@functools.lru_cache(maxsize=16)
def _cached_title(title: str, width: int, height: int, subtitle: str,
                  accent: tuple[int, int, int] | None) -> npt.NDArray[np.uint8]:
    """:func:`title_bar`, drawn once per video (every frame has the same bars)."""
    bar = title_bar(title, width, height, subtitle=subtitle, accent=accent)
    bar.flags.writeable = False  # shared between calls
    return bar


@functools.lru_cache(maxsize=8)
def _cached_caption(text: str, width: int, height: int) -> npt.NDArray[np.uint8]:
    """:func:`caption_bar`, drawn once per video."""
    bar = caption_bar(text, width, height)
    bar.flags.writeable = False
    return bar


def compose_side_by_side(columns: Sequence[npt.ArrayLike], titles: Sequence[str], *,
                         subtitles: Sequence[str] | None = None,
                         accents: Sequence[tuple[int, int, int] | None] | None = None,
                         caption: str | None = None, title_height: int = TITLE_HEIGHT,
                         caption_height: int = CAPTION_HEIGHT) -> npt.NDArray[np.uint8]:
    """One frame: the ``columns`` left to right, each under its title bar, a caption below.

    Parameters
    ----------
    columns : sequence of array_like of uint8, each shape (H, W_i, 3)
        One image per column (e.g. :func:`stack_panels` of an env frame), all ``H`` high.
    titles : sequence of str
        Title of each column (:func:`title_bar`).
    subtitles : sequence of str, optional
        The line under each title.
    accents : sequence of (int, int, int) or None, optional
        Each column's accent colour.
    caption : str, optional
        The caption line under the columns (none if None).
    title_height, caption_height : int
        Heights of the bars [px].

    Returns
    -------
    ndarray of uint8, shape (title_height + H [+ caption_height], sum(W_i), 3)
        A 2 px line separates the columns (drawn over their edges, so that the frame
        keeps the columns' total width).
    """
    cols = [np.asarray(c, dtype=np.uint8) for c in columns]
    n = len(cols)
    require("columns", f"{n} images", n >= 1, ">= 1 image")
    require("titles", titles, len(titles) == n, f"{n} titles, one per column")
    subs = list(subtitles) if subtitles is not None else [""] * n
    accs = list(accents) if accents is not None else [None] * n
    require("subtitles", subtitles, len(subs) == n, f"{n} subtitles, one per column")
    require("accents", accents, len(accs) == n, f"{n} accents, one per column")
    heights = {c.shape[0] for c in cols}
    if len(heights) != 1 or any(c.ndim != 3 or c.shape[2] != 3 for c in cols):
        raise fail("columns", [c.shape for c in cols], "(H, W, 3) images of one height H")
    parts = [np.concatenate([_cached_title(t, c.shape[1], title_height, s,
                                           None if a is None else tuple(int(v) for v in a)),
                             c])
             for c, t, s, a in zip(cols, titles, subs, accs, strict=True)]
    frame = np.concatenate(parts, axis=1)
    x = 0
    for c in cols[:-1]:
        x += c.shape[1]
        frame[:, x - 1:x + 1] = _SEPARATOR
    if caption is not None:
        frame = np.concatenate([frame, _cached_caption(caption, frame.shape[1],
                                                       caption_height)])
    return frame


class FrameStore:
    """An episode's frames, kept zlib-compressed (see the module docstring).

    Examples
    --------
    >>> store = FrameStore()
    >>> store.append(np.zeros((4, 6, 3), np.uint8))
    >>> len(store), store[0].shape
    (1, (4, 6, 3))
    """

    def __init__(self) -> None:
        self._frames: list[tuple[bytes, tuple[int, ...]]] = []

    def append(self, frame: npt.ArrayLike) -> None:
        """Store a copy of ``frame`` (uint8)."""
        img = np.ascontiguousarray(frame, dtype=np.uint8)
        # level 1: most of the size reduction of level 9 at a fraction of its time
        self._frames.append((zlib.compress(img.tobytes(), 1), img.shape))

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, i: int) -> npt.NDArray[np.uint8]:
        data, shape = self._frames[i]
        return np.frombuffer(zlib.decompress(data), dtype=np.uint8).reshape(shape)

    @property
    def nbytes(self) -> int:
        """Compressed size of the stored frames [bytes]."""
        return sum(len(d) for d, _ in self._frames)


def pad_episodes(lengths: Sequence[int]) -> list[list[int]]:
    """Frame indices of each episode on the longest one's clock.

    An episode that ended earlier (e.g. the tool lost) holds its last frame while the
    others play on, so that every column keeps the same time.

    Parameters
    ----------
    lengths : sequence of int
        Frames per episode, each >= 1.

    Returns
    -------
    list of list of int
        Per episode, ``max(lengths)`` indices into its frames.

    Examples
    --------
    >>> pad_episodes([3, 2])
    [[0, 1, 2], [0, 1, 1]]
    """
    n = [check_int(f"lengths[{i}]", v, 1) for i, v in enumerate(lengths)]
    longest = max(n)
    return [[min(k, m - 1) for k in range(longest)] for m in n]


def _hold_frames(fps: float, hold_last_s: float) -> int:
    """Extra copies of the last frame that hold it ``hold_last_s`` s at ``fps``."""
    return round(check_finite("hold_last_s", hold_last_s, low=0.0, high=60.0) * fps)


def scale_colors(n: int = 64) -> npt.NDArray[np.uint8]:
    """``n`` colours along the tactile panel's diverging scale, blue to white to red.

    For :func:`write_gif`'s ``fixed_colors``: the electrode discs and the colour bar take
    their colours from this scale (:func:`asm_envs.envs.tactile_panel.diverging_colors`).
    """
    n = check_int("n", n, 2, 254)
    return diverging_colors(np.linspace(-1.0, 1.0, n), vmax=1.0)


def write_gif(frames: Iterable[npt.ArrayLike], path: str | Path, *, fps: float,
              hold_last_s: float = HOLD_LAST_S, colors: int = 255,
              palette_samples: int = 12, fixed_colors: npt.ArrayLike | None = None) -> Path:
    """Write ``frames`` as a looping GIF with one palette, atomically.

    The palette holds the ``fixed_colors`` and, for the rest, a median cut of
    ``palette_samples`` frames spread over the video. A median cut gives its colours to
    the largest areas, so the few pixels of the electrode discs would get none of their
    own and turn brown or grey: hence the fixed colours (e.g. the tactile panel's colour
    scale, :func:`scale_colors`). Every frame is mapped to the palette without
    dithering, so that a pixel that does not
    change keeps its palette index. After the first frame, those pixels are written as
    the transparent index over the previous frame (disposal 1, "leave in place"): the
    panels' backgrounds, the labels and the still parts of the scene then cost nearly
    nothing, which makes the GIF about a quarter of the size of full frames, and the
    decoded frames are exactly the quantized ones.

    Parameters
    ----------
    frames : iterable of array_like of uint8, each shape (H, W, 3)
        The frames, all of one size (consumed once, kept as palette indices).
    path : str or Path
        The GIF to write (its folder is created).
    fps : float
        Frame rate [frames/s], in (0, 100]; GIF delays are whole centiseconds, so a rate
        that does not divide 100 plays slightly off.
    hold_last_s : float
        How long the last frame is shown before the loop restarts [s], in [0, 60].
    colors : int
        Palette size, in [16, 255] (index 255 is kept for transparency).
    palette_samples : int
        Frames the palette is computed from, >= 1.
    fixed_colors : array_like of uint8, shape (k, 3), optional
        Colours the palette must hold, k < ``colors``.

    Returns
    -------
    Path
        ``path``.
    """
    Image, _ = _pil()
    fps = check_finite("fps", fps, low=0.0, high=100.0, low_open=True)
    colors = check_int("colors", colors, 16, 255)
    palette_samples = check_int("palette_samples", palette_samples, 1)
    hold = _hold_frames(fps, hold_last_s)
    rgb = [np.asarray(f, dtype=np.uint8) for f in frames]
    require("frames", f"{len(rgb)} frames", len(rgb) >= 1, ">= 1 frame")
    shapes = {f.shape for f in rgb}
    if len(shapes) != 1 or rgb[0].ndim != 3 or rgb[0].shape[2] != 3:
        raise fail("frames", sorted(shapes), "(H, W, 3) uint8 frames of one size")
    picks = np.unique(np.linspace(0, len(rgb) - 1, min(palette_samples, len(rgb))).astype(int))
    # every other pixel of the samples: the same colours, a quarter of the quantizer's work
    sample = np.concatenate([rgb[i][::2, ::2] for i in picks], axis=0)
    fixed = np.zeros((0, 3), np.uint8) if fixed_colors is None else np.asarray(fixed_colors)
    if fixed.ndim != 2 or fixed.shape[1] != 3 or len(fixed) >= colors:
        raise fail("fixed_colors.shape", fixed.shape, f"(k, 3) with k < colors={colors}")
    cut = Image.fromarray(sample).quantize(colors=colors - len(fixed),
                                           method=Image.Quantize.MEDIANCUT)
    used = [int(v) for v in fixed.astype(np.uint8).ravel()]
    used += cut.getpalette()[:3 * (colors - len(fixed))]
    n_used = len(used) // 3  # <= colors <= 255: index 255 stays free for transparency
    palette = used + [0] * (3 * (256 - n_used))
    # the quantizer's palette repeats the last colour up to 256 entries; a pixel mapped to
    # a repeat is moved back to the original entry below, so index 255 is never a colour
    quantizer = Image.new("P", (1, 1))
    quantizer.putpalette(used + used[-3:] * (256 - n_used))
    images, previous = [], None
    for f in rgb:
        index = np.minimum(np.asarray(Image.fromarray(f).quantize(
            palette=quantizer, dither=Image.Dither.NONE)), n_used - 1)
        delta = index
        if previous is not None:
            delta = index.copy()
            delta[index == previous] = _TRANSPARENT
        previous = index
        img = Image.frombytes("P", (delta.shape[1], delta.shape[0]), delta.tobytes())
        img.putpalette(palette)
        images.append(img)
    del rgb  # the RGB frames are no longer needed; the palette images are a third
    step_ms = 1000.0 / fps
    durations = [round(step_ms)] * len(images)
    durations[-1] = round(step_ms * (1 + hold))
    path = Path(path)
    with atomic_path(path, suffix=".gif") as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=durations, loop=0, optimize=False, disposal=1,
                       transparency=_TRANSPARENT)
    return path


def write_png(frame: npt.ArrayLike, path: str | Path) -> Path:
    """Write one RGB ``frame`` (uint8, (H, W, 3)) as a PNG, atomically; ``path``."""
    Image, _ = _pil()
    img = np.asarray(frame, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise fail("frame.shape", img.shape, "(H, W, 3)")
    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray(img).save(tmp, format="PNG", optimize=True)
    return path


def mp4_unavailable() -> str | None:
    """Why :func:`write_mp4` cannot write an MP4 here, or None if it can."""
    for module, package in (("imageio", "imageio"), ("imageio_ffmpeg", "imageio-ffmpeg")):
        if importlib.util.find_spec(module) is None:
            return (f"{package} is not installed (pip install 'asm-envs[viz]', or pip "
                    f"install {package})")
    return None


def write_mp4(frames: Iterable[npt.ArrayLike], path: str | Path, *, fps: float,
              hold_last_s: float = HOLD_LAST_S, quality: float = 7.0) -> Path:
    """Write ``frames`` as an H.264 MP4 (yuv420p, plays in browsers), atomically.

    Parameters
    ----------
    frames : iterable of array_like of uint8, each shape (H, W, 3)
        The frames, all of one size (streamed to ffmpeg). An odd width or height is
        padded by one edge pixel: yuv420p needs even sizes.
    path : str or Path
        The MP4 to write (its folder is created).
    fps : float
        Frame rate [frames/s], in (0, 240].
    hold_last_s : float
        How long the last frame is held at the end [s], in [0, 60].
    quality : float
        imageio's ffmpeg quality, in [1, 10] (10 best).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ImportError
        If imageio or imageio-ffmpeg is missing (:func:`mp4_unavailable`).
    """
    why = mp4_unavailable()
    if why is not None:
        raise ImportError(why)
    import imageio.v2 as imageio

    fps = check_finite("fps", fps, low=0.0, high=240.0, low_open=True)
    quality = check_finite("quality", quality, low=1.0, high=10.0)
    hold = _hold_frames(fps, hold_last_s)
    path = Path(path)
    n = 0
    with atomic_path(path, suffix=".mp4") as tmp:
        # macro_block_size=1: the frames are padded to even sizes here, not resized
        writer = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", quality=quality,
                                    macro_block_size=1, ffmpeg_log_level="error")
        try:
            last = None
            for f in frames:
                img = np.asarray(f, dtype=np.uint8)
                pad = ((0, img.shape[0] % 2), (0, img.shape[1] % 2), (0, 0))
                last = np.pad(img, pad, mode="edge") if any(p[1] for p in pad[:2]) else img
                writer.append_data(last)
                n += 1
            require("frames", f"{n} frames", last is not None, ">= 1 frame")
            assert last is not None  # for the type checker: require() raised otherwise
            for _ in range(hold):
                writer.append_data(last)
        finally:
            writer.close()
    return path


def write_side_by_side(episodes: Sequence[FrameStore], stem: str | Path, *,
                       titles: Sequence[str], subtitles: Sequence[str] | None = None,
                       accents: Sequence[tuple[int, int, int] | None] | None = None,
                       caption: str | None = None, fps: float, timing: str,
                       mp4: bool = True, still_at: float | None = 0.9,
                       hold_last_s: float = HOLD_LAST_S) -> VideoFiles:
    """The episodes' columns side by side as ``stem.gif``, ``stem.mp4`` and ``stem.png``.

    Each frame is :func:`compose_side_by_side` of the episodes' frames at one time
    (:func:`pad_episodes`: an episode that ended holds its last frame). The GIF's palette
    holds the tactile panel's colour scale (:func:`scale_colors`).

    Parameters
    ----------
    episodes : sequence of FrameStore
        One per column, left to right, each of >= 1 frame (e.g. :func:`stack_panels` of
        the env's frames), all of one height.
    stem : str or Path
        The files' path without suffix.
    titles, subtitles, accents, caption
        As in :func:`compose_side_by_side`.
    fps : float
        Frame rate [frames/s].
    timing : str
        How the video plays (:func:`timing_text`), recorded in the result.
    mp4 : bool
        Write the MP4 too, if :func:`mp4_unavailable` says it can.
    still_at : float or None
        Where the PNG's frame is, as a fraction of the video in [0, 1]; None: no PNG.
    hold_last_s : float
        How long the last frame is held at the end [s].

    Returns
    -------
    VideoFiles
    """
    if still_at is not None:
        still_at = check_finite("still_at", still_at, low=0.0, high=1.0)
    order = pad_episodes([len(e) for e in episodes])
    n = len(order[0])

    def frame(k: int) -> npt.NDArray[np.uint8]:
        return compose_side_by_side([e[idx[k]] for e, idx in zip(episodes, order, strict=True)],
                                    titles, subtitles=subtitles, accents=accents,
                                    caption=caption)

    stem = Path(stem)
    gif = write_gif((frame(k) for k in range(n)), stem.with_suffix(".gif"), fps=fps,
                    hold_last_s=hold_last_s, fixed_colors=scale_colors())
    skipped = mp4_unavailable() if mp4 else "not asked for"
    mp4_path = None
    if skipped is None:  # the frames again: composing is cheap, keeping them all is not
        mp4_path = write_mp4((frame(k) for k in range(n)), stem.with_suffix(".mp4"), fps=fps,
                             hold_last_s=hold_last_s)
    still = None
    if still_at is not None:
        still = write_png(frame(round(still_at * (n - 1))), stem.with_suffix(".png"))
    return VideoFiles(gif=gif, mp4=mp4_path, frames=n, fps=fps, timing=timing,
                      mp4_skipped=skipped, still=still)
