"""Cost of one training iteration of the Generator-Predictor on this machine.

    fmcw-sim render-dataset scenes/paper_dataset.yaml -o out/sim40.h5 --n-sequences 40
    python benchmarks/train_step.py --data out/sim40.h5 [--recipe paired] [--width 0.5] [--batch 16]
        [--architecture paper|frames|sequence] [--peak-weight W] [--level-weight W] [--profile-weight W]
        [--extent-weight W]
        [--steps 12] [--profile]

One iteration is a discriminator step, a generator step and (the paper's architecture)
a predictor step (`neural_gen.train.Trainer.step`), the batches drawn from the dataset as training draws
them. Prints the median seconds per iteration over ``--steps`` (the first two, warm-up,
left out), iterations per hour, the share spent assembling the two batches, and with
``--profile`` the operators that take the time (torch.profiler, three iterations). One
machine, one run: compare rows measured together.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np
import torch

from neural_gen.train import Trainer, TrainSettings


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a simulated dataset with clean maps")
    ap.add_argument("--recipe", default="paired", choices=("paper", "paired"))
    ap.add_argument("--width", type=float, default=0.5)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--architecture", default="paper", choices=("paper", "frames", "sequence"))
    ap.add_argument("--peak-weight", type=float, default=0.0)
    ap.add_argument("--level-weight", type=float, default=0.0)
    ap.add_argument("--profile-weight", type=float, default=0.0)
    ap.add_argument("--extent-weight", type=float, default=0.0)
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        s = TrainSettings(recipe=args.recipe, width=args.width, batch=args.batch, seed=0, iterations=10**6,
                          device=args.device, architecture=args.architecture, peak_weight=args.peak_weight,
                          level_weight=args.level_weight, profile_weight=args.profile_weight,
                          extent_weight=args.extent_weight)
        tr = Trainer([args.data], f"{tmp}/run", s, log=lambda *_: None)
        times = []
        for _ in range(args.steps):
            t0 = time.perf_counter()
            tr.step()
            times.append(time.perf_counter() - t0)
        step = statistics.median(times[2:])
        rng = np.random.default_rng(0)
        batches = []
        for _ in range(args.steps):
            t0 = time.perf_counter()
            tr._batch(tr.pairs, rng)
            if tr.seqs is not None:
                tr._batch(tr.seqs, rng)
            batches.append(time.perf_counter() - t0)
        batch = statistics.median(batches)
        print("| architecture | recipe | width | batch | threads | s / iteration | iterations / hour | "
              "batch assembly |")
        print("|---|---|---|---|---|---|---|---|")
        print(f"| {args.architecture} | {args.recipe} | {args.width:g} | {args.batch} | {torch.get_num_threads()} | "
              f"{step:.3f} | "
              f"{3600 / step:.0f} | {batch:.3f} s ({100 * batch / step:.0f} %) |")
        if args.profile:
            from torch.profiler import ProfilerActivity, profile

            with profile(activities=[ProfilerActivity.CPU]) as p:
                for _ in range(3):
                    tr.step()
            print(p.key_averages().table(sort_by="self_cpu_time_total", row_limit=12))


if __name__ == "__main__":
    main()
