"""Both recipes side by side at two widths: the same data, seed and CPU budget each.

    python benchmarks/recipes.py --data SIM.h5 --heldout HELDOUT.h5 --out DIR
        [--minutes 8] [--recipes paper,paired] [--widths 1,0.5] [--batch 16] [--seed 0]
        [--also CHECKPOINT ...]

Trains one run per (recipe, width) from scratch with ``neural-gen train`` (each
recipe's default conditioning and losses; ``--time-limit-min`` sets the budget, so
the wider networks get fewer iterations: equal cost, not equal steps), then runs
``neural-gen evaluate`` on all of them at once (plus any ``--also`` checkpoint, such
as the shipped one) and prints its side-by-side table. A run directory that already
holds a checkpoint is reused, so an interrupted benchmark resumes. The evaluation is
written to ``DIR/eval`` (``report.md``, ``metrics.json``, example PNGs).

On one machine the table says what each recipe and width buys for the same minutes of
CPU; it is not the result of a full-length training run.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from neural_gen import cli
from neural_gen.evaluate import side_by_side


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="training dataset (the simulator's)")
    ap.add_argument("--heldout", required=True, help="held-out dataset for evaluate")
    ap.add_argument("--out", required=True, help="directory of the runs and the evaluation")
    ap.add_argument("--minutes", type=float, default=8.0, help="training budget of each run (default 8)")
    ap.add_argument("--recipes", default="paper,paired")
    ap.add_argument("--widths", default="1,0.5")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--also", action="append", default=[], help="another checkpoint to evaluate beside the runs")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    checkpoints = []
    for recipe in args.recipes.split(","):
        for width in _floats(args.widths):
            run = out / f"{recipe}_w{width:g}"
            ck = run / "checkpoint"
            if not (ck / "config.json").exists():
                shutil.rmtree(run, ignore_errors=True)
                t0 = time.perf_counter()
                rc = cli.main(["train", "--data", args.data, "--out", str(run), "--recipe", recipe,
                               "--width", f"{width:g}", "--batch", str(args.batch), "--seed", str(args.seed),
                               "--iterations", "1000000", "--time-limit-min", f"{args.minutes:g}",
                               "--preview-every", "1000000", "--checkpoint-every", "1000000"])
                if rc:
                    raise SystemExit(f"{run}: neural-gen train exited with {rc}")
                print(f"{run.name}: {time.perf_counter() - t0:.0f} s wall")
            checkpoints.append(ck)
    ev = out / "eval"
    shutil.rmtree(ev, ignore_errors=True)
    argv = ["evaluate", "--data", args.heldout, "--train", args.data, "-o", str(ev)]
    for ck in [*checkpoints, *args.also]:
        argv += ["--checkpoint", str(ck)]
    if cli.main(argv):
        raise SystemExit("neural-gen evaluate failed")
    results = json.loads((ev / "metrics.json").read_text())
    print()
    print("\n".join(side_by_side(results)))
    for ck, r in results.items():
        it = r["iterations_total"]
        print(f"{ck}: {r['train_seconds_total'] / max(it, 1):.2f} s per iteration over {it} iterations")


if __name__ == "__main__":
    main()
