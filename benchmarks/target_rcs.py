"""Pedestrian and cyclist RCS as rendered, against the published 77 GHz figures.

    python benchmarks/target_rcs.py

For every ``rcs_model``: the RCS each target shows in a rendered, noise-free map (total
map power against a 0 dBsm point at the same range, 8 m, averaged over 8 gait or
crank phases; ``fmcw_sim.rendered_rcs_dbsm``) at aspects 0 (coming at the radar),
45, 90 (crossing), 135 and 180 degrees (going away), and the average over azimuth.
Published: pedestrian -8.1 dBsm averaged over azimuth (Fortuny-Guasch & Chareau,
JRC EUR 25762, 2013; Yamada, Toyota CRDL R&D Review 39(4), 2004; as MATLAB's
backscatterPedestrian uses it); bicyclist with rider by sector, front/rear -11.6,
oblique -13.2, side -8.1 dBsm (Belgiovane & Chen, EuCAP 2016; as MATLAB's
backscatterBicyclist uses them). The calibration is fitted on the first walker and
cyclist of each table; the others show how far it carries.
"""

from __future__ import annotations

import fmcw_sim as fs
from fmcw_sim._src.targets import BICYCLIST_RCS_DBSM, PEDESTRIAN_RCS_DBSM

ASPECTS = (0, 45, 90, 135, 180)
WALKERS = [("1.75 m at 1.4 m/s", {"height_m": 1.75, "speed_mps": 1.4}),
           ("1.60 m at 1.0 m/s", {"height_m": 1.60, "speed_mps": 1.0}),
           ("1.90 m at 1.8 m/s", {"height_m": 1.90, "speed_mps": 1.8})]
CYCLISTS = [("32 spokes at 4 m/s", {"n_spokes": 32, "speed_mps": 4.0}),
            ("16 spokes at 6 m/s", {"n_spokes": 16, "speed_mps": 6.0}),
            ("36 spokes at 2 m/s", {"n_spokes": 36, "speed_mps": 2.0})]


def main() -> None:
    print("| target | rcs_model | " + " | ".join(f"{a} deg" for a in ASPECTS) + " | azimuth average |")
    print("|---|---|" + "---|" * (len(ASPECTS) + 1))
    pub = {a: v for a, v in BICYCLIST_RCS_DBSM}
    print("| published pedestrian | | " + " | ".join("" for _ in ASPECTS) + f" | {PEDESTRIAN_RCS_DBSM} |")
    print("| published bicyclist | | " + " | ".join(f"{pub[a]}" for a in ASPECTS) + " | |")
    for kind, rows in (("pedestrian", WALKERS), ("cyclist", CYCLISTS)):
        for label, params in rows:
            for model in ("calibrated", "physical-optics", "chen-ellipsoid"):
                t = {"type": kind, **params, "rcs_model": model}
                vals = [fs.rendered_rcs_dbsm(t, aspect_deg=a) for a in ASPECTS]
                avg = fs.aspect_averaged_rcs_dbsm(t)
                print(f"| {kind} {label} | {model} | " + " | ".join(f"{v:.2f}" for v in vals) + f" | {avg:.2f} |",
                      flush=True)


if __name__ == "__main__":
    main()
