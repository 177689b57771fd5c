"""3-D animation of one run (mp4 or gif), rendered with matplotlib's Agg canvas.

Each frame shows the agents (leader red), their trails, the communication graph's edges,
the leader's plan, the obstacles (as wire cylinders) and a clock.  A run longer than the
video is time-compressed (frames are evenly spaced samples of the run, nearest recorded
sample); a shorter run plays in real time.  All artists are created once and updated in
place (``set_data_3d``); frames are piped to the writer as they are drawn.

The static scene (axes, obstacles, plan) is drawn once; each frame restores that background
and draws only the moving artists over it (blitting), then hands the RGBA buffer to the writer.
mp4: ``imageio_ffmpeg.write_frames`` with the ffmpeg binary of ``imageio-ffmpeg`` (H.264,
yuv420p, so the frame size must be even); gif: Pillow (a palette per frame; GIF frame delays
are multiples of 10 ms, so the fps is approximate).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ...errors import ConfigError
from . import _result as R
from ._files import ExportResult, atomic_file
from ._style import agent_colors

__all__ = ["export_animation", "frame_times", "parse_size"]


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(W, H)`` pixels (``ConfigError`` on ``--size`` otherwise)."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ConfigError("--size", f"must be WIDTHxHEIGHT in pixels, e.g. 960x720, got {text!r}") from None
    if not (16 <= w <= 7680 and 16 <= h <= 4320):
        raise ConfigError("--size", f"must be between 16x16 and 7680x4320 pixels, got {w}x{h}")
    return w, h


def frame_times(t: np.ndarray, fps: float, seconds: float) -> np.ndarray:
    """Indices ``(F,)`` of the recorded samples shown by each frame.

    ``F = round(min(seconds, duration) * fps)`` frames evenly spaced over the run, first and last
    sample included (nearest sample): time-compressed by about ``duration / seconds`` if the run
    is longer than ``seconds``.
    """
    dur = float(t[-1] - t[0])
    n = max(2, int(round(min(seconds, dur) * fps))) if dur > 0 else 1
    want = np.linspace(t[0], t[-1], n)
    return np.clip(np.searchsorted(t, want - 0.5 * (t[1] - t[0] if t.size > 1 else 0.0)), 0, t.size - 1)


def _cylinder_wires(cyl: np.ndarray, height: float, n: int = 24) -> np.ndarray:
    """NaN-separated polyline ``(M, 3)`` drawing each cylinder's top and bottom circles and 4 sides."""
    parts = []
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    gap = np.full((1, 3), np.nan)
    for x, y, r in cyl:
        cx, cy = x + r * np.cos(a), y + r * np.sin(a)
        for z in (0.0, height):
            parts += [np.column_stack([cx, cy, np.full(a.size, z)]), gap]
        for k in range(0, n, n // 4):
            parts += [np.array([[cx[k], cy[k], 0.0], [cx[k], cy[k], height]]), gap]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def _frame_sink(path: Path, fmt: str, size: tuple[int, int], fps: float):
    """A generator taking RGBA frames (``bytes``/buffer of ``W*H*4``) via ``send``; ``close()`` finishes the file."""
    w, h = size
    if fmt == "mp4":
        import imageio_ffmpeg
        gen = imageio_ffmpeg.write_frames(str(path), (w, h), pix_fmt_in="rgba", pix_fmt_out="yuv420p", fps=fps,
                                          codec="libx264", macro_block_size=2, output_params=["-f", "mp4"])
        gen.send(None)
        return gen
    from PIL import Image

    def gif():
        frames = []
        try:
            while True:
                buf = yield
                # one adaptive palette per frame (fast octree), no dithering: flat plot colours stay flat
                frames.append(Image.frombuffer("RGBA", (w, h), bytes(buf)).convert("RGB")
                              .quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
        except GeneratorExit:
            if frames:
                frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                               duration=round(1000.0 / fps), loop=0, disposal=1)
    gen = gif()
    gen.send(None)
    return gen


def _render(ds: xr.Dataset, path: Path, fmt: str, run: int, fps: float, seconds: float, size: tuple[int, int],
            trail_seconds: float, progress: bool) -> int:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    from tqdm import tqdm

    t = R.times(ds)
    p = R.positions(ds, run)
    n_a = p.shape[1]
    frames = frame_times(t, fps, seconds)
    w, h = size
    fig = Figure(figsize=(w / 100.0, h / 100.0), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.06, 1.0, 0.88), projection="3d")
    cyl = R.obstacles(ds)
    h_obs = R.obstacle_height(ds)
    pts = p.reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if len(cyl):       # the obstacles near the flight, not the whole forest
        near = np.all((cyl[:, :2] >= lo[:2] - 3.0) & (cyl[:, :2] <= hi[:2] + 3.0), axis=1)
        cyl = cyl[near]
    if len(cyl):
        lo[:2] = np.minimum(lo[:2], (cyl[:, :2] - cyl[:, 2:3]).min(axis=0))
        hi[:2] = np.maximum(hi[:2], (cyl[:, :2] + cyl[:, 2:3]).max(axis=0))
        lo[2], hi[2] = min(lo[2], 0.0), max(hi[2], h_obs)
    span = np.maximum(hi - lo, 1e-3)
    pad = 0.05 * span.max()
    lo, hi = lo - pad, hi + pad
    span = hi - lo
    span[2] = max(span[2], 0.15 * max(span[0], span[1]))
    hi[2] = lo[2] + span[2]
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]), xlabel="x (m)", ylabel="y (m)",
           zlabel="z (m)")
    ax.set_box_aspect(span, zoom=1.2)
    ax.view_init(elev=28, azim=-60)
    ax.tick_params(labelsize=7, pad=0)
    ax.zaxis.set_major_locator(MaxNLocator(3))
    col = agent_colors(n_a) / 255.0
    if len(cyl):
        wires = _cylinder_wires(cyl, h_obs)
        ax.plot(wires[:, 0], wires[:, 1], wires[:, 2], color="0.45", lw=0.6)
    lead = R.leader_plan(ds)
    if lead is not None:
        plan = lead(t)[0]
        ax.plot(plan[:, 0], plan[:, 1], plan[:, 2], color=col[0], lw=0.8, ls="--", alpha=0.6, label="leader plan")
    edges = np.asarray(R.graph_edges(ds), dtype=int).reshape(-1, 2)
    # the moving artists are "animated": left out of the full draw, drawn over a saved background
    (graph,) = ax.plot([], [], [], color="0.3", lw=0.8, alpha=0.7, label="communication links", animated=True)
    trails = [ax.plot([], [], [], color=col[i], lw=1.2, animated=True)[0] for i in range(n_a)]
    dots = [ax.plot([], [], [], "o", color=col[i], ms=7 if i == 0 else 6, mec="k", mew=0.4, animated=True,
                    label="leader" if i == 0 else ("followers" if i == 1 else None))[0] for i in range(n_a)]
    fig.legend(loc="lower center", ncol=4, fontsize=7, frameon=False)
    clock = fig.text(0.02, 0.96, "", fontsize=10, family="monospace", animated=True)
    fig.text(0.98, 0.96, f"{R.name(ds)}  run {run}", fontsize=8, ha="right", color="0.3")
    window = max(1, int(round(trail_seconds / (R.record_dt(ds) or 1.0))))
    seg = np.full((3 * len(edges), 3), np.nan)
    canvas.draw()                                   # axes, panes, obstacles, plan: once
    background = canvas.copy_from_bbox(fig.bbox)
    sink = _frame_sink(path, fmt, (w, h), fps)
    bar = tqdm(total=len(frames), unit="frame", desc=f"rendering {fmt}", leave=False, disable=not progress)
    try:
        for k in frames:
            canvas.restore_region(background)
            k0 = max(0, k - window)
            if len(edges):
                seg[0::3] = p[k, edges[:, 0]]
                seg[1::3] = p[k, edges[:, 1]]
                graph.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
                ax.draw_artist(graph)
            for i in range(n_a):
                tr = p[k0:k + 1, i]
                trails[i].set_data_3d(tr[:, 0], tr[:, 1], tr[:, 2])
                dots[i].set_data_3d(p[k:k + 1, i, 0], p[k:k + 1, i, 1], p[k:k + 1, i, 2])
                ax.draw_artist(trails[i])
                ax.draw_artist(dots[i])
            clock.set_text(f"t = {t[k]:6.2f} s")
            fig.draw_artist(clock)
            sink.send(canvas.buffer_rgba())
            bar.update()
    finally:
        bar.close()
        sink.close()
    return len(frames)


