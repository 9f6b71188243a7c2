"""Speed and error of every fidelity level against the float64 ``sample`` reference.

    python benchmarks/fidelity_tradeoff.py [--repeats 5] [--frames 3] [--plot docs/img/fidelity_tradeoff.png]

For each scene and level: median ms per frame (noise on, as a user renders), and on
noise-free maps against ``sample``: max and mean |dB error| over the target region
(bins in the label boxes within 20 dB of their box's peak), peak position error in
bins, PSNR of the whole map (60 dB dynamic range), worst over the frames measured.
Also what ``auto`` (tolerance 0.5 dB) picks and the predicted errors. Prints a table
and saves a speed-vs-error plot.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import fmcw_sim as fs
from fmcw_sim import map_errors
from fmcw_sim import LEVELS, clean_map_db, predict_errors
from fmcw_sim import AnalyticBackend, frame_labels

REGION_DB, DYNAMIC_RANGE_DB = 20.0, 60.0
PED = {"type": "pedestrian", "position_m": [9.0, 0.4, 0.0], "heading_deg": 180.0, "speed_mps": 1.4, "height_m": 1.75}
CYC = {"type": "cyclist", "position_m": [8.0, -1.0, 0.0], "heading_deg": 175.0, "speed_mps": 3.0, "n_spokes": 25}
FAST = {"type": "cyclist", "position_m": [11.0, 0.5, 0.0], "heading_deg": 180.0, "speed_mps": 6.0, "n_spokes": 32}
POINTS = [{"type": "point", "position_m": [3.0 + 1.7 * i, 0.3 * i - 1, 1.0],
           "velocity_mps": [(-1) ** i * (0.5 + 0.9 * i), 0.2, 0.0], "rcs_dbsm": -5.0 + 2 * i} for i in range(5)]


def scenes(frames: int = 5) -> dict[str, fs.Scene]:
    def mk(targets, n=frames):
        return fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": n, "seed": 1, "targets": targets,
                                   "noise": {"thermal": True}, "fidelity": "auto"})
    return {
        "points": mk(POINTS),
        "pedestrian": mk([PED]),
        "cyclist": mk([CYC]),
        "pedestrian + cyclist": mk([PED, CYC]),
        "fast cyclist (aliasing)": mk([FAST]),
        "long 100-frame points": mk(POINTS, 100),
    }


#: (row name, level, precision): the four levels in float64, the two cheapest in float32 too
VARIANTS = [(lv, lv, "float64") for lv in LEVELS] + [("rd-direct f32", "rd-direct", "float32"),
                                                     ("frame f32", "frame", "float32")]


def error_frames(scene: fs.Scene, n: int) -> list[int]:
    """The frames ``predict_errors`` looks at: n spread over the scene."""
    return sorted({int(x) for x in np.linspace(0, scene.frames - 1, min(n, scene.frames)).round()})


def measure(scene: fs.Scene, frames: list[int], repeats: int) -> dict:
    backend = AnalyticBackend()
    ref = {f: clean_map_db(scene, f, "sample", backend) for f in frames}
    boxes = {f: frame_labels(scene, frame=f)[1] for f in frames}
    rows = {}
    for name, level, precision in VARIANTS:
        sc = scene.with_overrides(precision=precision)
        fs.render_frame(sc, frames[0], level=level, backend=backend)  # warm-up
        times = []
        for k in range(repeats):
            t0 = time.perf_counter()
            fs.render_frame(sc, frames[k % len(frames)], level=level, backend=backend)
            times.append((time.perf_counter() - t0) * 1e3)
        errs = [map_errors(ref[f], clean_map_db(sc, f, level, backend), boxes[f], region_db=REGION_DB,
                           dynamic_range_db=DYNAMIC_RANGE_DB) for f in frames]
        rows[name] = {"ms": statistics.median(times), "max_db": max(e["max_db"] for e in errs),
                       "mean_db": max(e["mean_db"] for e in errs), "peak_bins": max(e["peak_bins"] for e in errs),
                       "psnr_db": min(e["psnr_db"] for e in errs)}
    return rows


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--frames", type=int, default=5,
                   help="frames per scene on which errors are measured (spread as predict_errors does)")
    p.add_argument("--plot", default="docs/img/fidelity_tradeoff.png")
    args = p.parse_args(argv)
    print(f"# fidelity_tradeoff  preset=tef810x-paper  repeats={args.repeats}  python {platform.python_version()}"
          f"  numpy {np.__version__}")
    print(f"{'scene':>24} {'level':>13} {'ms/frame':>9} {'x faster':>8} {'max dB':>8} {'mean dB':>8} "
          f"{'peak bins':>9} {'PSNR dB':>8} {'predicted':>9}")
    results = {}
    for name, scene in scenes().items():
        rows = measure(scene, error_frames(scene, args.frames), args.repeats)
        pred = predict_errors(scene, n_frames=args.frames)
        res = fs.resolve(scene)
        auto, why = res.level, res.level_reason
        for row, level, precision in VARIANTS:
            r = rows[row]
            pr = predict_errors(scene.with_overrides(precision=precision), n_frames=args.frames).errors_db[level]
            print(f"{name:>24} {row:>13} {r['ms']:>9.2f} {rows['sample']['ms'] / r['ms']:>8.1f} {r['max_db']:>8.3f} "
                  f"{r['mean_db']:>8.3f} {r['peak_bins']:>9.2f} {r['psnr_db']:>8.1f} {pr:>9.3f}")
        print(f"{'':>24} auto -> {auto}: {why}")
        results[name] = {"rows": rows, "auto": auto, "predicted": pred.errors_db}
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4.5))
        marks = dict(zip(LEVELS, "os^D"))
        for i, (name, res) in enumerate(results.items()):
            for level in LEVELS:
                r = res["rows"][level]
                ax.scatter(r["ms"], max(r["mean_db"], 1e-4), marker=marks[level], color=f"C{i}",
                           label=name if level == "rd-direct" else None)
            ax.plot([res["rows"][lv]["ms"] for lv in LEVELS], [max(res["rows"][lv]["mean_db"], 1e-4) for lv in LEVELS],
                    color=f"C{i}", lw=0.6)
        ax.axhline(0.5, ls="--", color="gray", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per frame (2-core CPU)")
        ax.set_ylabel("mean |dB error| on target region vs sample")
        ax.set_title("fidelity levels: markers o rd-direct, s frame, ^ chirp, D sample (1e-4 = exact)", fontsize=8)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.plot)
        print(f"# plot: {args.plot}")
    return results


if __name__ == "__main__":
    main()
