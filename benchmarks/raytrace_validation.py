"""Ray-traced return of a point target over a ground plane against the two-ray model.

    python benchmarks/raytrace_validation.py [--material concrete] [--height 0.6] [--plot docs/img/two_ray.png]

A 0 dBsm point at height h over the ground, radar 1 m up (paper preset), range swept
from 1.5 to 12 m. For each range: the peak of the noise-free RD map ray traced with
Sionna RT, of the analytic image-method model (direct and ground-reflected legs on
transmit and receive, half-space Fresnel coefficient for V polarisation, the same IF
synthesis and processing), and of free space. Prints the largest and mean |dB|
difference of traced against two-ray and saves a plot of the three curves.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy import constants

import fmcw_sim as fs
from fmcw_sim._src.core.paths import Paths
from fmcw_sim._src.core.processing import power_db, range_doppler_spectrum
from fmcw_sim._src.core.synthesis import synthesize_if
from fmcw_sim._src.materials import fresnel_reflection, material_properties
from fmcw_sim._src.raytrace.backend import RaytraceBackend

ROOT = Path(__file__).resolve().parents[1]


def rd_map(scene: fs.Scene, p: Paths) -> np.ndarray:
    r = scene.radar
    cube = synthesize_if(p.amplitude, p.delay_s, p.doppler_hz, n_samples=r.samples_per_chirp,
                         carrier_frequency_hz=r.carrier_frequency_hz, slope_hz_per_s=r.slope_hz_per_s,
                         sample_rate_hz=r.sample_rate_hz, sampling=r.sampling)
    return power_db(range_doppler_spectrum(cube, window_name=r.window, sampling=r.sampling, range_bins=r.range_bins))


def two_ray(scene: fs.Scene, target, material: str, *, ground: bool = True) -> Paths:
    """Image-method paths (Rappaport, Wireless Communications, 2nd ed., sec. 4.6)."""
    r = scene.radar
    radar = np.asarray(r.position_m)
    p = np.asarray(target, dtype=float)
    image = radar * [1, 1, -1]
    d_dir, d_gnd = np.linalg.norm(p - radar), np.linalg.norm(p - image)
    eps = material_properties(material, r.carrier_frequency_hz).complex_permittivity(r.carrier_frequency_hz)
    gamma = fresnel_reflection(eps, np.arcsin((radar[2] + p[2]) / d_gnd), "V")
    legs = [(d_dir, 1.0)] + ([(d_gnd, gamma)] if ground else [])
    scale = np.sqrt(r.tx_power_w) * r.antenna_gain_linear * r.wavelength_m / (4 * np.pi) ** 1.5
    amp = [scale * g1 * g2 / (d1 * d2) for d1, g1 in legs for d2, g2 in legs]
    tau = [(d1 + d2) / constants.c for d1, _ in legs for d2, _ in legs]
    shape = (1, r.chirps_per_frame, len(amp))
    return Paths(np.broadcast_to(np.asarray(amp), shape).copy(), np.broadcast_to(np.asarray(tau), shape).copy(),
                 np.zeros(shape))


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--material", default="concrete")
    ap.add_argument("--height", type=float, default=0.6, help="target height over the ground (m)")
    ap.add_argument("--plot", default=str(ROOT / "docs" / "img" / "two_ray.png"))
    args = ap.parse_args(argv)
    backend = RaytraceBackend()
    ranges = np.arange(1.5, 12.001, 0.05)
    rows = []
    for x in ranges:
        target = (float(x), 0.0, args.height)
        scene = fs.scene_from_dict({
            "radar": {"preset": "tef810x-paper", "position_m": [0, 0, 1]}, "frames": 1, "backend": "raytrace",
            "targets": [{"type": "point", "position_m": list(target), "velocity_mps": [0, 0, 0], "rcs_dbsm": 0}],
            "environment": {"ground": {"height_m": 0.0, "material": args.material}},
            "raytrace": {"clutter": False, "samples_per_point": 2000}, "noise": {"thermal": False}})
        traced = backend.paths(scene, 0.0, include_static=False).paths
        rows.append((x, rd_map(scene, traced).max(), rd_map(scene, two_ray(scene, target, args.material)).max(),
                     rd_map(scene, two_ray(scene, target, args.material, ground=False)).max()))
    data = np.asarray(rows)
    diff = np.abs(data[:, 1] - data[:, 2])
    print(f"# raytrace_validation  material={args.material}  target height {args.height} m  radar height 1 m")
    print(f"{'range m':>8} {'traced dBm':>11} {'two-ray dBm':>12} {'free dBm':>9} {'|diff| dB':>10}")
    for x, t, m, f in rows:
        print(f"{x:>8.2f} {t:>11.2f} {m:>12.2f} {f:>9.2f} {abs(t - m):>10.3f}")
    print(f"max |traced - two-ray| {diff.max():.3f} dB, mean {diff.mean():.3f} dB over {len(rows)} ranges; "
          f"multipath swing around free space {np.ptp(data[:, 1] - data[:, 3]):.1f} dB")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 3.6))
        ax.plot(data[:, 0], data[:, 3], ":", color="grey", label="free space")
        ax.plot(data[:, 0], data[:, 2], "-", color="C0", label=f"two-ray model ({args.material}, Fresnel V)")
        ax.plot(data[:, 0], data[:, 1], "o", ms=3, color="C3", markevery=3, label="ray traced (Sionna RT)")
        ax.set_xlabel("range (m)")
        ax.set_ylabel("RD map peak (dBm)")
        ax.set_title(f"0 dBsm point {args.height} m over {args.material}, radar 1 m up")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")
    return {"max_db": float(diff.max()), "mean_db": float(diff.mean())}


if __name__ == "__main__":
    main()
