"""Issue 31's headline test: does a detector trained on drawn front ends carry to a radar whose
front end it was never shown, and which lever closes more of the gap, drawing front ends or
normalising the detector's input to each map's noise floor?

    python benchmarks/front_end_gap.py [--out front_end_gap] [--sequences 1000] [--test-sequences 500]

Sources (the paper's population, compare.defaults.POPULATION, each with its own seed):

* ``fast``: the default free-space ``rd-direct`` set (the preset's front end: 12 dB noise
  figure, no impairments), as in the default report;
* ``drawn``: the same population at ``frame`` with a front end drawn per sequence from
  scenes/front_ends_dataset.yaml's distributions;
* ``fast-drawn``: the cheapest level, ``rd-direct``, with front ends drawn from
  scenes/front_ends_fast_dataset.yaml (rd-direct's map model of a front end: the floor from
  the noise figure, dithered ADCs only, leakage and DC as tones; no phase noise);
* ``matched``: the same population at ``frame`` with the test radar's own front end (what a
  user who knew the radar would render: the upper bound);
* test ``unseen``: the same population at ``chirp`` with one fixed front end that ``drawn``
  never draws (a 9-bit ADC, which the distribution's {8, 10, 12, 14} bits leave out, at
  -18 dBm full scale; noise figure 16 dB; leakage -45 dBm at 8 cm; a -80 dBm DC offset;
  phase noise -92 dBc/Hz at 100 kHz; 100 x 40 deg beams): its floor (~-112 dBm, set by the
  quantisation) lies inside the report's dynamic range, as in measured maps.

Two reports on the same sets: the paper's fixed-range input (``--normalise range``) and the
input shifted to each map's own floor (``--normalise floor``), budgets of the test source's
own training part beside them. Everything is kept under ``--out``: a rerun renders nothing
already rendered and retrains no finished detector. Prints detection at 0.3 false alarms per
frame and AP with their 95 % intervals, and the paired gaps between ``matched`` and each
other source.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import yaml

import fmcw_sim as fs
from compare.defaults import POPULATION, config
from compare.report import ReportSettings, run_report

ROOT = Path(__file__).resolve().parents[1]

#: the test radar's front end: no field of it is one that scenes/front_ends_dataset.yaml draws
UNSEEN = {
    "radar": {"noise_figure_db": 16.0, "antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 100.0,
              "elevation_beamwidth_deg": 40.0},
    "impairments": {"adc": {"bits": 9, "full_scale_dbm": -18.0}, "leakage": {"power_dbm": -45.0, "range_m": 0.08},
                    "dc_offset_dbm": -80.0, "phase_noise": {"dbc_hz_at_100khz": -92.0}},
}
SEEDS = {"drawn": 23, "fast-drawn": 37, "matched": 29, "unseen": 31}


def set_config(name: str, n: int) -> dict:
    """The dataset config of one set of the experiment (see the module docstring)."""
    if name == "fast":
        return config("fast", n)
    c = copy.deepcopy(POPULATION)
    c.update(n_sequences=n, seed=SEEDS[name], fidelity="chirp" if name == "unseen" else "frame")
    if name == "fast-drawn":
        c = yaml.safe_load((ROOT / "scenes" / "front_ends_fast_dataset.yaml").read_text())
        c.update(n_sequences=n, seed=SEEDS[name])
        return c
    if name == "drawn":
        drawn = yaml.safe_load((ROOT / "scenes" / "front_ends_dataset.yaml").read_text())
        c["radar"].update(antenna_pattern="gaussian", azimuth_beamwidth_deg=120.0, elevation_beamwidth_deg=30.0)
        c["front_end"] = drawn["front_end"]
    else:
        c["radar"].update(UNSEEN["radar"])
        c["impairments"] = copy.deepcopy(UNSEEN["impairments"])
    return c


def render(name: str, n: int, data: Path, workers: int) -> Path:
    """Render (or resume) one set into ``data/NAME.zarr``; returns its path."""
    p = data / f"{name}.zarr"
    cfg = fs.dataset_config_from_dict(set_config(name, n))
    t = time.perf_counter()
    fs.render_dataset_parallel(cfg, p, workers=workers, chunk_sequences=max(1, min(25, n // (4 * workers))))
    print(f"{name}: {n} sequences in {time.perf_counter() - t:.0f} s ({p})", flush=True)
    return p


def _ci(v: dict) -> str:
    return f"{v['estimate']:.3f} [{v['lo']:.3f}, {v['hi']:.3f}]"


def summary(results: dict[str, dict]) -> str:
    """A Markdown table of both reports: detection at 0.3 FA/frame and AP per source, and the gaps."""
    names = list(next(iter(results.values()))["evaluation"]["detectors"])
    lines = ["| detector trained on | " + " | ".join(f"DR@0.3 ({k}) | AP ({k})" for k in results) + " |",
             "|---|" + "---|---|" * len(results)]
    for n in names:
        cells = []
        for r in results.values():
            d = r["evaluation"]["detectors"][n]
            cells += [_ci(d["detection_at_0.3"]), _ci(d["ap"])]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += ["", "| paired difference | input | metric | estimate [95 % interval] | real |", "|---|---|---|---|---|"]
    for k, r in results.items():
        for d in r["evaluation"]["differences"]:
            pair = {d["a"], d["b"]}
            others = pair & {"drawn", "fast", "fast-drawn"}
            if d["metric"] in ("detection_at_0.3", "ap") and "matched" in pair and others:
                other = (pair - {"matched"}).pop()
                sign = 1.0 if d["a"] == "matched" else -1.0
                lo, hi = sorted((sign * d["lo"], sign * d["hi"]))
                lines.append(f"| matched - {other} | {k} | {d['metric']} | {sign * d['estimate']:+.3f} "
                             f"[{lo:+.3f}, {hi:+.3f}] | {'yes' if d['real'] else 'no'} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("front_end_gap"))
    ap.add_argument("--sequences", type=int, default=1000, help="sequences of each training set")
    ap.add_argument("--test-sequences", type=int, default=500)
    ap.add_argument("--budgets", default="10,100")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    data = args.out / "data"
    data.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    paths = {name: render(name, args.sequences, data, args.workers)
             for name in ("fast", "fast-drawn", "drawn", "matched")}
    test = render("unseen", args.test_sequences, data, args.workers)
    results = {}
    for norm in ("range", "floor"):
        st = ReportSettings(budgets=tuple(int(b) for b in args.budgets.split(",")), seeds=args.seeds,
                            input_normalisation=norm)
        results[norm] = run_report(paths, ("unseen", test), args.out / norm, st,
                                   notes=["Issue 31's front-end test (benchmarks/front_end_gap.py): the test radar's "
                                          "front end is one the `drawn` set never draws."])
    table = summary(results)
    (args.out / "summary.md").write_text(table + "\n")
    (args.out / "summary.json").write_text(json.dumps({k: r["evaluation"]["detectors"] for k, r in results.items()},
                                                      default=float))
    print(table)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
