"""Random-order reading of a large dataset through ``open_dataset``: speed and memory.

    python benchmarks/dataset_read.py [--sequences 2000] [--frames 5] [--reads 5000] [--out out/read_bench.h5]

Renders (once; kept for later runs) a randomised dataset of the paper's recordings
(``scenes/paper_dataset.yaml`` at ``rd-direct``) of ``--sequences`` x ``--frames``
maps, then, in a fresh process that does nothing else, opens it with
``fmcw_sim.open_dataset`` and reads ``--reads`` frames in random order: the noisy
map, the clean map and the frame's boxes, as a training loop does. Prints frames per
second and the reader process's peak resident memory (the target: under 200 MB for
2000 x 5, i.e. a file far larger than what is held in memory).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

READER = r"""
import json, sys, time
import numpy as np
import fmcw_sim as fs


def peak_rss_kib():  # this process's own peak (getrusage would include the parent's, through exec)
    with open("/proc/self/status") as fh:
        return next(int(ln.split()[1]) for ln in fh if ln.startswith("VmHWM:"))


path, reads = sys.argv[1], int(sys.argv[2])
rss0 = peak_rss_kib()
t0 = time.perf_counter()
with fs.open_dataset(path) as ds:
    t_open = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    order = rng.integers(0, [ds.n_sequences, ds.n_frames], size=(reads, 2))
    total = 0.0
    t0 = time.perf_counter()
    for s, f in order:
        x, y, b = ds.rd_db[s, f], ds.rd_clean_db[s, f], ds.frame_boxes(s, f)
        total += float(x[0, 0]) + float(y[0, 0]) + len(b)
    dt = time.perf_counter() - t0
    shape = ds.shape
print(json.dumps({"shape": shape, "open_s": t_open, "fps": reads / dt, "ms_per_frame": 1e3 * dt / reads,
                  "peak_rss_mb": peak_rss_kib() / 1024,
                  "rss_after_import_mb": rss0 / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequences", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--reads", type=int, default=5000)
    ap.add_argument("--out", default=str(ROOT / "out" / "read_bench.h5"))
    args = ap.parse_args()
    out = Path(args.out)
    import fmcw_sim as fs

    config = fs.load_dataset_config(ROOT / "scenes" / "paper_dataset.yaml")
    config = config.model_copy(update={"n_sequences": args.sequences, "frames": args.frames,
                                       "fidelity": "rd-direct"})
    fresh = True
    if out.exists():
        try:
            with fs.open_dataset(out) as ds:
                fresh = ds.shape[:2] != (args.sequences, args.frames)
        except fs.DatasetError as exc:  # an older format or a damaged file: render it again
            print(f"re-rendering: {exc}")
    if fresh:
        out.unlink(missing_ok=True)
        t = time.perf_counter()
        fs.render_dataset_to_file(config, out, progress=True, resume=True)
        print(f"rendered {args.sequences} x {args.frames} frames in {time.perf_counter() - t:.0f} s")
    size_mb = out.stat().st_size / 2**20
    res = subprocess.run([sys.executable, "-c", READER, str(out), str(args.reads)], capture_output=True, text=True,
                         check=True)
    r = json.loads(res.stdout)
    raw_mb = 2 * 4 * r["shape"][0] * r["shape"][1] * r["shape"][2] * r["shape"][3] / 2**20
    print("| dataset | file MB | maps in memory would be MB | reads | frames/s | ms/frame | peak RSS MB | "
          "RSS after imports MB |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| {r['shape'][0]} x {r['shape'][1]} x {r['shape'][2]} x {r['shape'][3]} | {size_mb:.0f} | {raw_mb:.0f} | "
          f"{args.reads} random | {r['fps']:.0f} | {r['ms_per_frame']:.2f} | {r['peak_rss_mb']:.0f} | "
          f"{r['rss_after_import_mb']:.0f} |")
    ok = r["peak_rss_mb"] < 200
    print(json.dumps({"peak_rss_under_200_mb": ok}))


if __name__ == "__main__":
    main()
