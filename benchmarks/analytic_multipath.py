"""The analytic image method against the ray tracer (paths and maps), and its cost against
free space, on the shipped environment scenes and on drawn streets.

    python benchmarks/analytic_multipath.py [--streets 50] [--cost-sequences 6] [--census 20]

Census: the moving paths a street adds against free space, and the share of them under
one map cell's thermal noise (what dropping invisible paths could save).

Accuracy: per scene, the specular paths of frame 0 (diffuse clutter off on both sides:
the ray tracer's is stochastic), matched by length (1e-4 m) and Doppler (0.5 Hz; the ray
tracer's vertices are float32), paths of equal length and Doppler matched by power, the
ray tracer's reciprocal pairs merged (one path of twice the amplitude for a single-channel
radar, as the image method gives them);
reported: paths each side, matched share, the largest length and Doppler differences, the
power error's median and 95th percentile and the share within 1 dB over paths within 60 dB
of the strongest; and the clean map's error at ``chirp`` (mean |dB| over the targets'
boxes and over the map within 40 dB of its peak). Streets are scenes/streets_dataset.yaml's
places (cars as boxes, posts as cylinders), one sequence each.

Cost: the paper population (compare.defaults.POPULATION) in streets, ms per frame at
rd-direct, frame and chirp, free space against the image method with its static returns
and diffuse clutter, medians over sequences, measured in this one run.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
from scipy import constants

import fmcw_sim as fs
from fmcw_sim import backend_for, clean_map_db

SHIPPED = ["scenes/pedestrian_over_ground.yaml", "scenes/cyclist_past_wall.yaml", "scenes/corridor_pedestrian.yaml"]


def _live(p):
    a = p.amplitude[0, 0]
    k = np.abs(a) > 0
    return a[k], p.delay_s[0, 0][k] * constants.c, p.doppler_hz[0, 0][k]


def merge_reciprocal(a, length, fd):
    """The ray tracer's reciprocal pairs (out one way and back the other: one delay, one
    Doppler, one amplitude) as one path of their summed amplitude, as the image method gives
    them for a single-channel radar."""
    order = np.argsort(length)
    a, length, fd = a[order], length[order], fd[order]
    keep = np.ones(len(a), bool)
    out = a.copy()
    i = 0
    while i < len(a) - 1:
        j = i + 1
        if (abs(length[j] - length[i]) < 1e-5 and abs(fd[j] - fd[i]) < 0.05
                and abs(abs(a[j]) - abs(a[i])) < 0.02 * abs(a[i])):
            out[i] = a[i] + a[j]
            keep[j] = False
            i += 2
        else:
            i += 1
    return out[keep], length[keep], fd[keep]


def match_paths(rt, an) -> dict:
    """Greedy matching of the ray tracer's paths to the analytic ones (see the docstring)."""
    (a1, l1, f1), (a2, l2, f2) = merge_reciprocal(*rt), an
    order2 = np.argsort(l2)
    l2s = l2[order2]
    used = np.zeros(len(a2), bool)
    top = np.abs(a1).max() if len(a1) else 1.0
    err, dl, dfd, rel = [], [], [], []
    for i in np.argsort(-np.abs(a1)):  # strongest first: ties in length and Doppler go by power
        lo, hi = np.searchsorted(l2s, [l1[i] - 1e-4, l1[i] + 1e-4])
        cand = [order2[j] for j in range(lo, hi) if not used[order2[j]] and abs(f2[order2[j]] - f1[i]) < 0.5]
        if not cand:
            continue
        j = max(cand, key=lambda c: abs(a2[c]))
        used[j] = True
        err.append(20 * np.log10(abs(a2[j]) / abs(a1[i])))
        dl.append(abs(l2[j] - l1[i]))
        dfd.append(abs(f2[j] - f1[i]))
        rel.append(20 * np.log10(abs(a1[i]) / top))
    err, rel = np.asarray(err), np.asarray(rel)
    sel = rel > -60.0
    e = np.abs(err[sel]) if sel.any() else np.zeros(1)
    return {"rt": len(a1), "an": len(a2), "matched": len(err), "dl": max(dl, default=0.0), "dfd": max(dfd, default=0.0),
            "median": float(np.median(e)), "p95": float(np.percentile(e, 95)), "within1": float(np.mean(e <= 1.0))}


