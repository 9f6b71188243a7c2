"""Cost of a 5-frame group: the Generator-Predictor against the simulator, same boxes.

    python benchmarks/neural_cost.py --checkpoint CKPT --data HELDOUT.h5 [--groups 64] [--repeats 3]

Neural: ``neural_gen`` generator -> predictor -> pixel noise for ``--groups`` groups
(one batch of 64 by default), the boxes of the held-out sequences' first frames;
ms per group, median over the repeats, start-up (loading the networks, rendering the
50 empty maps) excluded and printed apart. Simulator: the same sequences' stored
scenes (``sequence_scenes``) rendered for 5 frames at ``rd-direct`` (the fastest
level) and at ``chirp``, noise on, labels included; ms per group, median over the
sequences. One machine, one run: the ratio is what to read.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import yaml
from fmcw_sim.dataset import open_dataset

import fmcw_sim as fs
from neural_gen.conditioning import box_directions
from neural_gen.evaluate import generate_for
from neural_gen.sample import pixel_noise, simulated_empty_maps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--groups", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sim-sequences", type=int, default=8)
    args = ap.parse_args()
    ds = open_dataset(args.data)
    seqs = [s for s in range(ds.n_sequences) if len(ds.frame_boxes(s, 0))]
    pick = [seqs[i % len(seqs)] for i in range(args.groups)]
    boxes = [ds.frame_boxes(s, 0) for s in pick]
    dirs = [box_directions(b, ds.frame_targets(s, 0)) for s, b in zip(pick, boxes)]
    t0 = time.perf_counter()
    empties = simulated_empty_maps(ds.attrs.radar)
    generate_for(args.checkpoint, boxes[:1], dirs[:1])  # warm-up: load, first call
    startup = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    times = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        clean, _, _ = generate_for(args.checkpoint, boxes, dirs, batch=64)
        for g in range(len(clean)):
            for f in range(clean.shape[1]):
                fs.add_map_noise(clean[g, f], pixel_noise(empties, rng))
        times.append((time.perf_counter() - t) / len(clean))
    neural_ms = statistics.median(times) * 1e3
    sim = {}
    for level in ("rd-direct", "chirp"):
        per = []
        for s in seqs[:args.sim_sequences]:
            d = yaml.safe_load(ds.sequence_info(s)["scene"])
            d.update(fidelity=level, frames=5)
            scene = fs.scene_from_dict(d)
            fs.render_frame(scene, 0)  # warm-up
            t = time.perf_counter()
            for f in range(5):
                fs.render_frame(scene, f)
            per.append(time.perf_counter() - t)
        sim[level] = statistics.median(per) * 1e3
    print("| source | ms per 5-frame group | vs neural |")
    print("|---|---|---|")
    print(f"| neural_gen (batch 64, {args.groups} groups; start-up {startup:.1f} s apart) | {neural_ms:.1f} | 1 |")
    for level, ms in sim.items():
        print(f"| fmcw_sim {level} (median of {min(len(seqs), args.sim_sequences)} sequences) | {ms:.1f} | "
              f"{ms / neural_ms:.2f} |")


if __name__ == "__main__":
    main()
