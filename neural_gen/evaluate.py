"""The cross-check of the Generator-Predictor against the simulator (``neural-gen evaluate``).

On held-out simulated sequences, the networks get each sequence's boxes (and, for
the ``class`` and ``centre`` conditionings, the objects' directions): frame t's for the ``paper``
architecture (its predictor makes the next frames from frame t alone), every frame's
for ``sequence`` (what `neural_gen.sample` gives it: the boxes of every frame are
known when sampling); their five clean frames are compared with the simulator's true
clean frames t .. t+4:

* PSNR and SSIM per horizon, on maps normalised to [0, 1] by the checkpoint's
  dynamic range (stated in the report): PSNR = 10 log10(1 / MSE); SSIM as
  scikit-image computes it (``data_range=1``, 7 x 7 windows);
* box energy: the fraction of the generated frame's above-floor power
  (10^(x/10) - 10^(floor/10), summed) inside the requested boxes dilated by 2 bins
  (the issue asks for >= 0.9); the simulator's own fraction beside it;
* per class and horizon, each object's Doppler and range extent (rows and columns of
  its dilated box of that frame holding a bin within 20 dB of the box's peak),
  generated over simulated: the median ratio (asked: 1 +- 0.2 at every horizon);
* per class and horizon, each object's peak level (the strongest bin of its dilated
  box, within the dynamic range), generated minus simulated in dB: the median, which
  says whether an object of the right extent is drawn as bright as the simulator's
  (asked: within 3 dB);
* per class and horizon, where along Doppler each object's strongest bin lies in its box
  (`neural_gen.metrics.peak_position`, a fraction of the box's rows), generated minus
  simulated, absolute: the median (a rider's body moves at the mean of its wheels'
  speeds, so the simulator draws it mid-box);
* range drift over the five frames: the slope (bins per frame) of each object's
  power-weighted range centroid in its own (dilated) box of each frame (since 0.8;
  before, in frame t's box widened by 4 bins, which clipped the faster objects),
  generated against simulated (medians over the objects both draw, per class and
  direction, as the other targets are per class: asked within 0.15 bins a frame in each,
  with a bootstrap interval over the objects) and against the Doppler velocity's
  v T_frame / dr. Groups that drift apart make a pooled median fall in the gap between
  them, where it moves with the mix and with small changes of either group: the two
  directions drift opposite ways (the simulator's pooled median: -0.52 bins a frame on
  one held-out set, +0.58 on another), and walkers (~0.6 bins a frame) drift a third as
  fast as riders (~2). The pooled figures are said, not judged;
* memorisation (with ``train``): each generated frame's nearest-neighbour RMS
  distance to training frames over that to as many unseen held-out frames
  (`neural_gen.metrics.copying_ratio`; ~1 unless the networks copy their
  training data), beside the same ratio of the simulator's held-out frames.

Metrics are pure functions of arrays (below); `evaluate` runs them and writes
``report.md``, ``metrics.json`` and example PNGs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from fmcw_sim.boxes import Box
from fmcw_sim.dataset import DatasetError, open_dataset

from .checkpoint import CheckpointError, chain_totals, load_config
from .conditioning import box_directions
from .metrics import (DILATE_BINS, box_energy_by_frame, box_peak_db, copying_banks, copying_distances,
                      drift_bins_per_frame, extents, peak_position, psnr_db, range_centroid, ssim)
from .sample import clean_frames, load_system

class EvaluateError(ValueError):
    """Bad input to ``neural-gen evaluate``."""


# --------------------------------------------------------------- the cross-check
def generate_for(checkpoint: str | Path, boxes_per_seq, dirs_per_seq, *, batch: int = 64, device: str = "auto"):
    """Clean dB maps (n, frames, D, R) from the networks for the given first-frame boxes,
    with the checkpoint's config and dynamic range.

    Parameters
    ----------
    checkpoint : str or Path
        A checkpoint folder.
    boxes_per_seq : sequence
        Per sequence, frame t's box rows (k, 8) or a list of every frame's
        (`neural_gen.sample.clean_frames`).
    dirs_per_seq : sequence
        +1 (away) or -1 (approaching) per box, as ``boxes_per_seq``.
    batch : int
        Sequences per forward pass.
    device : str
        ``"auto"``, ``"cpu"`` or a CUDA device.

    Returns
    -------
    maps : ndarray of float32, shape (n, frames_out, D, R)
        Clean frames in dB of the checkpoint's power unit.
    config : dict
        The checkpoint's config.
    dynamic_range : fmcw_sim.db.DynamicRange
        The checkpoint's dynamic range.
    """
    system = load_system(checkpoint, device)
    out = [clean_frames(system, boxes_per_seq[i:i + batch], dirs_per_seq[i:i + batch])
           for i in range(0, len(boxes_per_seq), batch)]
    return np.concatenate(out), system.config, system.dynamic_range


def evaluate(checkpoints, heldout: str | Path, out_dir: str | Path, *, train: str | Path | None = None,
             max_sequences: int = 200, device: str = "auto", log=print) -> dict:
    """Run the cross-check of every checkpoint on ``heldout``; write the report.

    Parameters
    ----------
    checkpoints : sequence of str or Path
        Checkpoint folders, compared side by side.
    heldout : str or Path
        A simulated dataset with clean maps and boxes, never trained on, of the
        checkpoints' map size and at least ``frames_out`` frames per sequence.
    out_dir : str or Path
        A new or empty folder for ``report.md``, ``metrics.json`` and the PNGs.
    train : str or Path, optional
        The training dataset, for the memorisation check (the copying ratio).
    max_sequences : int
        Held-out sequences used at most (those with boxes in their first frame).
    device : str
        ``"auto"``, ``"cpu"`` or a CUDA device.
    log : callable
        Called with a line per checkpoint.

    Returns
    -------
    dict
        What ``metrics.json`` holds, by checkpoint: PSNR and SSIM per horizon, box
        energies, extent and peak ratios per class, drift, copying ratios.

    Raises
    ------
    FileExistsError
        ``out_dir`` exists and is not empty.
    EvaluateError
        A held-out or training dataset that cannot be read, has no clean maps or no
        boxes, or does not fit a checkpoint (map size, frames).
    """
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"out_dir: {out} exists and is not empty")
    ds, seqs = _heldout_sequences(heldout, max_sequences)
    boxes = [ds.frame_boxes(s, 0) for s in seqs]
    frame_boxes = [[ds.frame_boxes(s, f) for f in range(ds.n_frames)] for s in seqs]
    frame_dirs = [[box_directions(b, ds.frame_targets(s, f)) for f, b in enumerate(fb)]
                  for s, fb in zip(seqs, frame_boxes)]
    banks = None if train is None else _memorisation_banks(_training_set(train), ds, log)
    results = {}
    for ck in checkpoints:
        try:
            frames = int(load_config(ck)["frames_out"])
        except CheckpointError as exc:
            raise EvaluateError(f"checkpoint: {exc}") from None
        if ds.n_frames < frames:
            raise EvaluateError(f"heldout: sequences of {ds.n_frames} frames; the checkpoint makes {frames}")
        gen, config, dr = generate_for(ck, frame_boxes, frame_dirs, device=device)
        sim = _simulated_frames(ds, seqs, ck, config, frames=gen.shape[1])
        r = _checkpoint_metrics(ds, seqs, boxes, gen, sim, config, dr, banks)
        results[str(ck)] = r
        _figure(out, Path(ck), boxes, gen, sim, config, dr)
        log(f"{ck}: PSNR t {r['psnr_db'][0]:.2f} dB, box energy {r['box_energy_generated']:.3f}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(results, indent=1) + "\n")
    (out / "report.md").write_text(_report(results, Path(heldout).name))
    return results


def _heldout_sequences(heldout: str | Path, max_sequences: int):
    """The held-out dataset and its first ``max_sequences`` sequences with boxes in their first frame."""
    try:
        ds = open_dataset(heldout)
    except DatasetError as exc:
        raise EvaluateError(f"heldout: {exc}") from None
    if ds.rd_clean_db is None:
        raise EvaluateError(f"heldout: {Path(heldout).name} holds no clean maps to compare with")
    seqs = [s for s in range(min(ds.n_sequences, max_sequences)) if len(ds.frame_boxes(s, 0))]
    if not seqs:
        raise EvaluateError(f"heldout: {Path(heldout).name} has no sequence with boxes in its first frame")
    return ds, seqs


def _training_set(train: str | Path):
    """The training dataset of the memorisation check (it must hold clean maps)."""
    tr = open_dataset(train)
    if tr.rd_clean_db is None:
        raise EvaluateError(f"train: {Path(train).name} holds no clean maps")
    return tr


def _simulated_frames(ds, seqs: list[int], ck, config: dict, *, frames: int) -> np.ndarray:
    """The simulator's clean frames (n, frames, D, R) of ``seqs``, once the checkpoint's maps fit them."""
    if tuple(config["map_shape"]) != ds.map_shape:
        raise EvaluateError(f"{ck}: maps {config['map_shape']}, the held-out data's {list(ds.map_shape)}")
    if ds.n_frames < frames:
        raise EvaluateError(f"heldout: sequences of {ds.n_frames} frames; the predictor makes {frames}")
    return np.stack([np.asarray(ds.rd_clean_db[s, :frames]) for s in seqs])


def _checkpoint_metrics(ds, seqs, boxes, gen, sim, config: dict, dr, banks) -> dict:
    """Every metric of one checkpoint's frames ``gen`` against the simulator's ``sim`` (metrics.json's entry)."""
    gu, su = dr.to_unit(gen), dr.to_unit(sim)
    r = {"dynamic_range": dr.to_dict(), "n_sequences": len(seqs), "recipe": config["recipe"],
         "architecture": config.get("architecture", "paper"),
         "width": config["width"], "conditioning": config["conditioning"], "iteration": config["iteration"],
         # a fine-tuned checkpoint records its whole history beside this run's
         **dict(zip(("iterations_total", "train_seconds_total"), chain_totals(config)))}
    frames = gen.shape[1]
    r["psnr_db"] = [float(np.mean([psnr_db(gu[i, h], su[i, h]) for i in range(len(seqs))])) for h in range(frames)]
    r["ssim"] = [float(np.mean([ssim(gu[i, h], su[i, h]) for i in range(len(seqs))])) for h in range(frames)]
    r.update(_box_energies(ds, seqs, gen, sim, dr))
    per_class, drifts = _objects(ds, seqs, boxes, gen, sim, dr)

    def summary(v):
        return {"doppler": float(np.median(v["doppler"])), "range": float(np.median(v["range"])),
                "peak_db_difference": float(np.median(v["peak"])),
                # how far each median could move with other objects of the same kind
                "intervals": {"doppler": _median_interval(v["doppler"]), "range": _median_interval(v["range"]),
                              "peak_db_difference": _median_interval(v["peak"])},
                "peak_position_difference": float(np.median(np.abs(np.subtract(v["where_generated"],
                                                                               v["where_simulated"])))),
                "peak_position_generated": float(np.median(v["where_generated"])),
                "peak_position_simulated": float(np.median(v["where_simulated"])), "n": len(v["doppler"])}

    # frame t's (the 0.7 report's), and every horizon's against that frame's boxes
    r["extent_ratio"] = {k: summary(v[0]) for k, v in per_class.items() if v[0]["doppler"]}
    r["extent_ratio_by_horizon"] = {k: [summary(h) if h["doppler"] else None for h in v]
                                    for k, v in per_class.items()}
    r["drift_bins_per_frame"] = _drift_summary(drifts, ds.classes)
    if banks is not None:
        r["memorisation"] = _memorisation(banks, seqs, gu, su, dr)
    return r


def _box_energies(ds, seqs, gen, sim, dr) -> dict:
    """Box energy per horizon of the generated and the simulated frames, and frame t's."""
    r = {}
    # every horizon against the simulator's boxes of that frame (the objects move):
    # power the predictor spreads outside them shows here, not in frame t
    for name, maps in (("generated", gen), ("simulated", sim)):
        per = box_energy_by_frame(maps, lambda i, h: ds.frame_boxes(seqs[i], h), dr.floor_db)
        by_h = [float(np.median(v)) if v else None for v in per]
        r[f"box_energy_{name}_by_horizon"] = by_h
        r[f"box_energy_{name}"] = float("nan") if by_h[0] is None else by_h[0]  # frame t: the issue's check
    return r


def _objects(ds, seqs, boxes, gen, sim, dr) -> tuple[dict, list]:
    """Per class and horizon, each object's extent ratios and peak difference (against
    that frame's boxes); per object, its range drifts."""
    frames = gen.shape[1]
    per_class: dict[str, list[dict[str, list[float]]]] = {}
    drifts = []
    for i, b in enumerate(boxes):
        for h in range(frames):
            for row in ds.frame_boxes(seqs[i], h):
                name = ds.classes[int(row[Box.CLASS_ID])]
                eg, es = extents(gen[i, h], row), extents(sim[i, h], row)
                c = per_class.setdefault(name, [{"doppler": [], "range": [], "peak": [], "where_generated": [],
                                                 "where_simulated": []} for _ in range(frames)])[h]
                if es[0] and es[1]:
                    c["doppler"].append(eg[0] / es[0])
                    c["range"].append(eg[1] / es[1])
                    c["where_generated"].append(peak_position(gen[i, h], row))
                    c["where_simulated"].append(peak_position(sim[i, h], row))
                    c["peak"].append(box_peak_db(gen[i, h], row, dr.floor_db, dr.ceiling_db)
                                     - box_peak_db(sim[i, h], row, dr.floor_db, dr.ceiling_db))
        # each object's direction from its truth (a wrapped box's second piece lies at the
        # other edge of the Doppler axis, so its centre's velocity has the wrong sign)
        for row, away in zip(b, box_directions(b, ds.frame_targets(seqs[i], 0))):
            # the object's centroid in its own box of each frame (it moves; a fixed window
            # clipped the faster ones), the same boxes for both
            where = [_object_box(ds.frame_boxes(seqs[i], h), row[Box.TARGET]) for h in range(frames)]
            dg = drift_bins_per_frame([np.nan if w is None else range_centroid(gen[i, h], w, dr.floor_db, reach=0)
                                       for h, w in enumerate(where)])
            dsim = drift_bins_per_frame([np.nan if w is None else range_centroid(sim[i, h], w, dr.floor_db, reach=0)
                                         for h, w in enumerate(where)])
            v = float(ds.velocity_mps[(int(row[Box.DOPPLER_LO]) + int(row[Box.DOPPLER_HI])) // 2])
            radar = ds.attrs.radar
            drifts.append((dg, dsim, v * radar.frame_period_s / radar.range_resolution_m, float(away),
                           float(row[Box.CLASS_ID])))
    return per_class, drifts


def _object_box(boxes: np.ndarray, target: int) -> np.ndarray | None:
    """The box of one object in a frame: its rows' union (an object whose Doppler extent
    wraps has two), or None where the frame has none."""
    rows = np.asarray(boxes).reshape(-1, 8)
    rows = rows[rows[:, Box.TARGET] == target]
    if not len(rows):
        return None
    out = rows[0].copy()
    for c in (Box.DOPPLER_LO, Box.RANGE_LO):
        out[c] = rows[:, c].min()
    for c in (Box.DOPPLER_HI, Box.RANGE_HI):
        out[c] = rows[:, c].max()
    return out


def _drift_summary(drifts: list, classes: tuple[str, ...] = ()) -> dict:
    """The objects' range drifts as medians: over all objects, per direction and per class
    and direction, each group's difference of medians with a bootstrap 95 % interval.

    Parameters
    ----------
    drifts : list of tuple
        Per object: (generated, simulated, expected from Doppler, direction, class id), the
        drifts in bins a frame, direction +1 receding and -1 approaching; a class id is an
        index into ``classes`` (rows without one: no per-class figures).
    classes : tuple of str
        The dataset's class names.
    """
    d = np.array([tuple(x) + (np.nan,) * (5 - len(x)) for x in drifts], np.float64).reshape(-1, 5)
    # each source's median over the objects whose centroid it has (a faint generated
    # object must not change the simulator's figure); the differences over both
    fin_g, fin_s = np.isfinite(d[:, 0]), np.isfinite(d[:, 1])
    ok = fin_g & fin_s & np.isfinite(d[:, 2])
    directions = (("receding", 1.0), ("approaching", -1.0))
    by_direction = {name: _drift_group(d[ok & (d[:, 3] == sign)]) for name, sign in directions}
    by_class = {}
    for k, name in enumerate(classes):
        groups = {dn: _drift_group(d[ok & (d[:, 4] == k) & (d[:, 3] == sign)]) for dn, sign in directions}
        if any(g["objects"] for g in groups.values()):
            by_class[name] = groups
    return {"generated_median": float(np.median(d[fin_g, 0])) if fin_g.any() else None,
            "simulated_median": float(np.median(d[fin_s, 1])) if fin_s.any() else None,
            # over the objects both have: what the target compares
            "generated_median_both": float(np.median(d[ok, 0])) if ok.any() else None,
            "simulated_median_both": float(np.median(d[ok, 1])) if ok.any() else None,
            "median_abs_difference": float(np.median(np.abs(d[ok, 0] - d[ok, 1]))) if ok.any() else None,
            "expected_from_doppler_median_abs": float(np.median(np.abs(d[fin_s, 2]))) if fin_s.any() else None,
            "objects": {"generated": int(fin_g.sum()), "simulated": int(fin_s.sum()), "both": int(ok.sum())},
            "by_direction": by_direction, "by_class_direction": by_class}


BOOTSTRAP = 1000
"""Resamples of a group's objects for the 95 % interval of a median (extents, peaks) or of a
difference of medians (drift)."""


def _resamples(n: int) -> np.ndarray:
    """`BOOTSTRAP` resamples (with replacement) of n objects' indices; the same for the same n,
    so that a rerun on the same objects reports the same intervals."""
    return np.random.default_rng(n).integers(0, n, size=(BOOTSTRAP, n))


def _median_interval(x) -> list[float] | None:
    """The 95 % bootstrap interval of the median of ``x`` (over resamples of its objects)."""
    x = np.asarray(x, np.float64)
    if not len(x):
        return None
    return [float(v) for v in np.percentile(np.median(x[_resamples(len(x))], axis=1), [2.5, 97.5])]


def _drift_group(x: np.ndarray) -> dict:
    """One group's medians (generated, simulated) over its objects (rows of `_drift_summary`'s
    array), and the 95 % interval of their difference over resamples of the objects (paired:
    an object's two drifts go together)."""
    if not len(x):
        return {"generated_median": None, "simulated_median": None, "objects": 0, "difference_interval": None}
    idx = _resamples(len(x))
    diff = np.median(x[idx, 0], axis=1) - np.median(x[idx, 1], axis=1)
    return {"generated_median": float(np.median(x[:, 0])), "simulated_median": float(np.median(x[:, 1])),
            "objects": int(len(x)), "difference_interval": [float(v) for v in np.percentile(diff, [2.5, 97.5])]}


def _memorisation(banks, seqs, gu, su, dr) -> dict:
    """The copying ratios of the generated and the simulated frames t against the training banks."""
    train_sets, held, held_group = banks
    tu = [dr.to_unit(b) for b in train_sets]
    hu = dr.to_unit(held)
    group = np.asarray(seqs)
    m = {}
    for key, maps in (("generated", gu[:, 0]), ("simulated", su[:, 0])):
        dt, dh = copying_distances(maps, group, tu, hu, held_group)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = dt / dh[:, None]
        m[key] = {"nn_rms_train": float(np.median(dt)),
                  "ratio_median": float(np.median(ratio)),
                  "ratio_below_0.5": float(np.mean(ratio < 0.5))}
    m["bank_frames"] = int(len(train_sets[0]))
    m["train_draws"] = len(train_sets)
    return m


MEMORISATION_DRAWS = 8
"""Training-bank draws averaged by the memorisation check."""
MEMORISATION_SEED = 0
"""The seed of those draws."""


def _memorisation_banks(tr, ds, log):
    """(training subsets, held-out bank, its sequence per frame) for :func:`copying_ratio`
    (:func:`neural_gen.metrics.copying_banks` over every held-out sequence); None (logged)
    when the training set is too small or there is one held-out sequence."""
    frames = min(tr.n_frames, ds.n_frames)
    if ds.n_sequences < 2 or tr.n_sequences < ds.n_sequences - 1:
        log(f"memorisation check skipped: it needs >= 2 held-out sequences and at least as many training "
            f"sequences as held-out ones less one ({tr.n_sequences} training, {ds.n_sequences} held-out)")
        return None
    held = np.stack([np.asarray(ds.rd_clean_db[s, :frames]) for s in range(ds.n_sequences)])
    return copying_banks(held, tr.n_sequences,
                         lambda pick: np.stack([np.asarray(tr.rd_clean_db[int(s), :frames]) for s in pick]),
                         draws=MEMORISATION_DRAWS, rng=np.random.default_rng(MEMORISATION_SEED))


def _figure(out: Path, ck: Path, boxes, gen, sim, config, dr) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    n = min(3, len(gen))
    frames = gen.shape[1]
    fig, axes = plt.subplots(2 * n, frames, figsize=(1.8 * frames, 3.6 * n), squeeze=False)
    for i in range(n):
        for h in range(frames):
            for k, (arr, label) in enumerate(((gen, "neural"), (sim, "simulated"))):
                ax = axes[2 * i + k, h]
                ax.imshow(dr.to_unit(arr[i, h]), origin="lower", cmap="viridis", vmin=0, vmax=1)
                if h == 0:
                    for b in boxes[i]:
                        ax.add_patch(plt.Rectangle((b[Box.RANGE_LO] - 0.5, b[Box.DOPPLER_LO] - 0.5),
                                                   b[Box.RANGE_HI] - b[Box.RANGE_LO] + 1,
                                                   b[Box.DOPPLER_HI] - b[Box.DOPPLER_LO] + 1, fill=False,
                                                   ec="w", lw=0.6))
                ax.set_axis_off()
                ax.set_title(f"{label} t+{h}", fontsize=6)
    fig.suptitle(f"{ck.parent.name}/{ck.name}: {config['recipe']}, width {config['width']:g}, dynamic range "
                 f"[{dr.floor_db:g}, {dr.ceiling_db:g}] dB", fontsize=7)
    fig.tight_layout()
    name = f"examples_{ck.parent.name}_{ck.name}.png".replace("/", "_")
    fig.savefig(out / name, dpi=80)
    plt.close(fig)


TARGETS = {"box_energy": 0.9, "extent": 0.2, "peak_db": 3.0, "drift_bins_per_frame": 0.15, "copying_ratio": 0.95}
"""What a checkpoint is asked to meet on held-out simulated sequences (`targets`): box energy at
every horizon at least, extent ratios within 1 +- this, peak level within +- this many dB
(per class, every horizon), each object's range drift within this many bins a frame of the
simulator's (median over the objects of each class and direction, receding and approaching),
copying ratio at least."""


def targets(r: dict) -> dict:
    """The checks of `TARGETS` on one checkpoint's metrics, each at its worst horizon / class.

    Parameters
    ----------
    r : dict
        One checkpoint's entry of `evaluate`'s results.

    Returns
    -------
    dict
        Per target: ``value`` (the worst one), ``asked`` and ``met`` (bool; None when it
        could not be measured: no copying check without ``train``).
    """
    out = {}
    be = [x for x in r.get("box_energy_generated_by_horizon", [r["box_energy_generated"]]) if x is not None]
    out["box_energy"] = {"value": min(be), "asked": f">= {TARGETS['box_energy']}",
                         "met": min(be) >= TARGETS["box_energy"]}
    by_h = r.get("extent_ratio_by_horizon") or {k: [v] for k, v in r["extent_ratio"].items()}
    cells = [(k, h, v) for k, hs in by_h.items() for h, v in enumerate(hs) if v is not None]
    if cells:
        ext_cells = [(abs(v[a] - 1), k, h, a, v) for k, h, v in cells for a in ("doppler", "range")]
        ext, k, h, a, v = max(ext_cells, key=lambda c: c[0])
        out["extent"] = {"value": ext, "asked": f"within 1 +- {TARGETS['extent']}",
                         "met": ext <= TARGETS["extent"], "where": f"{k} {a}, t+{h}", "median": v[a],
                         "interval": v.get("intervals", {}).get(a)}
        peak, k, h, v = max(((abs(v["peak_db_difference"]), k, h, v) for k, h, v in cells), key=lambda c: c[0])
        out["peak_db"] = {"value": peak, "asked": f"within +- {TARGETS['peak_db']} dB",
                          "met": peak <= TARGETS["peak_db"], "where": f"{k}, t+{h}",
                          "median": v["peak_db_difference"], "interval": v.get("intervals", {}).get(
                              "peak_db_difference")}
    dd = r["drift_bins_per_frame"]
    pooled = [("all", {"generated_median": dd.get("generated_median_both"),
                       "simulated_median": dd.get("simulated_median_both")})]
    by_dir = list(dd.get("by_direction", {}).items())
    by_cd = [(f"{c} {dn}", v) for c, g in dd.get("by_class_direction", {}).items() for dn, v in g.items()]
    # per class and direction; a metrics.json of before those figures: per direction, or pooled
    d, where, v = _worst_drift(by_cd or by_dir or pooled)
    out["drift_bins_per_frame"] = {"value": d, "asked": f"<= {TARGETS['drift_bins_per_frame']}",
                                   "met": None if d is None else d <= TARGETS["drift_bins_per_frame"],
                                   "where": where, "interval": None if v is None else v.get("difference_interval"),
                                   "median": None if v is None else v["generated_median"] - v["simulated_median"]}
    # the classes pooled: walkers (~0.6 bins a frame) and riders (~2) apart, the median of
    # the mixture falls between them and moves with a small change of either: said
    out["drift_by_direction"] = {"value": _worst_drift(by_dir)[0], "asked": "(said)", "met": None}
    g, sm = dd.get("generated_median_both"), dd.get("simulated_median_both")
    out["drift_pooled"] = {"value": None if g is None or sm is None else abs(g - sm), "asked": "(said)",
                           "met": None}
    # the stricter reading, object by object (a centroid's slope over five frames is noisy): said, not checked
    out["drift_per_object"] = {"value": dd.get("median_abs_difference"), "asked": "(said)", "met": None}
    c = r.get("memorisation", {}).get("generated", {}).get("ratio_median")
    out["copying_ratio"] = {"value": c, "asked": f">= {TARGETS['copying_ratio']}",
                            "met": None if c is None else c >= TARGETS["copying_ratio"]}
    return out


def _worst_drift(groups: list[tuple[str, dict]]) -> tuple[float | None, str | None, dict | None]:
    """The largest |generated - simulated| of the named groups' drift medians, the group's
    name and figures (Nones without any)."""
    diffs = [(abs(v["generated_median"] - v["simulated_median"]), name, v) for name, v in groups
             if v.get("objects", 1) and v["generated_median"] is not None and v["simulated_median"] is not None]
    return max(diffs, key=lambda x: x[0]) if diffs else (None, None, None)


def _fmt(x, spec: str) -> str:
    return "" if x is None else format(x, spec)


def side_by_side(results: dict) -> list[str]:
    """One row per checkpoint: the cross-check's headline numbers (Markdown lines).

    Parameters
    ----------
    results : dict
        What `evaluate` returns (or ``metrics.json`` holds).

    Returns
    -------
    list of str
        A Markdown table: header, rule and one row per checkpoint.
    """
    classes = sorted({k for r in results.values() for k in r["extent_ratio"]})
    head = ["checkpoint", "recipe", "width", "iterations", "training (min)", "PSNR t+0 / t+4 (dB)",
            "SSIM t+0 / t+4", "box energy t+0 / t+4"]
    head += [f"{c} Doppler / range extent, peak (dB)" for c in classes]
    head += ["drift generated / simulated (bins / frame)", "copying ratio"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ck, r in results.items():
        d = r["drift_bins_per_frame"]
        row = [Path(ck).parent.name if Path(ck).name == "checkpoint" else Path(ck).name, r["recipe"],
               f"{r['width']:g}", str(r["iterations_total"]), f"{r['train_seconds_total'] / 60:.1f}",
               f"{r['psnr_db'][0]:.2f} / {r['psnr_db'][-1]:.2f}", f"{r['ssim'][0]:.3f} / {r['ssim'][-1]:.3f}",
               f"{r['box_energy_generated']:.3f} / {_fmt(r.get('box_energy_generated_by_horizon', [None])[-1], '.3f')}"]
        for c in classes:
            e = r["extent_ratio"].get(c)
            row.append("" if e is None else f"{e['doppler']:.2f} / {e['range']:.2f}, {e['peak_db_difference']:+.1f} "
                       f"({e['n']})")
        row.append(f"{_fmt(d['generated_median'], '.2f')} / {_fmt(d['simulated_median'], '.2f')}")
        row.append(_fmt(r.get("memorisation", {}).get("generated", {}).get("ratio_median"), ".3f"))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _report(results: dict, heldout: str) -> str:
    lines = [f"# Generator-Predictor against the simulator ({heldout})", ""]
    lines += ["Side by side (extent: generated over simulated, median per object, asked within 1 +- 0.2; "
              "box energy asked >= 0.9; copying ratio ~1 when nothing is copied; iterations and training "
              "time include a fine-tuned checkpoint's earlier runs):", ""]
    lines += side_by_side(results) + [""]
    names = {"box_energy": "box energy, lowest horizon", "extent": "extent ratio, farthest from 1 (any class, "
             "horizon, axis)", "peak_db": "peak level, largest difference (dB, either sign)",
             "drift_bins_per_frame": "range drift, generated median - simulated median over the objects both draw, "
                                     "the worst class and direction (bins / frame, either sign)",
             "drift_by_direction": "range drift, the same with the classes pooled, the worse direction "
                                   "(bins / frame, either sign)",
             "drift_pooled": "range drift, the same over both directions and classes pooled (bins / frame, "
                             "either sign)",
             "drift_per_object": "range drift, median over objects of the difference (bins / frame, either sign)",
             "copying_ratio": "copying ratio"}
    checks = {ck: targets(r) for ck, r in results.items()}
    lines += ["Targets, each at its worst horizon and class (that cell named, its median with a 95 % interval "
              f"over {BOOTSTRAP} resamples of its objects):", "",
              "| target | asked | " + " | ".join(Path(ck).parent.name if Path(ck).name == "checkpoint"
                                               else Path(ck).name for ck in results) + " |",
              "|---|---|" + "---|" * len(results)]
    for key, label in names.items():
        cells = []
        for ck in results:
            t = checks[ck][key] if key in checks[ck] else None
            verdict = "" if t is None or t["met"] is None else f" ({'met' if t['met'] else 'not met'})"
            cell = "" if t is None or t["value"] is None else f"{t['value']:.3f}{verdict}"
            if cell and t.get("where"):  # the worst cell, and how far its median could move
                ci = t.get("interval")
                f = ".3f" if key == "extent" else "+.3f"  # a ratio; the others differences
                cell += f"; {t['where']}: {t['median']:{f}}" + ("" if ci is None else f" [{ci[0]:{f}}, {ci[1]:{f}}]")
            cells.append(cell)
        asked = next((checks[ck][key]["asked"] for ck in results if key in checks[ck]), "")
        lines.append(f"| {label} | {asked} | " + " | ".join(cells) + " |")
    lines.append("")
    for ck, r in results.items():
        dr = r["dynamic_range"]
        lines += [f"## {ck}", "",
                  f"recipe {r['recipe']}, width {r['width']:g}, conditioning {r['conditioning']}, iteration "
                  f"{r['iteration']}; {r['n_sequences']} held-out sequences; maps normalised over "
                  f"[{dr['floor_db']:g}, {dr['ceiling_db']:g}] dB ({dr['ceiling_db'] - dr['floor_db']:g} dB).", "",
                  "| horizon | " + " | ".join(f"t+{h}" for h in range(len(r["psnr_db"]))) + " |",
                  "|---|" + "---|" * len(r["psnr_db"]),
                  "| PSNR (dB) | " + " | ".join(f"{x:.2f}" for x in r["psnr_db"]) + " |",
                  "| SSIM | " + " | ".join(f"{x:.3f}" for x in r["ssim"]) + " |",
                  "| box energy, generated | "
                  + " | ".join(_fmt(x, ".3f") for x in r["box_energy_generated_by_horizon"]) + " |",
                  "| box energy, simulated | "
                  + " | ".join(_fmt(x, ".3f") for x in r["box_energy_simulated_by_horizon"]) + " |", "",
                  f"Box energy (above-floor power inside the boxes dilated by {DILATE_BINS} bins, median; each "
                  f"frame against the simulator's boxes of that frame): generated frame t "
                  f"{r['box_energy_generated']:.3f}, simulated {r['box_energy_simulated']:.3f} (asked: >= 0.9).", "",
                  "| class | objects | Doppler extent ratio | range extent ratio | peak level, generated - simulated "
                  "(dB) | peak's Doppler place, generated - simulated (box heights, absolute) |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {k} | {v['n']} | {v['doppler']:.2f} | {v['range']:.2f} | {v['peak_db_difference']:+.1f} | "
                  f"{v['peak_position_difference']:.2f} |" for k, v in r["extent_ratio"].items()]
        if r.get("extent_ratio_by_horizon"):
            lines += ["", "Per horizon (each frame's objects against the simulator's boxes of that frame): Doppler / "
                          "range extent ratio, peak difference (dB):", "",
                      "| class | " + " | ".join(f"t+{h}" for h in range(len(r["psnr_db"]))) + " |",
                      "|---|" + "---|" * len(r["psnr_db"])]
            for k, hs in r["extent_ratio_by_horizon"].items():
                lines.append(f"| {k} | " + " | ".join(
                    "" if v is None else f"{v['doppler']:.2f} / {v['range']:.2f}, {v['peak_db_difference']:+.1f}"
                    for v in hs) + " |")
            if any(v and v.get("intervals") for hs in r["extent_ratio_by_horizon"].values() for v in hs):
                lines += ["", f"Peak level, generated - simulated (dB), median per horizon with its 95 % interval "
                              f"over {BOOTSTRAP} resamples of the objects (a few dozen objects leave it several "
                              "dB wide):", "",
                          "| class | " + " | ".join(f"t+{h}" for h in range(len(r["psnr_db"]))) + " |",
                          "|---|" + "---|" * len(r["psnr_db"])]
                for k, hs in r["extent_ratio_by_horizon"].items():
                    lines.append(f"| {k} | " + " | ".join(
                        "" if v is None or not v.get("intervals") else
                        f"{v['peak_db_difference']:+.1f} [{v['intervals']['peak_db_difference'][0]:+.1f}, "
                        f"{v['intervals']['peak_db_difference'][1]:+.1f}]" for v in hs) + " |")
        d = r["drift_bins_per_frame"]
        if d["generated_median"] is not None:
            lines += ["", f"Range drift (bins per frame, medians): generated {d['generated_median']:.3f}, simulated "
                          f"{d['simulated_median']:.3f}, |generated - simulated| {d['median_abs_difference']:.3f}; "
                          f"|v T / dr| from the boxes' Doppler {d['expected_from_doppler_median_abs']:.3f}."]
            groups = [("all", dn, v) for dn, v in d.get("by_direction", {}).items()]
            groups += [(c, dn, v) for c, g in d.get("by_class_direction", {}).items() for dn, v in g.items()]
            if groups:
                lines += ["", "| class | direction | objects | generated median | simulated median | "
                              "difference [95 % interval over resampled objects] |", "|---|---|---|---|---|---|"]
                for c, dn, v in groups:
                    if not v["objects"]:
                        continue
                    ci = v.get("difference_interval")
                    lines.append(f"| {c} | {dn} | {v['objects']} | {v['generated_median']:+.3f} | "
                                 f"{v['simulated_median']:+.3f} | "
                                 f"{v['generated_median'] - v['simulated_median']:+.3f}"
                                 + ("" if ci is None else f" [{ci[0]:+.3f}, {ci[1]:+.3f}]") + " |")
        if "memorisation" in r:
            m = r["memorisation"]
            g, s_ = m["generated"], m["simulated"]
            lines += ["", f"Memorisation: nearest-neighbour RMS distance ([0, 1] units) to {m['bank_frames']} training "
                          f"frames over that to as many held-out frames (whole sequences, the map's own sequence "
                          f"left out; training bank drawn {m['train_draws']} times, ratios over maps and draws): ~1 "
                          "when nothing is copied, near 0 in the draws that hold a copied frame.",
                      "", "| maps | nearest training RMS | ratio (median) | share of ratios < 0.5 |",
                      "|---|---|---|---|",
                      f"| generated | {g['nn_rms_train']:.4f} | {g['ratio_median']:.3f} | {g['ratio_below_0.5']:.2f} |",
                      f"| simulated (held-out t+0) | {s_['nn_rms_train']:.4f} | {s_['ratio_median']:.3f} | "
                      f"{s_['ratio_below_0.5']:.2f} |"]
        lines.append("")
    return "\n".join(lines)

