"""Shared helpers for the test suite."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fmcw_sim as fs

PRESET_NAMES = tuple(fs.PRESETS)
#: measured TI captures, a folder beside the repository (absent on users' machines)
OPENRADAR = Path(__file__).resolve().parents[2] / "shared" / "data" / "openradar"


def point_scene(preset: str, targets: list[dict], *, frames: int = 1, thermal: bool = False, seed: int = 0,
                **radar_overrides) -> fs.Scene:
    """A scene on a preset with point targets given as dicts."""
    return fs.scene_from_dict({
        "radar": {"preset": preset, **radar_overrides},
        "frames": frames,
        "seed": seed,
        "targets": [{"type": "point", **t} for t in targets],
        "noise": {"thermal": thermal},
    })


def on_boresight(radar: fs.RadarConfig, range_m: float, radial_velocity_mps: float = 0.0, **extra) -> dict:
    """A point target at ``range_m`` along +x from the radar, moving radially.

    The position is given at the *middle* of frame 0, so that the frame-mean range
    is exactly ``range_m``.
    """
    x0, y0, z0 = radar.position_m
    t_mid = radar.active_frame_duration_s / 2.0
    return {"position_m": [x0 + range_m - radial_velocity_mps * t_mid, y0, z0],
            "velocity_mps": [radial_velocity_mps, 0.0, 0.0], **extra}


def peak(rd_db: np.ndarray) -> tuple[float, float]:
    """Peak (doppler, range) position, refined by parabolic interpolation on dB."""
    i, j = np.unravel_index(np.argmax(rd_db), rd_db.shape)

    def refine(a, k):
        if 0 < k < len(a) - 1:
            den = a[k - 1] - 2 * a[k] + a[k + 1]
            return k + 0.5 * (a[k - 1] - a[k + 1]) / den if den != 0 else float(k)
        return float(k)

    return refine(rd_db[:, j], i), refine(rd_db[i, :], j)


@pytest.fixture(params=PRESET_NAMES)
def preset(request) -> str:
    return request.param
