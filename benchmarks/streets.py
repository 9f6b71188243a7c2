"""Ray tracing across drawn streets: start-up per place and ms per frame, with and without
phase noise (scenes/streets_dataset.yaml's places, two sequences each).

    python benchmarks/streets.py [--places 6] [--frames 5] [--levels chirp,frame,rd-direct]

One ray-tracing backend for the whole run, as a render has (Dr.Jit compiles its kernels
once per process: the first place's start-up includes that and is shown apart). Per place:
its objects, its static paths, and per level the start-up (frame 0's time less the median
of the later frames': building the place's Sionna scene, tracing its static returns) and
the median ms per frame of frames 1..; at ``chirp`` again with the reference's phase noise
(-90 dBc/Hz at 100 kHz) on, and its share of the frame; and the place's second sequence
(other targets) at ``chirp``, whose start-up is what a place's later sequences pay (they
share its Sionna scene). Medians over places; one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fmcw_sim as fs
from fmcw_sim._src.raytrace.backend import RaytraceBackend

PHASE_NOISE = {"phase_noise": {"dbc_hz_at_100khz": -90.0}}
#: the place's second sequence (its own targets and front end) at chirp: what a place's
#: later sequences pay to start, its Sionna scene and static paths being the first's
NEXT = "chirp, the place's next sequence"


def time_frames(scene, sequence: int, level: str, backend, frames: int) -> tuple[float, float]:
    """(frame 0's seconds, median seconds of frames 1..)."""
    t = []
    for f in range(frames):
        t0 = time.perf_counter()
        fs.render_frame(scene, f, sequence=sequence, backend=backend, level=level)
        t.append(time.perf_counter() - t0)
    return t[0], float(np.median(t[1:])) if len(t) > 1 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="scenes/streets_dataset.yaml")
    ap.add_argument("--places", type=int, default=6)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--levels", default="chirp,frame,rd-direct")
    args = ap.parse_args()
    cfg = fs.load_dataset_config(args.config)
    cfg = cfg.with_overrides(sequences_per_place=2, n_sequences=2 * args.places, frames=args.frames)
    levels = args.levels.split(",")
    backend = RaytraceBackend()
    extra = ["chirp + phase noise", NEXT]
    rows, per_level = [], {lv: ([], []) for lv in levels + extra}
    t_first = time.perf_counter()
    for p in range(args.places):
        seq = 2 * p
        scene = cfg.sequence_scene(seq)
        env = scene.environment
        objects = len(env.walls) + len(env.boxes) + len(env.cylinders) + len(env.meshes)
        cells = [f"{p}", f"{len(scene.targets)}", f"{objects}"]
        for level in levels + extra:
            sc, lv, s = scene, level, seq
            if level == "chirp + phase noise":
                sc, lv = scene.with_overrides(impairments=PHASE_NOISE), "chirp"
            elif level == NEXT:  # other targets, another front end, the same place
                s = seq + 1
                sc, lv = cfg.sequence_scene(s), "chirp"
            first, rest = time_frames(sc, s, lv, backend, args.frames)
            start = first - rest
            if p == 0 and level == levels[0]:
                compile_s = first
            else:
                per_level[level][0].append(start)
            per_level[level][1].append(rest)
            cells.append(f"{start:.2f} / {1e3 * rest:.0f}")
        static = bool(backend._world.static_cubes)
        cells.append("yes" if static else "no")
        rows.append(cells)
    total = time.perf_counter() - t_first
    head = ["place", "targets", "objects"] + [f"{lv}: start-up s / ms per frame" for lv in per_level] + ["static cube"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"\nfirst place's first frame (Dr.Jit compiling its kernels, the place's scene): {compile_s:.1f} s")
    print("\n| level | start-up per place, median s | ms per frame, median |\n|---|---|---|")
    for level, (starts, rests) in per_level.items():
        print(f"| {level} | {np.median(starts):.2f} | {1e3 * np.median(rests):.0f} |")
    pn = np.median(per_level["chirp + phase noise"][1]) / np.median(per_level["chirp"][1]) - 1.0
    print(f"\nphase noise adds {100 * pn:.0f} % to a chirp frame; {args.places} places in {total:.0f} s")


if __name__ == "__main__":
    main()