def export_animation(ds: xr.Dataset, out: str | Path, *, fmt: str = "mp4", run: int = 0, fps: float = 30.0,
                     seconds: float = 10.0, size: tuple[int, int] | str = (960, 720), trail_seconds: float = 4.0,
                     progress: bool = True) -> ExportResult:
    """Render run ``run`` of ``ds`` to the video ``out`` (atomically).

    Parameters
    ----------
    ds : xarray.Dataset
        A result.
    out : path
        Output file; the format's suffix (``.mp4``/``.gif``) is appended if missing.
    fmt : {"mp4", "gif"}
        Container.
    run : int
        Run index.
    fps : float
        Frames per second of the video.
    seconds : float
        Video length, s, at most (a shorter run plays in real time).
    size : (int, int) or str
        Frame size in pixels, ``(W, H)`` or ``"WxH"`` (even numbers for mp4).
    trail_seconds : float
        Length of the trails, s of simulation time.
    progress : bool
        Show a tqdm bar while rendering.
    """
    from . import require_module
    if fmt not in ("mp4", "gif"):
        raise ConfigError("--format", f"unknown video format {fmt!r}; choose mp4 or gif")
    if fmt == "mp4":
        require_module("imageio_ffmpeg", "imageio-ffmpeg", "--format mp4")
    else:
        require_module("PIL", "pillow", "--format gif")
    run = R.check_run(ds, run)
    if not fps > 0:
        raise ConfigError("--fps", f"must be > 0, got {fps}")
    if not seconds > 0:
        raise ConfigError("--seconds", f"must be > 0, got {seconds}")
    size = parse_size(size) if isinstance(size, str) else (int(size[0]), int(size[1]))
    if fmt == "mp4" and (size[0] % 2 or size[1] % 2):
        raise ConfigError("--size", f"mp4 (H.264, yuv420p) needs an even width and height, got {size[0]}x{size[1]}")
    out = Path(out)
    if out.suffix != f".{fmt}":
        out = out.with_name(out.name + f".{fmt}")
    box: dict[str, int] = {}
    atomic_file(out, lambda tmp: box.update(n=_render(ds, tmp, fmt, run, fps, seconds, size, trail_seconds,
                                                        progress)))
    t = R.times(ds)
    return ExportResult(paths=[out], notes=[f"{box['n']} frames at {fps:g} fps, {size[0]}x{size[1]}, "
                                            f"t = {t[0]:g} .. {t[-1]:g} s"])
