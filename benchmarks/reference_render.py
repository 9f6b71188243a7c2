"""The compare report's ray-traced reference: rendered in one process against one
worker process per core (the report's way since 0.7.1), same sequences.

    python benchmarks/reference_render.py [--sequences 16] [--workers N]

In-process: ``render_dataset_to_file`` into an HDF5 file (Dr.Jit's pool on every
core). Workers: ``render_dataset_parallel`` into a Zarr store on N local Dask workers
(default: one per core; one Dr.Jit thread each), chunks as the report sets them.
Both include their start-up (Sionna's, and Dask's for the workers). One run: the
ratio is what to read.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import fmcw_sim as fs
from compare.defaults import config, reference_chunk_sequences, reference_workers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequences", type=int, default=16)
    ap.add_argument("--workers", type=int, default=reference_workers())
    args = ap.parse_args()
    n, w = args.sequences, args.workers
    cfg = fs.dataset_config_from_dict(config("reference", n))
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        fs.render_dataset_to_file(cfg, Path(tmp) / "ref.h5")
        one = time.perf_counter() - t
        t = time.perf_counter()
        fs.render_dataset_parallel(cfg, Path(tmp) / "ref.zarr", workers=w,
                                   chunk_sequences=reference_chunk_sequences(n, w))
        many = time.perf_counter() - t
        shutil.rmtree(Path(tmp) / "ref.zarr", ignore_errors=True)
    frames = n * cfg.frames
    print(f"| how | seconds | s per frame |\n|---|---|---|\n"
          f"| in-process ({os.cpu_count()} cores) | {one:.1f} | {one / frames:.3f} |\n"
          f"| {w} workers | {many:.1f} | {many / frames:.3f} |\n\nratio {one / many:.2f}")


if __name__ == "__main__":
    main()