def map_error(scene) -> tuple[float, float]:
    """Mean |dB| of the analytic clean map against the ray-traced one at chirp, frame 0:
    over the targets' boxes, and over the map within 40 dB of its peak."""
    rt = scene.with_overrides(noise={"thermal": False})
    an = rt.with_overrides(backend="analytic")
    m_rt, m_an = clean_map_db(rt, 0, "chirp"), clean_map_db(an, 0, "chirp")
    e = np.abs(m_an - m_rt)
    fr = fs.render_frame(rt, 0, level="rd-direct")
    mask = fs.boxes.box_mask(fr.boxes, m_rt.shape, dilate=1)
    region = m_rt > m_rt.max() - 40.0
    return (float(e[mask].mean()) if mask.any() else float("nan")), float(e[region].mean())


def accuracy(scene) -> dict:
    sc = scene.with_overrides(raytrace={**scene.raytrace.model_dump(), "clutter_diffuse": False})
    an = sc.with_overrides(backend="analytic")
    dt = np.zeros((sc.radar.n_tx, 1))
    out = match_paths(_live(backend_for(sc).paths(sc, 0.0, dt).paths), _live(backend_for(an).paths(an, 0.0, dt).paths))
    out["box_db"], out["map_db"] = map_error(sc)
    return out


def cost(n: int, frames: int) -> dict:
    from compare.defaults import POPULATION

    streets = fs.load_dataset_config("scenes/streets_dataset.yaml")
    c = copy.deepcopy(POPULATION)
    c.update(n_sequences=n, frames=frames, seed=5, radar=streets.radar.model_dump(mode="json"))
    free = fs.dataset_config_from_dict(c)
    street = streets.with_overrides(n_sequences=n, frames=frames, sequences_per_place=1)
    out = {}
    for level in ("rd-direct", "frame", "chirp"):
        times = {"free space": [], "street": []}
        for s in range(n):
            for name, cfg in (("free space", free), ("street", street)):
                sc = cfg.sequence_scene(s).with_overrides(backend="analytic", fidelity=level,
                                                          raytrace={"clutter_diffuse": True})
                sc = sc.with_overrides(targets=list(free.sequence_scene(s).targets))  # the same movers
                fs.render_frame(sc, 0, sequence=s)  # the place's static returns, once
                t = time.perf_counter()
                for f in range(1, frames):
                    fs.render_frame(sc, f, sequence=s)
                times[name].append((time.perf_counter() - t) / max(1, frames - 1))
        out[level] = {k: float(np.median(v)) for k, v in times.items()}
    return out


