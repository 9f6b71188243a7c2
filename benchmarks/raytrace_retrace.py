"""Speed and error of the ray tracer's re-tracing interval.

    python benchmarks/raytrace_retrace.py [--frames 2] [--repeats 3] [--cyclist]

For ``scenes/pedestrian_over_ground.yaml`` (and with ``--cyclist`` also
``scenes/cyclist_past_wall.yaml``): paths are traced again every k chirps, k from 1
(every chirp: the reference) to the whole frame, with either extrapolation between
traces (``kinematic``: each path's length follows its scatterer's true displacement;
``doppler``: each path keeps its traced Doppler). For each: median ms per frame of a
full render (noise on, as a user renders; after one warm-up frame that pays the JIT
compilation), and on noise-free maps against k = 1: max and mean |dB error| over the
target region (label-box bins within 20 dB of their box's peak), PSNR (60 dB range),
worst over the frames measured. Also the interval ``retrace_every_chirps`` would get
by default (from the error budget, ``retrace_choice``).

First, the price of the ray tracer itself: the same walker in free space, traced once
per frame, against the analytic ``chirp`` level (ms per frame and the error between
the two maps, which differ by the extrapolation between traces and Sionna RT's
float32 coefficients).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

import fmcw_sim as fs
from fmcw_sim import map_errors
from fmcw_sim import clean_map_db
from fmcw_sim._src.raytrace.backend import RaytraceBackend, retrace_choice
from fmcw_sim import frame_labels

REGION_DB, DYNAMIC_RANGE_DB = 20.0, 60.0
ROOT = Path(__file__).resolve().parents[1]


def variant(scene: fs.Scene, k: int | None, mode: str) -> fs.Scene:
    cfg = {**scene.raytrace.model_dump(), "retrace_every_chirps": k, "extrapolation": mode}
    return scene.with_overrides(raytrace=cfg)


def measure(scene: fs.Scene, intervals: list[int], frames: list[int], repeats: int) -> list[dict]:
    ref_scene = variant(scene, 1, "kinematic")
    backend = RaytraceBackend()
    ref = {f: clean_map_db(ref_scene, f, "chirp", backend) for f in frames}
    boxes = {f: frame_labels(scene, frame=f)[1] for f in frames}
    rows = []
    for mode, k in [("both", 1)] + [(m, k) for m in ("kinematic", "doppler") for k in intervals if k > 1]:
        if True:
            sc = variant(scene, k, "kinematic" if mode == "both" else mode)
            b = RaytraceBackend()
            fs.render_frame(sc, frames[0], backend=b)  # warm-up: builds the scene, compiles the kernels
            times = []
            for r in range(repeats):
                t0 = time.perf_counter()
                fs.render_frame(sc, frames[r % len(frames)], backend=b)
                times.append((time.perf_counter() - t0) * 1e3)
            errs = [map_errors(ref[f], clean_map_db(sc, f, "chirp", b), boxes[f], region_db=REGION_DB,
                               dynamic_range_db=DYNAMIC_RANGE_DB) for f in frames]
            rows.append({"mode": mode, "k": k, "ms": statistics.median(times),
                         "max_db": max(e["max_db"] for e in errs), "mean_db": max(e["mean_db"] for e in errs),
                         "psnr_db": min(e["psnr_db"] for e in errs)})
    return rows


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=2, help="frames on which errors are measured")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--cyclist", action="store_true", help="also the cyclist past a wall (slow: minutes)")
    args = p.parse_args(argv)
    names = ["pedestrian_over_ground"] + (["cyclist_past_wall"] if args.cyclist else [])
    print(f"# raytrace_retrace  python {platform.python_version()}  numpy {np.__version__}  cpus {os.cpu_count()}")
    print(f"{'scene':>24} {'extrapolation':>13} {'every k':>7} {'ms/frame':>9} {'max dB':>8} {'mean dB':>8} "
          f"{'PSNR dB':>8}")
    out = []
    free = fs.load_scene(ROOT / "scenes" / "pedestrian_over_ground.yaml")
    free = fs.scene_from_dict({**free.to_dict(), "environment": None,
                               "raytrace": {**free.raytrace.model_dump(), "retrace_every_chirps": None}})
    free = variant(free, free.radar.chirps_per_frame, "kinematic")
    frames = list(range(min(args.frames, free.frames)))
    analytic = free.with_overrides(fidelity="chirp")
    ms = {}
    for label, sc in (("analytic chirp", analytic), ("raytrace", free)):
        b = RaytraceBackend() if label == "raytrace" else None
        fs.render_frame(sc, frames[0], backend=b)
        times = []
        for r in range(args.repeats):
            t0 = time.perf_counter()
            fs.render_frame(sc, frames[r % len(frames)], backend=b)
            times.append((time.perf_counter() - t0) * 1e3)
        ms[label] = statistics.median(times)
    errs = [map_errors(clean_map_db(analytic, f, "chirp"), clean_map_db(free, f, "chirp"),
                       frame_labels(free, frame=f)[1], region_db=REGION_DB, dynamic_range_db=DYNAMIC_RANGE_DB)
            for f in frames]
    print(f"{'free-space walker':>24} {'analytic':>13} {'-':>7} {ms['analytic chirp']:>9.1f} {0:>8.3f} {0:>8.3f}")
    print(f"{'free-space walker':>24} {'raytrace':>13} {free.radar.chirps_per_frame:>7d} {ms['raytrace']:>9.1f} "
          f"{max(e['max_db'] for e in errs):>8.3f} {max(e['mean_db'] for e in errs):>8.3f} "
          f"{min(e['psnr_db'] for e in errs):>8.1f}")
    for name in names:
        scene = fs.load_scene(ROOT / "scenes" / f"{name}.yaml")
        n = scene.radar.chirps_per_frame
        intervals = [1, 2, 4, 8, 16, 32, 64, n] if name.startswith("pedestrian") else [1, 8, 32, n]
        frames = list(range(min(args.frames, scene.frames)))
        rows = measure(scene, intervals, frames, args.repeats)
        for r in rows:
            print(f"{name:>24} {r['mode']:>13} {r['k']:>7d} {r['ms']:>9.1f} {r['max_db']:>8.3f} {r['mean_db']:>8.3f} "
                  f"{r['psnr_db']:>8.1f}")
        auto, why, _ = retrace_choice(variant(scene, None, "kinematic"))
        print(f"{name:>24} default interval: every {auto} chirps ({why})")
        out.extend({"scene": name, **r} for r in rows)
    return out


if __name__ == "__main__":
    main()
