"""Animations of a run folder's frames: MP4 (H.264 through imageio-ffmpeg, which bundles an
ffmpeg binary) at the output interval's frame rate, or GIF.

Every frame is a full :class:`~cosserat_fem.render.Scene` (lights, ground, moving shadow) with
one camera and one colour range for the whole film (the camera frames the first and the last
frame together; the colours are the last frame's range).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .errors import RenderError

__all__ = ["animate_frames", "VIDEO_SIZE", "frame_rate", "have_encoder"]

#: the default film size [pixels] (H.264 in yuv420p wants even sides)
VIDEO_SIZE = (1280, 960)

INSTALL_HINT = "pip install imageio-ffmpeg (bash scripts/install.sh installs it)"


def have_encoder():
    """The path of the ffmpeg binary imageio-ffmpeg provides, or None if there is none."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError, OSError):
        return None


def frame_rate(every):
    """Frames per second that play the run in real time: 1 / (output interval [T]), within 1 to 60."""
    return float(min(60.0, max(1.0, 1.0 / every))) if every and every > 0 else 10.0


def animate_frames(
    folder, render_cfg=None, *, scalars="mean_curvature", fmt="mp4", fps=10.0, size=VIDEO_SIZE, gravity=None, warn=None
):
    """animation.mp4 (or .gif) from every frame of a run folder; returns its path.

    render_cfg: the scenario's [render] table (camera, table) and ``obstacles`` (triangulations
    [(V, F), ...], drawn as solids); fmt: "mp4" or "gif"; fps: frames
    per second; size: (width, height) [pixels]; gravity: 3-vector for the default camera and the
    ground. Without an H.264 encoder an MP4 falls back to a GIF, and ``warn`` (default: print
    to stderr) is told how to install one."""
    import imageio.v2 as imageio

    from .render import (
        Scene,
        default_camera,
        import_pyvista,
        obstacle_solids,
        shading,
        shading_range,
        table_solids,
        window_size,
    )

    if fmt not in ("mp4", "gif"):
        raise RenderError(f"animation format must be 'mp4' or 'gif', got {fmt!r}")
    width, height = window_size(size)
    size = (width + width % 2, height + height % 2)
    cfg = dict(render_cfg or {})
    folder = Path(folder)
    frames = sorted((folder / "frames").glob("frame_*.vtu"))
    if not frames:
        raise RenderError(f"{folder} holds no frames (frames/frame_*.vtu) to animate: is it a run folder?")
    if fmt == "mp4" and have_encoder() is None:
        (warn or (lambda s: print(s, file=sys.stderr)))(
            f"cosserat-fem: no H.264 encoder (imageio-ffmpeg is not installed): {INSTALL_HINT}; writing a GIF instead"
        )
        fmt = "gif"
    pv = import_pyvista()
    first, last = pv.read(str(frames[0])), pv.read(str(frames[-1]))
    clim = shading_range(shading(last, scalars))
    solids = (table_solids(cfg["table"]) if cfg.get("table") else []) + obstacle_solids(cfg.get("obstacles") or ())
    points = np.vstack([first.points, last.points] + [s.points for s in solids])
    camera = cfg.get("camera") or default_camera(points, gravity)
    path = folder / f"animation.{fmt}"
    if fmt == "mp4":
        writer = imageio.get_writer(
            str(path),
            fps=fps,
            codec="libx264",
            quality=7,
            pixelformat="yuv420p",
            macro_block_size=2,
            ffmpeg_log_level="error",
        )
    else:
        writer = imageio.get_writer(str(path), mode="I", duration=1000.0 / fps, loop=0)
    try:
        for f in frames:
            scene = Scene(size=size, gravity=gravity, title=None)
            scene.surface(pv.read(str(f)), scalars=scalars, clim=clim)
            for solid in solids:
                scene.solid(solid)
            image = scene.save(None, camera=camera)
            writer.append_data(np.asarray(image)[:, :, :3])
    finally:
        writer.close()
    return path
