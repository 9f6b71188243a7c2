"""The ray-traced example scenes at every fidelity level: cost and error with defaults.

    python benchmarks/raytrace_levels.py [--frames 5] [--error-frames 1]

Backend and fidelity level are two axes: a ray-traced scene renders at ``rd-direct``,
``frame`` and ``chirp`` (``sample`` costs a trace per ADC sample block and is left
out). For each of ``scenes/pedestrian_over_ground.yaml``, ``cyclist_past_wall.yaml``
and ``corridor_pedestrian.yaml``, with the scene's own settings (``fidelity: auto``,
the default re-tracing interval from the error budget):

* what ``fidelity: auto`` picks, and the interval;
* start-up (building and compiling the Sionna scene, the first frame's JIT) apart;
* ms per frame: median over ``--frames`` full renders with noise, after the first;
* error of the noise-free map against the reference, ``chirp`` re-traced at every
  chirp: max and mean |dB| over the target region (label-box bins within 20 dB of
  their box's peak), worst over the ``--error-frames`` frames measured.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import fmcw_sim as fs

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("pedestrian_over_ground", "cyclist_past_wall", "corridor_pedestrian")
LEVELS = ("rd-direct", "frame", "chirp")
TARGETS_MS = {"pedestrian_over_ground": 100, "cyclist_past_wall": 500, "corridor_pedestrian": 150}


def timed(scene: fs.Scene, level: str, n: int) -> tuple[float, float]:
    """(start-up s, median ms per frame over frames 1..n) with one backend."""
    t = time.perf_counter()
    backend = fs.backend_for(scene)
    fs.render_frame(scene, 0, backend=backend, level=level)
    startup = time.perf_counter() - t
    times = []
    for f in range(1, n + 1):
        t = time.perf_counter()
        fs.render_frame(scene, f, backend=backend, level=level)
        times.append(time.perf_counter() - t)
    return startup, 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5, help="timed frames per level (after the first)")
    ap.add_argument("--error-frames", type=int, default=1, help="frames compared with the reference")
    args = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, fmcw_sim {fs.__version__}")
    print("| scene | level | re-trace every | start-up s | ms/frame | target ms | max dB | mean dB |")
    print("|---|---|---|---|---|---|---|---|")
    for name in SCENES:
        scene = fs.load_scene(ROOT / "scenes" / f"{name}.yaml").with_overrides(frames=args.frames + 1)
        res = fs.resolve(scene)
        every = scene.with_overrides(raytrace={**scene.raytrace.model_dump(), "retrace_every_chirps": 1})
        frames = list(range(1, 1 + args.error_frames))
        backend = fs.backend_for(every)
        ref = {f: fs.clean_map_db(every, f, "chirp", backend) for f in frames}
        boxes = {f: fs.frame_labels(scene, frame=f)[1] for f in frames}
        for level in LEVELS:
            startup, ms = timed(scene, level, args.frames)
            b = fs.backend_for(scene)
            errs = [fs.map_errors(ref[f], fs.clean_map_db(scene, f, level, b), boxes[f], region_db=20.0,
                                  dynamic_range_db=60.0) for f in frames]
            mark = " (auto)" if level == res.level else ""
            print(f"| {name} | {level}{mark} | {res.retrace_every_chirps} | {startup:.2f} | {ms:.0f} | "
                  f"{TARGETS_MS[name] if level == res.level else ''} | {max(e['max_db'] for e in errs):.3f} | "
                  f"{max(e['mean_db'] for e in errs):.3f} |", flush=True)


if __name__ == "__main__":
    main()
