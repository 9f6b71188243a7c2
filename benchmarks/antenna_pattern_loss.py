"""What the presets' antenna patterns (0.7.0) take off a walker's and a cyclist's return.

    python benchmarks/antenna_pattern_loss.py [--preset tef810x-paper] [--speed]

Total power of a noise-free rd-direct frame (all bins) of a pedestrian (1.75 m,
1.4 m/s) and a cyclist (4 m/s) coming at the radar along boresight, 0.4 m to the
side, radar 1 m above the ground, with the preset's Gaussian lobe against
``antenna_pattern: isotropic``, by range. Close in, the body spans tens of degrees of
elevation below the radar and the lobe takes the feet and the wheels' lower halves;
far out everything is within a few degrees of boresight.

``--speed``: what the lobe costs: ms per frame (noise on, as a user renders) of the
pedestrian and the cyclist of ``scenes/*_towards.yaml`` at every analytic level, with
the preset's lobe and isotropic, runs alternating, medians of ``--repeats``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import fmcw_sim as fs

RANGES_M = (1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)


def frame_power_db(preset: str, pattern: dict, x: float, kind: str) -> float:
    t = {"type": kind, "position_m": [x, 0.4, 0.0], "heading_deg": 180,
         "speed_mps": 1.4 if kind == "pedestrian" else 4.0}
    if kind == "pedestrian":
        t.update(height_m=1.75, arms="swing")
    sc = fs.scene_from_dict({"radar": {"preset": preset, "position_m": [0, 0, 1], **pattern}, "frames": 1,
                             "fidelity": "rd-direct", "noise": {"thermal": False}, "targets": [t]})
    m = fs.clean_map_db(sc, 0, "rd-direct").astype(np.float64)
    return float(10 * np.log10((10 ** (m / 10)).sum()))


def speed(repeats: int) -> None:
    root = Path(__file__).resolve().parents[1] / "scenes"
    print("| scene | level | ms per frame, lobe | ms per frame, isotropic | ratio |")
    print("|---|---|---|---|---|")
    for name in ("pedestrian_towards", "cyclist_towards"):
        base = fs.load_scene(root / f"{name}.yaml")
        for level in ("rd-direct", "frame", "chirp"):
            scenes = {k: base.with_overrides(frames=1, fidelity=level, radar=r) for k, r in
                      (("lobe", base.radar.model_dump(mode="json")),
                       ("iso", {**base.radar.model_dump(mode="json"), "antenna_pattern": "isotropic",
                                "azimuth_beamwidth_deg": None, "elevation_beamwidth_deg": None}))}
            for sc in scenes.values():  # warm-up: caches, first allocations
                fs.render_frame(sc, 0)
            times = {"lobe": [], "iso": []}
            for _ in range(repeats):
                for k, sc in scenes.items():
                    t0 = time.perf_counter()
                    fs.render_frame(sc, 0)
                    times[k].append(1e3 * (time.perf_counter() - t0))
            a, b = statistics.median(times["lobe"]), statistics.median(times["iso"])
            print(f"| {name} | {level} | {a:.2f} | {b:.2f} | {a / b:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tef810x-paper")
    ap.add_argument("--speed", action="store_true")
    ap.add_argument("--repeats", type=int, default=15)
    a = ap.parse_args()
    if a.speed:
        speed(a.repeats)
        return
    r = fs.load_preset(a.preset)
    print(f"{a.preset}: Gaussian lobe {r.azimuth_beamwidth_deg:g} x {r.elevation_beamwidth_deg:g} deg, directivity "
          f"{r.derived()['antenna_directivity_dbi']:.2f} dBi, peak gain {r.antenna_gain_dbi:g} dBi")
    print("| range (m) | pedestrian (dB) | cyclist (dB) |")
    print("|---|---|---|")
    for x in (x for x in RANGES_M if x + 0.5 < r.map_max_range_m):
        row = [frame_power_db(a.preset, {}, x, k) - frame_power_db(a.preset, {"antenna_pattern": "isotropic"}, x, k)
               for k in ("pedestrian", "cyclist")]
        print(f"| {x:g} | {row[0]:+.2f} | {row[1]:+.2f} |")


if __name__ == "__main__":
    main()
