"""rd-direct's map model of a drawn front end against ``frame`` with the same front end: the
noise floor, the histogram of the noise bins and the static tones, per sequence, and the cost.

    python benchmarks/front_end_floor.py [--config scenes/front_ends_fast_dataset.yaml] [--sequences 40]

Every sequence of the config is rendered at ``rd-direct`` (its own level) and again at
``frame`` with the same scene (targets, front end, noise seed). Per frame: the floor (the
map's median, dB) of each; the 5/25/50/75/95 % quantiles of the bins outside the targets'
boxes (dilated by 2 bins); the zero-Doppler row's strongest bin within 0.3 m (the leakage
and DC tones). Prints the distribution of the differences over every frame and the ms per
frame of each level, measured in this one run; beside them, the same differences between
``frame`` and ``frame`` with another noise seed: what two draws of one front end differ by,
the yardstick for rd-direct's.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fmcw_sim as fs

QUANTILES = (5, 25, 50, 75, 95)


def compare_sequence(scene, sequence: int):
    """Per-frame statistics of one sequence at both levels, and the seconds each took."""
    secs = {}
    maps = {}
    for level, seed in (("rd-direct", scene.seed), ("frame", scene.seed), ("frame-reseeded", scene.seed + 10_000)):
        sc = scene.with_overrides(fidelity=level.split("-")[0] if level != "rd-direct" else level, seed=seed)
        t = time.perf_counter()
        maps[level] = [fs.render_frame(sc, f, sequence=sequence) for f in range(sc.frames)]
        secs[level] = time.perf_counter() - t
    radar = scene.radar
    near = np.asarray(radar.range_axis_m) <= 0.3
    row = radar.n_doppler // 2
    out = {}
    for name, other in (("rd-direct", maps["rd-direct"]), ("frame reseeded", maps["frame-reseeded"])):
        o = out[name] = {"floor": [], "quantiles": [], "tone": []}
        for a, b in zip(other, maps["frame"]):
            keep = ~fs.boxes.box_mask(b.boxes, b.rd_db.shape, dilate=2)
            o["floor"].append(float(np.median(a.rd_db) - np.median(b.rd_db)))
            o["quantiles"].append(np.percentile(a.rd_db[keep], QUANTILES) - np.percentile(b.rd_db[keep], QUANTILES))
            o["tone"].append(float(a.rd_db[row, near].max() - b.rd_db[row, near].max()))
    return out, secs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="scenes/front_ends_fast_dataset.yaml")
    ap.add_argument("--sequences", type=int, default=40)
    args = ap.parse_args()
    cfg = fs.load_dataset_config(args.config)
    stats = {k: {"floor": [], "quantiles": [], "tone": []} for k in ("rd-direct", "frame reseeded")}
    secs = {"rd-direct": 0.0, "frame": 0.0, "frame-reseeded": 0.0}
    for s in range(args.sequences):
        o, t = compare_sequence(cfg.sequence_scene(s), s)
        for name in stats:
            for k in stats[name]:
                stats[name][k].extend(o[name][k])
        for k in secs:
            secs[k] += t[k]
    n = len(stats["rd-direct"]["floor"])
    print(f"{args.config}: {args.sequences} sequences, {n} frames; |difference| from frame (same scenes): "
          "median / 95 % / max, dB\n")
    print("| statistic | rd-direct | frame, another noise seed |\n|---|---|---|")

    def cells(x):
        x = np.abs(np.asarray(x))
        return f"{np.median(x):.3f} / {np.percentile(x, 95):.3f} / {x.max():.3f}"

    rows = [("floor (map median)", lambda st: st["floor"])]
    rows += [(f"noise bins' {p} % quantile", lambda st, i=i: np.asarray(st["quantiles"])[:, i])
             for i, p in enumerate(QUANTILES)]
    rows += [("leakage/DC tone (zero Doppler, < 0.3 m)", lambda st: st["tone"])]
    for label, get in rows:
        print(f"| {label} | {cells(get(stats['rd-direct']))} | {cells(get(stats['frame reseeded']))} |")
    print(f"\nmean signed floor difference: rd-direct {np.mean(stats['rd-direct']['floor']):+.3f} dB, "
          f"frame reseeded {np.mean(stats['frame reseeded']['floor']):+.3f} dB")
    print(f"ms per frame: rd-direct {1e3 * secs['rd-direct'] / n:.1f}, frame {1e3 * secs['frame'] / n:.1f} "
          f"(ratio {secs['frame'] / secs['rd-direct']:.2f})")


if __name__ == "__main__":
    main()
