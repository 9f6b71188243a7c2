"""Mutation kill rates per module from a stratified random sample of mutmut's mutants.

    pip install -e '.[test,mutation]'
    python benchmarks/mutation_sample.py [--fraction 0.16] [--min-per-module 30] [--seed 20261215]
    python benchmarks/mutation_sample.py --report-only      # the table of the last run

A full ``mutmut run`` of everything configured in ``pyproject.toml`` (about 4 700
mutants) takes hours on 2 cores; this runs a seeded sample of each module (``fraction``
of its mutants, at least ``min-per-module``) and prints, per module, the mutants
sampled, killed and survived, the kill rate with its 95 % Wilson interval, and the
overall rates weighted by each module's size (a stratified estimate). The survivors'
names follow, for ``mutmut show NAME``. The figures go into docs/mutation.md.
"""

from __future__ import annotations

import argparse
import collections
import math
import random
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_AND_RADAR = re.compile(r"^fmcw_sim\._src\.(core\.|radar$)")


def _results() -> dict[str, str]:
    out = subprocess.run(["mutmut", "results", "--all", "true"], cwd=ROOT, capture_output=True, text=True, check=True)
    res = {}
    for line in out.stdout.splitlines():
        if ":" in line:
            name, status = line.rsplit(":", 1)
            res[name.strip()] = status.strip()
    return res


def _module(name: str) -> str:
    return re.sub(r"\.x[_ǁ].*$", "", name)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def sample(names: list[str], fraction: float, minimum: int, seed: int) -> list[str]:
    by = collections.defaultdict(list)
    for n in names:
        by[_module(n)].append(n)
    rng = random.Random(seed)
    picked = []
    for mod in sorted(by):  # mutants in mutmut's listing order within each module
        ns = by[mod]
        picked += rng.sample(ns, min(len(ns), max(minimum, round(fraction * len(ns)))))
    return picked


def report(results: dict[str, str], sampled: list[str]) -> None:
    sizes = collections.Counter(_module(n) for n in results)
    counts = collections.defaultdict(collections.Counter)
    for n in sampled:
        counts[_module(n)][results.get(n, "missing")] += 1
    print("| module | mutants | sampled | killed | survived | kill rate (95 % CI) |")
    print("|---|---|---|---|---|---|")
    groups = {"core/ and radar.py": CORE_AND_RADAR, "everything configured": re.compile(".")}
    for mod in sorted(counts):
        c = counts[mod]
        killed = c["killed"] + c["timeout"]
        done = killed + c["survived"]
        lo, hi = wilson(killed, done)
        print(f"| `{mod.replace('fmcw_sim._src.', '')}` | {sizes[mod]} | {done} | {killed} | {c['survived']} | "
              f"{killed / done:.0%} ({lo:.0%}-{hi:.0%}) |" if done else f"| `{mod}` | {sizes[mod]} | 0 | | | |")
    for label, pattern in groups.items():
        def done_of(m):
            c = counts[m]
            return c["killed"] + c["timeout"] + c["survived"]

        mods = [m for m in counts if pattern.search(m) and done_of(m)]
        missing = sorted(m for m in sizes if pattern.search(m) and m not in mods)
        total = sum(sizes[m] for m in mods)
        rate = var = 0.0
        for m in mods:
            c = counts[m]
            killed, done = c["killed"] + c["timeout"], done_of(m)
            p, w = killed / done, sizes[m] / total
            rate += w * p
            var += w * w * p * (1 - p) / done * (1 - done / sizes[m])  # finite-population correction
        half = 1.96 * math.sqrt(var)
        note = f"; no sampled mutant of {', '.join(missing)} finished" if missing else ""
        print(f"| **{label}** (stratified over {len(mods)} modules, weighted by size{note}) | {total} | "
              f"{sum(done_of(m) for m in mods)} | | | **{rate:.1%}** (+-{half:.1%}) |")
    surv = sorted(n for n in sampled if results.get(n) == "survived")
    print(f"\nsurvivors ({len(surv)}):")
    for n in surv:
        print(f"  {n}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fraction", type=float, default=0.16)
    ap.add_argument("--min-per-module", type=int, default=30)
    ap.add_argument("--seed", type=int, default=20261215)
    ap.add_argument("--max-children", type=int, default=2)
    ap.add_argument("--report-only", action="store_true", help="print the table of the sample in mutants/sample.txt")
    args = ap.parse_args()
    listing = ROOT / "mutants" / "sample.txt"
    if not args.report_only:
        # generate the mutants (and the per-test statistics) without running any, to list them
        subprocess.run(["mutmut", "run", "--max-children", str(args.max_children), "no-such-mutant*"], cwd=ROOT,
                       check=False, stdout=subprocess.DEVNULL)
        names = list(_results())
        picked = sample(names, args.fraction, args.min_per_module, args.seed)
        listing.write_text("\n".join(picked))
        print(f"running {len(picked)} of {len(names)} mutants", file=sys.stderr)
        subprocess.run(["mutmut", "run", "--max-children", str(args.max_children), *picked], cwd=ROOT, check=False,
                       stdout=subprocess.DEVNULL)
    report(_results(), listing.read_text().split())


if __name__ == "__main__":
    main()
