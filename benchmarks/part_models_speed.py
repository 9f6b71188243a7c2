"""Cost of the part RCS models: ms per frame, Chen's parts vs physical optics.

    python benchmarks/part_models_speed.py [--repeats 21]

Issue 11 asks that the default pedestrian and cyclist frames cost at most 20 % more
than before at every fidelity level. "Before" is ``rcs_model: chen-ellipsoid`` (the
previous default, ``calibrated`` over Chen's parts, cost the same plus one scale
factor); "after" is the new default ``calibrated`` (physical-optics parts, scaled).
Both in the same run, interleaved, median of the repeats: these machines are shared.
One frame of scenes/pedestrian_towards.yaml and scenes/cyclist_towards.yaml, thermal
noise on, labels included (``fs.render_frame``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import yaml

import fmcw_sim as fs

LEVELS = ("rd-direct", "frame", "chirp", "sample")


def scene(path: str, level: str, model: str) -> fs.Scene:
    with open(path) as fh:
        d = yaml.safe_load(fh)
    d["fidelity"] = level
    d["frames"] = 1
    d["targets"] = [{**t, "rcs_model": model} for t in d["targets"]]
    return fs.scene_from_dict(d)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    args = ap.parse_args()
    print("| scene | level | chen-ellipsoid (ms) | calibrated (ms) | ratio |")
    print("|---|---|---|---|---|")
    for name in ("pedestrian_towards", "cyclist_towards"):
        for level in LEVELS:
            scenes = {m: scene(f"scenes/{name}.yaml", level, m) for m in ("chen-ellipsoid", "calibrated")}
            times = {m: [] for m in scenes}
            reps = args.repeats if level != "sample" else max(3, args.repeats // 3)
            for m, s in scenes.items():  # warm-up (caches, first-call imports)
                fs.render_frame(s, 0)
            for _ in range(reps):
                for m, s in scenes.items():
                    t0 = time.perf_counter()
                    fs.render_frame(s, 0)
                    times[m].append(time.perf_counter() - t0)
            a, b = (statistics.median(times[m]) * 1e3 for m in scenes)
            print(f"| {name} | {level} | {a:.1f} | {b:.1f} | {b / a:.2f} |", flush=True)


if __name__ == "__main__":
    main()