def census(n: int) -> dict:
    """The moving paths of the paper population in ``n`` drawn streets against free space
    (frame 0), and the share of the street's lying more than 20/30/40 dB below one map
    cell's thermal noise (k T F B per sample times the Hann windows' noise bandwidth, 1.5
    per axis, over the cells): what dropping invisible paths could save."""
    from compare.defaults import POPULATION

    streets = fs.load_dataset_config("scenes/streets_dataset.yaml")
    c = copy.deepcopy(POPULATION)
    c.update(n_sequences=n, frames=1, seed=5, radar=streets.radar.model_dump(mode="json"))
    free = fs.dataset_config_from_dict(c)
    street = streets.with_overrides(n_sequences=n, frames=1, sequences_per_place=1)
    counts, below = [], {20: [], 30: [], 40: []}
    for s in range(n):
        fr = free.sequence_scene(s).with_overrides(backend="analytic", fidelity="rd-direct")
        movers = list(fr.targets)
        if not movers:
            continue
        sc = street.sequence_scene(s).with_overrides(backend="analytic", fidelity="rd-direct",
                                                     raytrace={"clutter_diffuse": True}, targets=movers)
        r = sc.radar
        moving = backend_for(sc).paths(sc, 0.0, np.zeros((r.n_tx, 1)), include_static=False).paths
        a2 = np.abs(moving.amplitude[0, 0]) ** 2
        n_free = backend_for(fr).paths(fr, 0.0, np.zeros((fr.radar.n_tx, 1)), include_static=False).paths.n_paths
        cell = r.noise_power_w * 1.5 ** 2 / (r.chirps_per_frame * r.samples_per_chirp)
        counts.append((n_free, a2.size))
        for k in below:
            below[k].append(float(np.mean(a2 < cell * 10 ** (-k / 10))))
    counts = np.asarray(counts, float)
    return {"free": float(np.median(counts[:, 0])), "street": float(np.median(counts[:, 1])),
            "ratio": float(np.median(counts[:, 1] / counts[:, 0])),
            "below": {k: float(np.median(v)) for k, v in below.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--streets", type=int, default=50)
    ap.add_argument("--cost-sequences", type=int, default=6)
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--census", type=int, default=20, help="streets of the path census (0: none)")
    args = ap.parse_args()
    scenes = [(f, fs.load_scene(f)) for f in SHIPPED]
    streets = fs.load_dataset_config("scenes/streets_dataset.yaml").with_overrides(
        n_sequences=max(1, args.streets), sequences_per_place=1)
    scenes += [(f"street {p}", streets.sequence_scene(p)) for p in range(args.streets)]
    rows = []
    t0 = time.perf_counter()
    for name, sc in scenes:
        r = accuracy(sc)
        rows.append((name, r))
    print("| scene | paths (ray tracer / analytic / matched) | max length diff (m) | max Doppler diff (Hz) | "
          "power error median / 95 % (dB) | within 1 dB | map error, boxes / within 40 dB (dB) |")
    print("|---|---|---|---|---|---|---|")
    for name, r in rows[:len(SHIPPED)]:
        print(f"| {name} | {r['rt']} / {r['an']} / {r['matched']} | {r['dl']:.1e} | {r['dfd']:.2f} | "
              f"{r['median']:.3f} / {r['p95']:.3f} | {100 * r['within1']:.1f} % | "
              f"{r['box_db']:.3f} / {r['map_db']:.3f} |")
    if args.streets:
        st = [r for _, r in rows[len(SHIPPED):]]

        def med(k):
            return float(np.nanmedian([r[k] for r in st]))

        matched = sum(r["matched"] for r in st) / max(1, sum(r["rt"] for r in st))
        print(f"| {args.streets} drawn streets (medians) | {med('rt'):.0f} / {med('an'):.0f} / matched "
              f"{100 * matched:.1f} % of all | {max(r['dl'] for r in st):.1e} (max) | "
              f"{max(r['dfd'] for r in st):.2f} (max) | {med('median'):.3f} / {med('p95'):.3f} | "
              f"{100 * med('within1'):.1f} % | {med('box_db'):.3f} / {med('map_db'):.3f} |")
        box = np.asarray([r["box_db"] for r in st] + [r["box_db"] for _, r in rows[:len(SHIPPED)]])
        box = box[np.isfinite(box)]
        print(f"\nmap error over the targets' boxes, every scene: median {np.median(box):.3f}, 95th percentile "
              f"{np.percentile(box, 95):.3f}, max {box.max():.3f} dB (resolution.IMAGE_METHOD_ERROR_DB)")
    print(f"\naccuracy over {len(scenes)} scenes in {time.perf_counter() - t0:.0f} s")
    if args.cost_sequences:
        c = cost(args.cost_sequences, args.frames)
        print("\n| level | free space, ms per frame | street (image method), ms per frame | ratio |\n|---|---|---|---|")
        for level, v in c.items():
            print(f"| {level} | {1e3 * v['free space']:.0f} | {1e3 * v['street']:.0f} | "
                  f"{v['street'] / v['free space']:.2f} |")
    if args.census:
        k = census(args.census)
        print(f"\npath census, {args.census} streets: moving paths a frame {k['street']:.0f} against free space's "
              f"{k['free']:.0f} (median ratio {k['ratio']:.2f}); below one cell's thermal noise by 20 / 30 / 40 dB: "
              + " / ".join(f"{100 * v:.0f} %" for v in k["below"].values()))


if __name__ == "__main__":
    main()
