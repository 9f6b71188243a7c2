"""Preview images of RD maps: labelled axes, a dB colour bar and the label boxes.

matplotlib is imported only when a preview is drawn.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .boxes import Box, class_name
from .db import DynamicRange


def _axes_image(ax, rd_db, range_m, velocity_mps, *, vmin, vmax):
    dr = range_m[1] - range_m[0] if range_m.size > 1 else 1.0
    dv = velocity_mps[1] - velocity_mps[0] if velocity_mps.size > 1 else 1.0
    extent = (range_m[0] - dr / 2, range_m[-1] + dr / 2, velocity_mps[0] - dv / 2, velocity_mps[-1] + dv / 2)
    im = ax.imshow(rd_db, origin="lower", aspect="auto", extent=extent, vmin=vmin, vmax=vmax, cmap="viridis",
                   interpolation="nearest")
    ax.set_xlabel("range (m)")
    ax.set_ylabel("radial velocity (m/s), + receding")
    return im, dr, dv


def _draw_boxes(ax, boxes, classes, range_m, velocity_mps, dr, dv):
    from matplotlib.patches import Rectangle

    artists = []
    for row in boxes:
        target, cid = int(row[Box.TARGET]), int(row[Box.CLASS_ID])
        d_lo, d_hi = int(row[Box.DOPPLER_LO]), int(row[Box.DOPPLER_HI])
        r_lo, r_hi = int(row[Box.RANGE_LO]), int(row[Box.RANGE_HI])
        x0 = range_m[r_lo] - dr / 2
        y0 = velocity_mps[d_lo] - dv / 2
        rect = Rectangle((x0, y0), (r_hi - r_lo + 1) * dr, (d_hi - d_lo + 1) * dv, fill=False,
                         edgecolor="white", linewidth=1.2)
        ax.add_patch(rect)
        name = class_name(cid, classes) if 0 <= cid < len(classes) else str(cid)
        txt = ax.text(x0, y0 + (d_hi - d_lo + 1) * dv, f"{name} {target}", color="white", fontsize=7,
                      va="bottom", ha="left")
        artists += [rect, txt]
    return artists


def _limits(rd_db, dynamic_range_db) -> DynamicRange:
    """[max - dynamic range, max], raised to the 0.5th percentile when the whole map is
    above that (so a noise floor shows its texture instead of one flat colour)."""
    dr = DynamicRange.below_peak(rd_db, dynamic_range_db)
    low = float(np.percentile(rd_db, 0.5))
    return DynamicRange(max(dr.floor_db, min(low, dr.ceiling_db - 1.0)), dr.ceiling_db)


def save_preview(path: str | Path, rd_db: np.ndarray, range_m: np.ndarray, velocity_mps: np.ndarray,
                 boxes: np.ndarray, classes, *, title: str = "", dynamic_range_db: float = 80.0,
                 unit: str = "dB", n_frames: int | None = None) -> Path:
    """Save a PNG (one frame) or an animated GIF (all frames) of RD maps.

    Parameters
    ----------
    path : path ending in .png or .gif
    rd_db : ndarray, shape (n_frames, n_doppler, n_range)
        Maps in dB; a PNG shows frame 0.
    boxes : ndarray, shape (n_boxes, 8)
        Rows (sequence, frame, target, class_id, doppler_lo, doppler_hi, range_lo, range_hi).
    unit : str
        Power unit for the colour bar (``dBm``, ``dB re 1 ADC code^2``).
    dynamic_range_db : float
        The colour scale spans at most [max - dynamic_range_db, max] over the shown
        frames.
    n_frames : int, optional
        Frames of the sequence, for the title (default: ``len(rd_db)``).

    The file is written atomically (temporary name, then rename).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".png", ".gif"):
        raise ValueError(f"preview must end in .png or .gif, got {path.name!r}")
    frames = rd_db if suffix == ".gif" else rd_db[:1]
    limits = _limits(frames, dynamic_range_db)
    vmin, vmax = limits.floor_db, limits.ceiling_db
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=100)
    im, dr, dv = _axes_image(ax, frames[0], range_m, velocity_mps, vmin=vmin, vmax=vmax)
    cb = fig.colorbar(im, ax=ax)
    cb.set_label(f"power ({unit})")
    tmp = path.with_name(path.name + ".tmp" + suffix)
    path.parent.mkdir(parents=True, exist_ok=True)

    def draw(i):
        for a in list(ax.patches) + list(ax.texts):
            a.remove()
        im.set_data(frames[i])
        fb = boxes[boxes[:, Box.FRAME] == i] if len(boxes) else boxes
        _draw_boxes(ax, fb, classes, range_m, velocity_mps, dr, dv)
        ax.set_title(f"{title}  frame {i} / {n_frames or rd_db.shape[0]}".strip(), fontsize=9)
        return [im]

    try:
        if suffix == ".png":
            draw(0)
            fig.tight_layout()
            fig.savefig(tmp, format="png")
        else:
            from matplotlib.animation import FuncAnimation, PillowWriter

            fig.tight_layout()
            anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
            anim.save(tmp, writer=PillowWriter(fps=5))
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    return path
