"""``compare report``: the paper's train-on-synthetic protocol, the realism metrics and the
cost of every source, as Markdown, a self-contained HTML page, PNGs and JSON.

The protocol (the paper's Section IV and Table III):

* the test source (``--test``; by default a held-out high-fidelity simulation playing
  "measured") is split by whole sequences into a training part and a held-out test
  part (``test_fraction``, seeded);
* a detector (`compare.detector`: denoiser + MOG + boxes) is trained on each
  ``--source`` (all its sequences), and on each budget of the test source's training
  part (the first ``budget`` sequences of a seeded shuffle: Table III's "number of
  real radar data in training", counted in groups of sequential frames, as the paper
  does); every one for ``steps`` optimiser steps (the same for every budget, so that
  small budgets are not also under-trained), for each of ``seeds`` seeds;
* each is tested on the held-out part: detection rate, false alarms per frame,
  precision and F1 (matching rule: `compare.metrics.match_frame` at ``iou``),
  and the denoiser's PSNR and SSIM against the clean maps (beside the noisy input's);
* the CFAR baselines (CA and OS) run on the same noisy test maps, with no training.

One `fmcw_sim.db.DynamicRange` serves every number that needs one: ``span_db``
(60 dB) below the peak of the test source's training maps, the ceiling rounded up to
a whole dB. It is stated in the report.

The realism metrics, each bracketed (`compare.metrics.Bracketed`) by its floor
(the two halves of the test part) and its ceiling (noise only: thermal-noise maps of
the same radar rendered by ``fmcw_sim`` for absolute power units; the test maps with
their objects removed for ADC-code units): range and Doppler marginal spectra, the
noise floor's histogram, Frechet distance and KID on the features of
`compare.features`; plus box energy, the pedestrian micro-Doppler envelope and
memorisation (the data-copying ratio: each source's nearest-neighbour RMS distance
to the test source's training maps over that to as many of its held-out maps; ~1
unless a source copies the training part, the held-out maps' own ratio beside it).
"""

from __future__ import annotations

import base64
import html
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from fmcw_sim.boxes import Box, Truth
from fmcw_sim.db import DynamicRange

from . import metrics as M
from .sources import ReportError, Source, check_compatible, load_source, source_identity, split_sequences

DEFAULT_BUDGETS = (10, 20, 40, 80, 100, 200, 400, 1000)
"""Training budgets of the test source (sequences) when none are given: some of Table III's."""
NEURAL_NOISES = ("scene", "object-free", "simulated")
"""The noise steps of "neural from k" (`ReportSettings.neural_noise`)."""
PAPER = {"synthetic_only_detection_rate": 0.952, "real_4008_detection_rate": 0.965, "denoised_psnr_db": 28.35,
         "noisy_psnr_db": 6.57, "budget_curve": {10: .860, 20: .875, 40: .884, 80: .853, 100: .921, 150: .924,
                                                 200: .916, 250: .913, 300: .915, 400: .946, 500: .950, 800: .945,
                                                 1000: .940, 1300: .951, 1600: .963, 1898: .964, 4008: .965}}
"""The paper's numbers, shown beside ours."""


@dataclass
class ReportSettings:
    """What a `run_report` does, stated in the report.

    Attributes
    ----------
    budgets : tuple of int
        Training sequences of the test source's training part, one detector set each.
    seeds : int
        Seeds per detector.
    iou : float
        The IoU of a hit, in (0, 1].
    match_rule : {"iou-or-centre", "iou"}
        `compare.metrics.match_frame`'s rule.
    close_bins : int
        Morphological closing of the foreground mask before the boxes (bins; 0: none).
    steps : int
        Optimiser steps per detector (the same for every budget).
    batch : int
        Frames per step.
    width : float
        Channel multiplier of the denoiser.
    history : int
        Denoised training frames the MOG background is learnt from.
    min_area : int
        Smallest blob kept (bins).
    span_db : float
        The dynamic range: this many dB below the peak of the test source's training maps.
    test_fraction : float
        Share of the test source held out for testing.
    cfar_pfa : float
        False-alarm probability of the CFAR baselines.
    cfar_notch_bins : int
        Doppler rows each side of zero velocity the CFAR baselines leave out.
    feature_epochs : int
        Epochs of the feature network (Frechet distance, KID).
    max_feature_frames : int
        Frames per source the feature metrics use at most.
    input_normalisation : {"range", "floor"}
        The detector's input: ``range``, the paper's (the noisy maps in [0, 1] of the report's
        fixed dynamic range); ``floor``, each map first shifted in dB so that its median (its
        noise floor) sits at the test source's training maps' median floor
        (`compare.metrics.normalise_floor_db`; its clean twin shifted alike), which makes the
        detector blind to a receiver's floor level, as CFAR is.
    n_boot : int
        Bootstrap resamples of the held-out sequences behind every interval.
    ci_level : float
        Coverage of the intervals, in (0, 1).
    device : str
    quick : bool
        The tiny sizes of ``compare report --quick``.
    neural_budgets : tuple of int
        Budgets k of "neural from k" (`compare.neural_budget`): the generator fine-tuned on
        k sequences of the test source's training part, clean maps hidden; empty: none.
    neural_iterations : int
        Fine-tuning iterations per budget.
    neural_checkpoint : str, optional
        The simulator-pretrained checkpoint (default: the shipped one).
    neural_sequences : int, optional
        Sequences sampled per budget (default: as many as the largest source has).
    neural_denoiser_source : str, optional
        The source whose (noisy, clean) pairs train the targets' denoiser (default
        ``fast-streets``, else the first simulated source with clean maps).
    neural_noise : {"scene", "object-free", "simulated"}
        The noise step of "neural from k": the k sequences' own scene (default: their
        object-free bins into the noisy maps and the same bins of their denoised targets
        into the clean ones, so that the static scene is in both, as in the measured
        pairs), their object-free bins alone (the paper's step; the clean maps the
        generator's objects only) or the simulator's empty maps of the fine-tuned
        checkpoint's radar (as the report's neural set).

    Raises
    ------
    ReportError
        ``budgets``, ``seeds``, ``steps`` or ``iou`` out of range (at construction).
    """

    budgets: tuple[int, ...] = DEFAULT_BUDGETS
    seeds: int = 3
    iou: float = 0.25
    match_rule: str = "iou-or-centre"
    #: morphological closing of the foreground mask before the boxes (bins; 0: none)
    close_bins: int = 3
    steps: int = 300
    batch: int = 16
    width: float = 0.5
    history: int = 200
    min_area: int = 2
    span_db: float = 60.0
    test_fraction: float = 0.2
    cfar_pfa: float = 1e-3
    cfar_notch_bins: int = 1
    feature_epochs: int = 4
    max_feature_frames: int = 1500
    input_normalisation: str = "range"
    n_boot: int = 1000
    ci_level: float = 0.95
    device: str = "cpu"
    quick: bool = False
    neural_budgets: tuple[int, ...] = ()
    neural_iterations: int = 1000
    neural_checkpoint: str | None = None
    neural_sequences: int | None = None
    neural_denoiser_source: str | None = None
    neural_noise: str = "scene"

    def __post_init__(self):
        if not self.budgets or any(isinstance(b, bool) or not isinstance(b, int) or b < 1 for b in self.budgets):
            raise ReportError(f"budgets must be integers >= 1 (sequences of the test source), got {self.budgets}")
        if self.seeds < 1:
            raise ReportError(f"seeds must be >= 1, got {self.seeds}")
        if self.steps < 1:
            raise ReportError(f"steps must be >= 1, got {self.steps}")
        if not 0 < self.iou <= 1:
            raise ReportError(f"iou must be in (0, 1], got {self.iou}")
        if self.input_normalisation not in ("range", "floor"):
            raise ReportError(f"input_normalisation must be 'range' or 'floor', got {self.input_normalisation!r}")
        if self.n_boot < 1:
            raise ReportError(f"n_boot must be >= 1 (bootstrap resamples), got {self.n_boot}")
        if not 0 < self.ci_level < 1:
            raise ReportError(f"ci_level must lie in (0, 1), got {self.ci_level}")
        if not 10.0 <= self.span_db <= 200.0:
            raise ReportError(f"span_db must lie in [10, 200] dB (the window below the peak), got {self.span_db}")
        if any(isinstance(b, bool) or not isinstance(b, int) or b < 1 for b in self.neural_budgets):
            raise ReportError(f"neural_budgets must be integers >= 1 (sequences of the test source), got "
                              f"{self.neural_budgets}")
        if isinstance(self.neural_iterations, bool) or not isinstance(self.neural_iterations, int) \
                or self.neural_iterations < 1:
            raise ReportError(f"neural_iterations must be an integer >= 1, got {self.neural_iterations!r}")
        if self.neural_noise not in NEURAL_NOISES:
            raise ReportError(f"neural_noise must be one of {', '.join(NEURAL_NOISES)}, got {self.neural_noise!r}")
        if self.neural_sequences is not None and (not isinstance(self.neural_sequences, int)
                                                  or self.neural_sequences < 1):
            raise ReportError(f"neural_sequences must be an integer >= 1, got {self.neural_sequences!r}")


TRAINING_SETTINGS = ("steps", "batch", "width", "history", "min_area", "close_bins", "span_db", "test_fraction",
                     "input_normalisation", "device")
"""The settings a detector run's outputs depend on: the key of a kept run (the matching rule, the
intervals and the CFAR settings are applied to its kept detections, so changing them reuses it)."""


@dataclass
class Log:
    """Progress lines with the elapsed time."""

    print_fn: object = print
    t0: float = field(default_factory=time.perf_counter)

    def __call__(self, msg: str) -> None:
        if self.print_fn is not None:
            self.print_fn(f"[{time.perf_counter() - self.t0:7.1f} s] {msg}")


# ------------------------------------------------------------------ detection runs
def _targets_for_denoiser(src: Source) -> tuple[np.ndarray, str]:
    """The denoiser's training target: the clean maps, or (a source without them) the
    noisy maps with everything outside the dilated boxes at the map floor."""
    if src.clean is not None:
        return src.clean, "clean maps"
    out = np.full_like(src.noisy, -300.0)
    for s in range(src.n_sequences):
        for f in range(src.noisy.shape[1]):
            m = M.dilated_mask(src.frame_boxes(s, f), src.map_shape)
            out[s, f][m] = src.noisy[s, f][m]
    return out, "noisy maps inside the dilated boxes (no clean maps)"


def _detector_input(src: Source, st: ReportSettings, floor_level_db: float) -> tuple[np.ndarray, np.ndarray, str]:
    """(noisy maps, the denoiser's targets, what the targets are) as the detector sees them:
    as they are, or (``input_normalisation="floor"``) both shifted by each noisy map's offset
    that puts its median at ``floor_level_db``."""
    target, kind = _targets_for_denoiser(src)
    if st.input_normalisation != "floor":
        return src.noisy, target, kind
    noisy, offsets = M.normalise_floor_db(src.noisy, floor_level_db)
    return noisy, (target + offsets[..., None, None]).astype(np.float32), kind


def _train_and_test(train: Source, test: Source, dr: DynamicRange, st: ReportSettings, seed: int, log,
                    floor_level_db: float = math.nan) -> dict:
    from .detector import DenoiserSettings, train_paper_detector

    n_frames = train.noisy.shape[0] * train.noisy.shape[1]
    epochs = max(1, math.ceil(st.steps * st.batch / n_frames))
    noisy, target, target_kind = _detector_input(train, st, floor_level_db)
    det = train_paper_detector(noisy, target, dr, DenoiserSettings(epochs=epochs, batch=st.batch,
                                                                   width=st.width),
                               seed=seed, history=min(st.history, n_frames), min_area=st.min_area,
                               close_bins=st.close_bins, device=st.device)
    test_noisy, ref, _ = _detector_input(test, st, floor_level_db)
    den = det.denoise_db(test_noisy)
    detections = det.detect_scored(den)
    den_db = dr.from_unit(den)
    n_f = den.shape[1]
    psnr = np.array([[M.psnr_db(den_db[s, f], ref[s, f], dr) for f in range(n_f)] for s in range(test.n_sequences)])
    ssim = np.array([[M.ssim(den_db[s, f], ref[s, f], dr) for f in range(n_f)] for s in range(test.n_sequences)])
    plain = _plain_scores(_scored(detections, test, st.iou, st.match_rule))
    return {**plain, "psnr_db": float(np.mean(psnr)), "ssim": float(np.mean(ssim)),
            "psnr_by_sequence": psnr.mean(axis=1).tolist(), "ssim_by_sequence": ssim.mean(axis=1).tolist(),
            "train_seconds": det.train_seconds, "train_frames": n_frames, "epochs": epochs,
            "denoiser_target": target_kind, "_denoised": den, "_detections": detections}


def _scored(detections, test: Source, iou: float, rule: str):
    """The detections of a test set matched at ``iou`` and ``rule`` (`compare.curves.score_frames`)."""
    from .curves import score_frames

    return score_frames(detections, test.frame_boxes, iou, rule)


def _plain_scores(scored) -> dict:
    """The paper's figures with every detection kept, from scored detections (the curves' last point)."""
    from .curves import Outcome

    n_frames = len(scored.frame_sequence)
    c = M.DetectionCounts(frames=n_frames, objects=len(scored.obj_score),
                          detected=int(np.isfinite(scored.obj_score).sum()), detections=len(scored.det_score),
                          true_positives=int((scored.det_outcome == Outcome.HIT).sum()),
                          duplicates=int((scored.det_outcome == Outcome.DUPLICATE).sum()))
    return c.scores()


def _pack_detections(detections) -> dict[str, np.ndarray]:
    """Scored detections (S lists of F (boxes, scores)) as flat arrays for an .npz."""
    n_seq, n_fr = len(detections), len(detections[0]) if detections else 0
    counts = np.array([len(b) for seq in detections for b, _ in seq], np.int64)
    boxes = [np.asarray(b, np.int64).reshape(-1, 4) for seq in detections for b, _ in seq]
    scores = [np.asarray(sc, np.float64).reshape(-1) for seq in detections for _, sc in seq]
    return {"shape": np.array([n_seq, n_fr], np.int64), "counts": counts,
            "boxes": np.concatenate(boxes) if boxes else np.zeros((0, 4), np.int64),
            "scores": np.concatenate(scores) if scores else np.zeros(0)}


def _unpack_detections(z) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """The inverse of `_pack_detections`."""
    n_seq, n_fr = (int(x) for x in z["shape"])
    ends = np.cumsum(z["counts"])
    starts = ends - z["counts"]
    boxes, scores = z["boxes"], z["scores"]
    return [[(boxes[starts[s * n_fr + f]:ends[s * n_fr + f]], scores[starts[s * n_fr + f]:ends[s * n_fr + f]])
             for f in range(n_fr)] for s in range(n_seq)]


def _cached_run(out: Path, name: str, seed: int, key: str, compute, example: int = 0) -> dict:
    """A detector run, reused from ``OUT/runs`` when the same one finished before.

    Kept per run: its scores (``.json``), its scored detections on every held-out frame
    (``.det.npz``: every curve and interval is computed from them, so a rerun with another
    matching rule or interval setting reuses the run) and the denoised frames of the
    held-out sequence ``example`` (``.npy``, the examples figure); a run kept without its
    detections (before 0.8) or with another example sequence is run again."""
    import hashlib

    d = out / "runs"
    stem = hashlib.sha256(f"{key}|{name}|{seed}".encode()).hexdigest()[:16]
    js, npy, dets = d / f"{stem}.json", d / f"{stem}.npy", d / f"{stem}.det.npz"
    if js.exists() and npy.exists() and dets.exists():
        r = json.loads(js.read_text())
        if r.get("example_sequence", 0) == example:
            r["_denoised"] = np.load(npy, allow_pickle=False)
            with np.load(dets, allow_pickle=False) as z:
                r["_detections"] = _unpack_detections(z)
            return r
    r = compute()
    r["example_sequence"] = example
    d.mkdir(parents=True, exist_ok=True)
    tmp = npy.with_suffix(".tmp.npy")
    np.save(tmp, r["_denoised"][example].astype(np.float32))
    tmp.replace(npy)
    tmp = d / f"{stem}.det.tmp.npz"
    np.savez(tmp, **_pack_detections(r["_detections"]))
    tmp.replace(dets)
    tmp = js.with_suffix(".tmp")
    tmp.write_text(json.dumps({k: v for k, v in r.items() if not k.startswith("_")}, default=_json_default))
    tmp.replace(js)
    with np.load(dets, allow_pickle=False) as z:  # the kept form, so that a fresh run and a reused one agree
        r = dict(r, _denoised=r["_denoised"][example], _detections=_unpack_detections(z))
    return r


def example_sequence(src: Source) -> int:
    """The first sequence of ``src`` with an object in its first frame (0 if none): the
    one every figure of example maps shows.

    Parameters
    ----------
    src : Source

    Returns
    -------
    int
        A sequence index.
    """
    return next((i for i in range(src.n_sequences) if len(src.frame_boxes(i, 0))), 0)


def _mean_std(runs: list[dict], key: str) -> tuple[float, float]:
    v = np.array([r[key] for r in runs], np.float64)
    v = v[np.isfinite(v)]
    return (float(v.mean()), float(v.std())) if v.size else (math.nan, math.nan)


def _cfar_run(test: Source, st: ReportSettings, c) -> dict:
    """One CFAR on every held-out noisy map: its plain scores and its scored detections."""
    t0 = time.perf_counter()
    dets = [[c.detect(test.noisy[s, f]) for f in range(test.noisy.shape[1])] for s in range(test.n_sequences)]
    return {**_plain_scores(_scored(dets, test, st.iou, st.match_rule)), "seconds": time.perf_counter() - t0,
            "pfa": c.pfa, "raise_db": c.raise_db, "log10_pfa": c.log10_pfa, "guard": c.guard, "train": c.train,
            "notch_bins": c.notch_bins, "_detections": dets}


def _cfar(test: Source, st: ReportSettings) -> dict:
    from .detector import Cfar

    return {f"{kind}-cfar": _cfar_run(test, st, Cfar(kind=kind, pfa=st.cfar_pfa, min_area=1,
                                                      notch_bins=st.cfar_notch_bins)) for kind in ("ca", "os")}


def _cfar_matched(test: Source, st: ReportSettings, cfar: dict, evaluation: dict) -> dict:
    """Each CFAR again at the threshold at which it gives the false alarms per frame of the
    best learnt detector (highest AP): the fair baseline. The threshold is read from the CFAR's
    own curve at ``cfar_pfa`` (its scores are dB over that threshold) and the CFAR run again with
    its threshold raised by it, so that the boxes are the ones that threshold really gives."""
    from .curves import curve_arrays, threshold_at_false_alarms
    from .detector import Cfar

    learnt = {n: v for n, v in evaluation["detectors"].items()}
    if not learnt:
        return {}
    best = max(learnt, key=lambda n: np.nan_to_num(learnt[n]["ap"]["estimate"], nan=-1.0))
    target = float(learnt[best]["false_alarms_per_frame"]["estimate"])
    out = {}
    for name, c in cfar.items():
        thr, _, fa, _ = curve_arrays(_scored(c["_detections"], test, st.iou, st.match_rule))
        t = float(threshold_at_false_alarms(thr, fa, target)[0])
        base = Cfar(kind=name.split("-")[0], pfa=c["pfa"], min_area=1, notch_bins=c["notch_bins"],
                    raise_db=c["raise_db"])
        if not math.isfinite(t) or t <= 0:  # the base threshold already gives fewer false alarms
            raised, by_db = base, 0.0
        else:
            by_db = t - 1e-9                # keep the cells of exactly that score (detection is p > threshold)
            raised = base.raised(by_db)
        out[f"{name} at {best}'s FA"] = {**_cfar_run(test, st, raised),
                                         "matched_to": best, "target_false_alarms_per_frame": target}
    return out


# ------------------------------------------------------------------ realism metrics
def _noise_only(test: Source, n: int, seed: int) -> np.ndarray:
    """Noise-only maps (n, D, R) in the test source's power unit."""
    from fmcw_sim.db import convert_db

    unit = test.attrs.power_unit
    if unit in ("dBm", "dBW"):
        from neural_gen.sample import simulated_empty_maps

        maps = simulated_empty_maps(test.attrs.radar, n=n, seed=seed)
        return convert_db(maps, "dBm", unit).astype(np.float32)
    rng = np.random.default_rng(seed)
    flat = test.noisy.reshape(-1, *test.map_shape)
    out = flat[rng.choice(len(flat), n)].copy()
    for i in range(n):  # objects removed: box pixels replaced by pixels from outside them
        s, f = divmod(int(rng.integers(test.n_sequences * test.noisy.shape[1])), test.noisy.shape[1])
        out[i] = test.noisy[s, f]
        m = M.dilated_mask(test.frame_boxes(s, f), test.map_shape)
        if m.any() and (~m).any():
            out[i][m] = rng.choice(out[i][~m], int(m.sum()))
    return out


def _floor_pixels(maps: np.ndarray, src: Source | None, limit: int = 200_000,
                  seed: int = 0) -> np.ndarray:
    """Pixels outside every dilated box (all pixels for noise-only maps), subsampled."""
    vals = []
    for k, m in enumerate(maps.reshape(-1, *maps.shape[-2:])):
        if src is None:
            vals.append(m.ravel())
        else:
            s, f = divmod(k, maps.shape[1])
            vals.append(m[~M.dilated_mask(src.frame_boxes(s, f), m.shape)])
    v = np.concatenate(vals)
    return np.random.default_rng(seed).choice(v, min(limit, v.size), replace=False)


def _realism(sources: dict[str, Source], test: Source, test_train: Source, dr: DynamicRange, st: ReportSettings,
             log) -> dict:
    from .features import features, presence_labels, train_features

    n_test = test.n_sequences
    half_a, half_b = test.subset(np.arange(0, n_test, 2), "A"), test.subset(np.arange(1, n_test, 2), "B")
    noise = _noise_only(test, min(st.max_feature_frames, max(20, n_test * test.noisy.shape[1])), seed=5)

    def frames(src: Source):
        return src.noisy.reshape(-1, *src.map_shape)

    # the feature network, trained on the reference's training part
    tr_frames = frames(test_train)
    labels = presence_labels([test_train.frame_boxes(s, f) for s in range(test_train.n_sequences)
                              for f in range(test_train.noisy.shape[1])], test_train.classes)
    net, acc, secs = train_features(dr.to_unit(tr_frames), labels, epochs=st.feature_epochs, device=st.device)
    log(f"feature network: training accuracy {acc:.3f} ({secs:.0f} s)")
    rng = np.random.default_rng(9)

    def feats(maps):
        maps = maps if len(maps) <= st.max_feature_frames else maps[rng.choice(len(maps), st.max_feature_frames,
                                                                               replace=False)]
        return features(net, dr.to_unit(maps), device=st.device)

    f_a, f_b, f_noise = feats(frames(half_a)), feats(frames(half_b)), feats(noise)

    # memorisation: the data-copying ratio (neural_gen.metrics.copying_ratio)
    copying = _copying_banks(test, test_train, dr)
    held_out_ratio = _median(_copying_ratio(copying, dr.to_unit(frames(test)), own=True))

    def bracket(fn, x_of, name):
        return M.Bracketed(fn(x_of("src")), fn(x_of("A")), fn(x_of("noise")))

    out = {"feature_network": {"train_accuracy": acc, "train_seconds": secs, "n_features": int(f_a.shape[1])},
           "noise_only": ("thermal-noise maps rendered by fmcw_sim at the radar" if test.attrs.power_unit
                          in ("dBm", "dBW") else "the test maps with their objects removed"),
           "sources": {}}
    rp_b, dp_b = M.range_profile_db(half_b.noisy), M.doppler_profile_db(half_b.noisy)
    fl_b = _floor_pixels(half_b.noisy, half_b)
    for name, src in sources.items():
        f_src = feats(frames(src))
        rp = {"src": M.range_profile_db(src.noisy), "A": M.range_profile_db(half_a.noisy),
              "noise": M.range_profile_db(noise)}
        dp = {"src": M.doppler_profile_db(src.noisy), "A": M.doppler_profile_db(half_a.noisy),
              "noise": M.doppler_profile_db(noise)}
        fl = {"src": _floor_pixels(src.noisy, src), "A": _floor_pixels(half_a.noisy, half_a),
              "noise": _floor_pixels(noise, None)}
        fe = {"src": f_src, "A": f_a, "noise": f_noise}
        r = {"range_profile_db": bracket(lambda x: M.profile_distance_db(x, rp_b), rp.get, "range").to_dict(),
             "doppler_profile_db": bracket(lambda x: M.profile_distance_db(x, dp_b), dp.get, "doppler").to_dict(),
             "floor_histogram_db": bracket(lambda x: M.floor_distance_db(x, fl_b), fl.get, "floor").to_dict(),
             "frechet": bracket(lambda x: M.frechet_distance(x, f_b), fe.get, "fd").to_dict(),
             "kid": bracket(lambda x: M.kid(x, f_b, subset_size=min(100, len(f_b))), fe.get, "kid").to_dict()}
        r["box_energy"], r["box_energy_by_frame"] = _box_energy(src, dr)
        r["envelope"] = _envelope(src)
        r["copying_ratio"] = {"value": _median(_copying_ratio(copying, dr.to_unit(frames(src)))),
                              "held_out": held_out_ratio, "bank_maps": int(len(copying[0][0])) if copying[0] else 0}
        out["sources"][name] = r
        log(f"realism of {name}: FD {r['frechet']['value']:.3g} (floor {r['frechet']['floor']:.3g}, ceiling "
            f"{r['frechet']['ceiling']:.3g})")
    return out


COPYING_SEQUENCES, COPYING_DRAWS, COPYING_MAPS = 100, 4, 300
"""Sequences of the test source in the memorisation check's held-out bank, training draws, maps per
source it scores."""


def _copying_banks(test: Source, test_train: Source, dr: DynamicRange):
    """(training draws, held-out bank, its sequence per map) for the data-copying ratio
    (:func:`neural_gen.metrics.copying_banks`): up to COPYING_SEQUENCES whole sequences
    of the test source's held-out part, and draws of one sequence fewer of its training
    part, the same frames per sequence, on the unit scale."""
    rng = np.random.default_rng(11)
    frames = min(test.noisy.shape[1], test_train.noisy.shape[1])
    n = min(test.n_sequences, test_train.n_sequences + 1, COPYING_SEQUENCES)
    seqs = np.sort(rng.choice(test.n_sequences, n, replace=False))
    if n < 2:
        return [], None, None
    return M.copying_banks(dr.to_unit(test.noisy[seqs, :frames]), test_train.n_sequences,
                           lambda pick: dr.to_unit(test_train.noisy[pick, :frames]), draws=COPYING_DRAWS, rng=rng)


def _copying_ratio(banks, maps: np.ndarray, *, own: bool = False) -> np.ndarray:
    """Ratios (maps x draws) of up to COPYING_MAPS of ``maps`` (unit scale, (n, D, R)):
    the held-out bank's own maps (``own``, each leaving out its own sequence) or another
    source's (each leaving out a random held-out sequence); none when the held-out bank
    has fewer than two sequences."""
    draws, held, group = banks
    if held is None:
        return np.full((0, 0), np.nan)
    rng = np.random.default_rng(12)
    if own:
        idx = rng.choice(len(held), min(COPYING_MAPS, len(held)), replace=False)
        return M.copying_ratio(held[idx], group[idx], draws, held, group)
    idx = rng.choice(len(maps), min(COPYING_MAPS, len(maps)), replace=False)
    return M.copying_ratio(maps[idx], rng.choice(group.max() + 1, len(idx)), draws, held, group)


def _median(x: np.ndarray) -> float:
    return float(np.median(x)) if x.size else float("nan")


def _box_energy(src: Source, dr: DynamicRange) -> tuple[float | None, list[float | None]]:
    """Median fraction of the clean maps' above-floor power inside the (dilated) boxes:
    over every frame, and per frame of the sequence (a predictor's later frames can
    spread power that its first frame keeps in the boxes)."""
    if src.clean is None:
        return None, []
    per = M.box_energy_by_frame(src.clean, src.frame_boxes, dr.floor_db)
    every = [v for p in per for v in p]
    return (float(np.median(every)) if every else None), [float(np.median(p)) if p else None for p in per]


def _envelope(src: Source) -> list[float] | None:
    """Median micro-Doppler envelope of the pedestrians (first frame, clean maps)."""
    if src.clean is None or "pedestrian" not in src.classes:
        return None
    ped = src.classes.index("pedestrian")
    curves = []
    for s in range(src.n_sequences):
        b = src.frame_boxes(s, 0)
        for row in b[b[:, Box.CLASS_ID] == ped]:
            t = src.targets[(src.targets[:, 0] == s) & (src.targets[:, 1] == 0) & (src.targets[:, 2] == row[2])]
            if len(t) and abs(t[0, Truth.RADIAL_VELOCITY_MPS]) > 0.3:
                curves.append(M.envelope_curve(src.clean[s, 0], row, src.velocity_mps,
                                               float(t[0, Truth.RADIAL_VELOCITY_MPS])))
    return [float(x) for x in np.nanmedian(curves, axis=0)] if curves else None


# ------------------------------------------------------------------ the report
def run_report(sources: dict[str, str | Path], test: tuple[str, str | Path], out_dir: str | Path,
               settings: ReportSettings, *, notes: list[str] | None = None, log=print) -> dict:
    """Run the protocol and write ``report.md``, ``report.html``, PNGs and ``results.json``.

    Every input is checked before any training; finished detector runs are kept under
    ``out_dir/runs``, keyed by the settings, the test source and what each trained on,
    and reused by a rerun.

    Parameters
    ----------
    sources : dict of str to str or Path
        The datasets a detector is trained on, by name (neural, simulated, measured
        with boxes), of the test source's radar waveform and power unit.
    test : (str, str or Path)
        Name and path of the labelled source the detectors are tested on (split by
        whole sequences into a training part, for the budgets, and a held-out part).
    out_dir : str or Path
        Where the report goes.
    settings : ReportSettings
    notes : list of str, optional
        Sentences the report states first (what the sources are).
    log : callable
        Called with lines of progress.

    Returns
    -------
    dict
        What ``results.json`` holds: settings, dynamic range, detection scores per
        source and budget, CFAR, realism metrics and cost per source.

    Raises
    ------
    ReportError
        A source that cannot be read, sources that are not comparable, a test source
        without boxes, or a budget larger than the test source's training part.

    References
    ----------
    R. G. de Oliveira and M. J. G. Bekooij, "Generating synthetic short-range FMCW
    range-Doppler maps using generative adversarial networks and deep convolutional
    autoencoders", IEEE Radar Conference (RadarConf), 2020 (Section IV, Table III).
    """
    log = log if isinstance(log, Log) else Log(log)
    out = Path(out_dir)
    st = settings
    # ---- every check before any training
    srcs, tst = _load_checked(sources, test)
    train_idx, test_idx = split_sequences(tst.n_sequences, st.test_fraction, seed=0, groups=tst.places)
    _check_budgets(tuple(st.budgets) + tuple(st.neural_budgets), tst, train_idx, test_idx)
    out.mkdir(parents=True, exist_ok=True)
    test_train, test_test = tst.subset(train_idx, f"{tst.name} (training part)"), tst.subset(test_idx)
    places = _held_out_places(tst, train_idx, test_idx)
    dr = _dynamic_range(test_train, st.span_db)
    log(f"test source {tst.name}: {len(train_idx)} training / {len(test_idx)} held-out sequences"
        f"{places['text']}; dynamic range [{dr.floor_db:g}, {dr.ceiling_db:g}] {tst.attrs.power_unit}")
    results: dict = {"settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(st).items()},
                     "dynamic_range": dr.to_dict(), "power_unit": tst.attrs.power_unit, "notes": notes or [],
                     "test": {"name": tst.name, "path": str(tst.path), "train_sequences": int(len(train_idx)),
                              "test_sequences": int(len(test_idx)), "frames_per_sequence": int(tst.noisy.shape[1]),
                              "train_places": places["train"], "test_places": places["test"],
                              "split": places["split"]},
                     "paper": PAPER}
    results["test"]["objects_under_floor"] = _objects_under_floor(test_test, dr)
    results["test"]["floors_in_window"] = _floors_in_window(test_test, dr)
    # ---- the noisy input's PSNR, CFAR
    results["noisy_input"] = _noisy_input_scores(test_test, dr)
    # each source's noise regime: its own noisy maps against its own clean ones (the
    # paper's measured maps score 6.57 dB); the test source's from its training part
    results["noisy_input"]["by_source"] = {name: _own_noisy_psnr(s, dr) for name, s in
                                           {**srcs, tst.name: test_train}.items()}
    results["cfar"] = _cfar(test_test, st)
    log("CFAR: " + ", ".join(f"{k} {v['detection_rate']:.3f} ({v['false_alarms_per_frame']:.2f} FA/frame)"
                             for k, v in results["cfar"].items()))
    # ---- detectors: every source, every budget, every seed
    # finished detector runs are kept under OUT/runs and reused by a rerun: each is keyed
    # by the settings, the test source and what it trained on (a source's content, or
    # the budget of the test source's training part), so that a report with one source
    # changed runs that source's detectors only
    base = {"settings": {k: results["settings"][k] for k in TRAINING_SETTINGS}, "dynamic_range": dr.to_dict(),
            "test": source_identity(tst.path), "split": [int(i) for i in test_idx]}
    jobs = _detector_jobs(srcs, tst.name, test_train, len(train_idx), st.budgets)
    if st.neural_budgets:  # "neural from k": the generator fine-tuned on each budget, clean maps hidden
        from .neural_budget import neural_budget_jobs

        t0 = time.perf_counter()
        more, results["neural_budget"] = neural_budget_jobs(out, srcs, tst, test_train, st, log)
        results["neural_budget"]["seconds"] = time.perf_counter() - t0
        log(f"neural from k: {len(more)} sets made in {results['neural_budget']['seconds']:.0f} s")
        jobs += more
    floor_level = float(np.median(np.median(test_train.noisy.reshape(*test_train.noisy.shape[:2], -1), axis=-1)))
    results["floor_level_db"] = floor_level
    results["detection"], examples, kept = _run_detectors(out, jobs, base, test_test, dr, st, log, floor_level)
    # ---- curves, operating points, breakdowns and intervals, from the kept detections
    t0 = time.perf_counter()
    results["evaluation"] = _evaluate(test_test, kept, st)
    results["cfar"].update(_cfar_matched(test_test, st, results["cfar"], results["evaluation"]))
    results["evaluation"]["cfar"] = _evaluate(test_test, {k: [v] for k, v in results["cfar"].items()}, st,
                                              cfar=True)["detectors"]
    for c in results["cfar"].values():
        c.pop("_detections", None)
    results["evaluation"]["seconds"] = time.perf_counter() - t0
    log(f"curves and intervals ({st.n_boot} resamples): {results['evaluation']['seconds']:.0f} s")
    # ---- realism and cost
    results["realism"] = _realism(srcs, test_test, test_train, dr, st, log)
    results["cost"] = {name: _cost(s) for name, s in {**srcs, tst.name: tst}.items()}
    # ---- write
    _write_report(out, results, srcs, tst, test_test, examples, dr, log)
    return results


def _load_checked(sources: dict[str, str | Path], test: tuple[str, str | Path]) -> tuple[dict[str, Source], Source]:
    """The sources and the test source read, once every one is checked (names, compatibility, labels)."""
    if not sources:
        raise ReportError("sources: give at least one (name -> path), or none at all for the built-in default set")
    if test[0] in sources:
        raise ReportError(f"test {test[0]}: the name is also one of the sources; names must differ")
    srcs = {name: load_source(name, p) for name, p in sources.items()}
    tst = load_source(test[0], test[1], role="test")
    check_compatible([tst, *srcs.values()])
    if not len(tst.boxes):
        raise ReportError(f"test {tst.name}={tst.path}: the test source has no boxes; a detection report needs "
                          "labelled maps (fmcw-sim import-rd for measured maps with boxes)")
    for s in srcs.values():
        if s.clean is None and not len(s.boxes):
            raise ReportError(f"sources {s.name}={s.path}: neither clean maps nor boxes: nothing to train a "
                              "detector on")
    return srcs, tst


def _held_out_places(tst: Source, train_idx: np.ndarray, test_idx: np.ndarray) -> dict:
    """Places of the test source's two parts: counts (None without scenes), how it was
    split (``places`` when no place is in both parts) and a phrase for the log."""
    if tst.places is None:
        return {"train": None, "test": None, "split": "sequences", "text": ""}
    train, test = set(tst.places[train_idx].tolist()), set(tst.places[test_idx].tolist())
    shared = len(train & test)
    split = "sequences" if shared else "places"
    text = f" in {len(train)} / {len(test)} places"
    text += f" ({shared} in both)" if shared else ", the held-out ones unseen"
    return {"train": len(train), "test": len(test), "split": split, "text": text}


def _check_budgets(budgets, tst: Source, train_idx, test_idx) -> None:
    """Refuse a budget larger than the test source's training part, and a held-out part too
    small to halve (the realism metrics' floor compares its two halves)."""
    if len(test_idx) < 2:
        raise ReportError(f"test: {tst.name} holds {tst.n_sequences} sequences, of which {len(test_idx)} held out; "
                          "the held-out part needs at least 2 (its two halves give the realism floor): give a "
                          "test source with more sequences or a larger test_fraction")
    too_big = [b for b in budgets if b > len(train_idx)]
    if too_big:
        raise ReportError(f"budgets {','.join(map(str, too_big))}: larger than the test source's training part "
                          f"({len(train_idx)} of its {tst.n_sequences} sequences; {len(test_idx)} are held out)")


def _dynamic_range(test_train: Source, span_db: float) -> DynamicRange:
    """The report's dynamic range: ``span_db`` below the test source's training part's peak (rounded up)."""
    ref = test_train.clean if test_train.clean is not None else test_train.noisy
    return DynamicRange(math.ceil(float(np.max(ref))) - span_db, math.ceil(float(np.max(ref))))


def _objects_under_floor(src: Source, dr: DynamicRange) -> float | None:
    """Share of a source's labelled objects (box rows, every frame) whose strongest bin in
    the box lies under the dynamic range's floor: what no detector reading that window can
    find. Read in the clean maps where the source has them (the object itself, not the
    noise over it), else in the noisy ones; an object split at +-v_max (two rows) by its
    stronger part; None without boxes."""
    if not len(src.boxes):
        return None
    maps = src.clean if src.clean is not None else src.noisy
    peak: dict[tuple[int, int, int], float] = {}
    for r in src.boxes:
        key = (int(r[Box.SEQUENCE]), int(r[Box.FRAME]), int(r[Box.TARGET]))
        box = maps[key[0], key[1], r[Box.DOPPLER_LO]:r[Box.DOPPLER_HI] + 1, r[Box.RANGE_LO]:r[Box.RANGE_HI] + 1]
        v = float(box.max())
        peak[key] = max(v, peak.get(key, -math.inf))
    return float(np.mean(np.array(list(peak.values())) < dr.floor_db))


def _floors_in_window(src: Source, dr: DynamicRange) -> float:
    """Share of a source's sequences whose noise floor (the median of its noisy maps) lies
    inside the dynamic range: measured maps show their radar's floor there (the paper's
    score 6.57 dB PSNR against their clean ones), a window above every floor hides it."""
    med = np.median(src.noisy.reshape(src.n_sequences, -1), axis=1)
    return float(np.mean(med > dr.floor_db))


def _noisy_input_scores(test_test: Source, dr: DynamicRange) -> dict:
    """PSNR and SSIM of the held-out noisy maps against the denoiser's targets (the floor to beat)."""
    ref_test, _ = _targets_for_denoiser(test_test)
    n_frames = test_test.noisy.shape[1]
    return {
        "psnr_db": float(np.mean([M.psnr_db(test_test.noisy[s, f], ref_test[s, f], dr)
                                  for s in range(test_test.n_sequences) for f in range(n_frames)])),
        "ssim": float(np.mean([M.ssim(test_test.noisy[s, f], ref_test[s, f], dr)
                               for s in range(test_test.n_sequences) for f in range(n_frames)]))}


def _own_noisy_psnr(src: Source, dr: DynamicRange, max_sequences: int = 200) -> float | None:
    """PSNR (dB) of a source's noisy maps against its own clean ones over the report's
    dynamic range, on at most ``max_sequences`` sequences spread over the set: the frames'
    mean squared errors pooled (a frame whose noise lies wholly below the window has none,
    and would make a mean of per-frame PSNRs infinite); None for a source without clean
    maps (measured), None too where no frame has noise inside the window."""
    if src.clean is None:
        return None
    pick = np.unique(np.linspace(0, src.n_sequences - 1, min(max_sequences, src.n_sequences)).astype(int))
    psnr = np.array([M.psnr_db(src.noisy[s, f], src.clean[s, f], dr) for s in pick for f in range(src.noisy.shape[1])])
    mse = np.mean(10.0 ** (-psnr / 10.0))  # relative to the peak's square, as the PSNR is
    return float(-10.0 * np.log10(mse)) if mse > 0 else None


def _detector_jobs(srcs: dict[str, Source], test_name: str, test_train: Source, n_train: int, budgets) -> list:
    """(name, training source, budget, what it trained on) of every detector: each source, then each budget."""
    from .neural_budget import budget_order

    jobs = [(name, s, None, {"source": source_identity(s.path)}) for name, s in srcs.items()]
    order = budget_order(n_train)
    jobs += [(f"{test_name} x {b}", test_train.subset(np.sort(order[:b])), b, {"budget": b}) for b in budgets]
    return jobs


def _run_detectors(out: Path, jobs: list, base: dict, test_test: Source, dr: DynamicRange, st: ReportSettings,
                   log, floor_level_db: float = math.nan) -> tuple[dict[str, dict], dict, dict]:
    """Train and test every job's detector with every seed (cached runs reused): results and seed 0's examples."""
    examples = {}
    detection: dict[str, dict] = {}
    kept: dict[str, list[dict]] = {}
    ex_k = example_sequence(test_test)
    for k, (name, train, budget, what) in enumerate(jobs):
        runs = []
        key = json.dumps({**base, "train": what}, sort_keys=True)
        kept[name] = []
        for seed in range(st.seeds):
            r = _cached_run(out, name, seed, key, lambda: _train_and_test(train, test_test, dr, st, seed, log,
                                                                          floor_level_db),
                            example=ex_k)
            if seed == 0:
                examples[name] = r["_denoised"]
            kept[name].append({"_detections": r["_detections"], "psnr_by_sequence": r["psnr_by_sequence"],
                               "ssim_by_sequence": r["ssim_by_sequence"]})
            # the plain figures at the report's matching rule, from the kept detections
            r = {**r, **_plain_scores(_scored(r["_detections"], test_test, st.iou, st.match_rule))}
            runs.append({k2: v for k2, v in r.items() if not k2.startswith("_") and k2 not in (
                "example_sequence", "psnr_by_sequence", "ssim_by_sequence")})
            log(f"detector {k + 1}/{len(jobs)} {name} seed {seed}: detection {r['detection_rate']:.3f}, "
                f"{r['false_alarms_per_frame']:.2f} FA/frame, PSNR {r['psnr_db']:.2f} dB ({r['train_seconds']:.0f} s)")
        summary = {key: _mean_std(runs, key) for key in ("detection_rate", "false_alarms_per_frame",
                                                         "duplicates_per_frame", "precision", "f1", "psnr_db", "ssim",
                                                         "train_seconds")}
        detection[name] = {"budget": budget, "neural_budget": what.get("neural_budget"), "runs": runs,
                           "summary": summary,
                           "train_sequences": int(train.n_sequences), "train_frames": runs[0]["train_frames"],
                           "denoiser_target": runs[0]["denoiser_target"]}
    return detection, examples, kept


def _evaluate(test: Source, kept: dict[str, list[dict]], st: ReportSettings, *, cfar: bool = False) -> dict:
    """Curves, operating points, breakdowns and intervals of every detector (`compare.evaluation`),
    from each run's kept detections on the held-out part; for the learnt detectors also the paired
    intervals of every difference."""
    import zlib

    from . import curves as C
    from . import evaluation as E

    weights = C.bootstrap_weights(test.n_sequences, st.n_boot, seed=20261222)
    groups = None
    detectors, reps = {}, {}
    for name, runs in kept.items():
        scored = []
        for r in runs:
            rule = _scored(r["_detections"], test, st.iou, st.match_rule)
            if groups is None:
                groups = _object_groups(test, rule)
            psnr = r.get("psnr_by_sequence")
            scored.append(E.RunScores(rule, _scored(r["_detections"], test, 0.5, "iou"),
                                      None if psnr is None else np.asarray(psnr, np.float64),
                                      None if psnr is None else np.asarray(r["ssim_by_sequence"], np.float64)))
        detectors[name], reps[name] = E.evaluate_detector(scored, weights, seed=zlib.crc32(name.encode()),
                                                          groups=groups, level=st.ci_level)
    out = {"detectors": detectors}
    if not cfar:
        out.update({"n_boot": st.n_boot, "level": st.ci_level, "resampled": "held-out sequences, with the training "
                    "seeds resampled on top", "fa_rates": list(E.FA_RATES), "headline_fa": E.HEADLINE_FA,
                    "fa_grid": list(E.FA_GRID), "recall_grid": list(E.RECALL_GRID),
                    "groups": ({k: int(v.sum()) for k, v in groups.objects.items()}
                               | {k: int(v.sum()) for k, v in groups.frames.items()}) if groups else {},
                    "differences": E.differences(reps, detectors, level=st.ci_level)})
    return out


def _object_groups(test: Source, scored):
    """The breakdown's groups of the held-out objects: class from the boxes, range and radial
    velocity from the truth table (from the box's centre where a source has no truth row)."""
    from . import evaluation as E

    n_f = test.noisy.shape[1]
    truth = {(int(r[Truth.SEQUENCE]), int(r[Truth.FRAME]), int(r[Truth.TARGET])):
             (float(r[Truth.RANGE_M]), float(r[Truth.RADIAL_VELOCITY_MPS])) for r in test.targets}
    rows = {}
    for b in test.boxes:
        rows.setdefault((int(b[Box.SEQUENCE]), int(b[Box.FRAME]), int(b[Box.TARGET])), b)
    range_axis = np.asarray(test.attrs.radar.range_axis_m, np.float64)

    def key(frame, target):
        return (*divmod(int(frame), n_f), int(target))

    def from_box(frame, target):
        b = rows[key(frame, target)]
        r = range_axis[int((b[Box.RANGE_LO] + b[Box.RANGE_HI]) // 2)]
        v = test.velocity_mps[int((b[Box.DOPPLER_LO] + b[Box.DOPPLER_HI]) // 2)]
        return float(r), float(v)

    def range_of(frame, target):
        return truth.get(key(frame, target), from_box(frame, target))[0]

    def velocity_of(frame, target):
        return truth.get(key(frame, target), from_box(frame, target))[1]

    return E.object_groups(scored, test.classes, lambda f, t: int(rows[key(f, t)][Box.CLASS_ID]), range_of,
                           velocity_of)


def _matching_rule_text(settings: dict) -> str:
    """How a detection hits an object under the report's settings, in words."""
    iou = f"IoU >= {settings['iou']:g}"
    if settings.get("match_rule", "iou-or-centre") == "iou-or-centre":
        return f"a detection hits an object when {iou} or the detection's centre lies inside the object's box"
    return f"a detection hits an object when {iou}"


def _write_report(out: Path, results: dict, srcs, tst: Source, test_test: Source, examples: dict,
                  dr: DynamicRange, log) -> None:
    """The figures, ``results.json``, ``report.md`` and ``report.html`` under ``out``."""
    figures = _figures(out, srcs, tst, test_test, examples, results, dr)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default) + "\n")
    blocks = _blocks(results, figures, srcs, tst)
    (out / "report.md").write_text(_markdown(blocks))
    (out / "report.html").write_text(_html(blocks, out))
    log(f"wrote {out / 'report.md'}, {out / 'report.html'}, {out / 'results.json'}")


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def _cost(src: Source) -> dict:
    a = src.attrs
    c = {"source": a.source, "backend": a.backend, "fidelity": a.fidelity, "ms_per_frame": 1e3 * a.seconds_per_frame,
         "startup_s": a.startup_seconds, "device": a.cost_device, "generator": a.generator}
    if "checkpoint_train_seconds" in a.extra:
        c["training_s"] = float(a.extra["checkpoint_train_seconds"])
    return c


# ------------------------------------------------------------------ figures
def _figures(out: Path, srcs, tst, test_test, examples, results, dr) -> dict[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    ev = results["evaluation"]
    figs["budget_curve"] = _budget_figure(out, results, tst, plt)
    figs["curves"] = _curves_figure(out, ev, results, plt)
    # example maps of every source
    # the test source's column is the held-out frame that the detectors' row denoises
    allsrc = {**srcs, tst.name: test_test}
    fig, axes = plt.subplots(3, len(allsrc), figsize=(2.4 * len(allsrc), 7.2), squeeze=False)
    for j, (name, s) in enumerate(allsrc.items()):
        k = example_sequence(s)
        rows = [(s.noisy[k, 0], "noisy"), (s.clean[k, 0] if s.clean is not None else None, "clean")]
        for i, (m, label) in enumerate(rows):
            ax = axes[i, j]
            if m is not None:
                ax.imshow(dr.to_unit(m), origin="lower", cmap="viridis", vmin=0, vmax=1, aspect="auto")
                for b in s.frame_boxes(k, 0):
                    ax.add_patch(plt.Rectangle((b[Box.RANGE_LO] - .5, b[Box.DOPPLER_LO] - .5),
                                               b[Box.RANGE_HI] - b[Box.RANGE_LO] + 1,
                                               b[Box.DOPPLER_HI] - b[Box.DOPPLER_LO] + 1, fill=False, ec="w", lw=.6))
            ax.set_title(f"{name}{' (held out)' if s is test_test else ''}: {label}", fontsize=7)
            ax.set_axis_off()
        ax = axes[2, j]
        ex = examples.get(name)
        if ex is not None:
            ax.imshow(ex[0], origin="lower", cmap="viridis", vmin=0, vmax=1, aspect="auto")
        ax.set_title(f"denoised by the {name} detector" if ex is not None else "", fontsize=6)
        ax.set_axis_off()
    fig.suptitle(f"range (x) - Doppler (y); [{dr.floor_db:g}, {dr.ceiling_db:g}] {tst.attrs.power_unit}", fontsize=8)
    fig.tight_layout()
    figs["examples"] = _save(fig, out / "examples.png")
    # marginal spectra
    fig, axes = plt.subplots(1, 2, figsize=(8, 3))
    for name, s in {**srcs, f"{tst.name} (test part)": test_test}.items():
        axes[0].plot(tst.attrs.radar.range_axis_m, M.range_profile_db(s.noisy), lw=1, label=name)
        axes[1].plot(s.velocity_mps, M.doppler_profile_db(s.noisy), lw=1, label=name)
    axes[0].set_xlabel("range (m)")
    axes[1].set_xlabel("radial velocity (m/s)")
    for ax in axes:
        ax.set_ylabel(f"mean power ({tst.attrs.power_unit})")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=6)
    fig.tight_layout()
    figs["marginals"] = _save(fig, out / "marginals.png")
    # envelope
    env = {n: r["envelope"] for n, r in results["realism"]["sources"].items() if r["envelope"]}
    if env:
        fig, ax = plt.subplots(figsize=(5, 3))
        for n, e in env.items():
            ax.plot(M.ENVELOPE_LEVELS_DB, e, marker="o", label=n)
        ax.set_xlabel("X (dB below the peak)")
        ax.set_ylabel("max |v| within X dB / torso |v|")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        figs["envelope"] = _save(fig, out / "envelope.png")
    return figs


def _budget_figure(out: Path, results: dict, tst, plt) -> str:
    """Detection rate (every detection kept, and at the headline false-alarm rate) against the
    test source's training budget, with 95 % bands; the synthetic sources as lines with bands."""
    det, ev = results["detection"], results["evaluation"]["detectors"]
    head = f"detection_at_{results['evaluation']['headline_fa']:g}"
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, key, title in ((axes[0], "detection_rate", "every detection kept (the paper's protocol)"),
                           (axes[1], head, f"at {results['evaluation']['headline_fa']:g} false alarms per frame")):
        budgets = sorted((v["budget"], n) for n, v in det.items() if v["budget"] is not None)
        if budgets:
            b = np.array([x[0] for x in budgets], np.float64)
            m = np.array([ev[n][key]["estimate"] for _, n in budgets])
            lo = np.array([ev[n][key]["lo"] for _, n in budgets])
            hi = np.array([ev[n][key]["hi"] for _, n in budgets])
            ax.plot(b, m, "o-", color="C0", label=f"trained on {tst.name} (budget)")
            ax.fill_between(b, lo, hi, color="C0", alpha=0.2, lw=0)
        neural = sorted((v["neural_budget"], n) for n, v in det.items() if v.get("neural_budget") is not None)
        if neural:  # the generator fine-tuned on k of those sequences
            b = np.array([x[0] for x in neural], np.float64)
            m = np.array([ev[n][key]["estimate"] for _, n in neural])
            ax.plot(b, m, "s--", color="C9", label="neural from k (fine-tuned on k, clean maps hidden)")
            ax.fill_between(b, [ev[n][key]["lo"] for _, n in neural], [ev[n][key]["hi"] for _, n in neural],
                            color="C9", alpha=0.18, lw=0)
        for i, (name, v) in enumerate(det.items()):
            if v["budget"] is None and v.get("neural_budget") is None:
                e = ev[name][key]
                ax.axhline(e["estimate"], color=f"C{i + 1}", lw=1.2, label=f"{name} only")
                ax.axhspan(e["lo"], e["hi"], color=f"C{i + 1}", alpha=0.12, lw=0)
        if key == "detection_rate":
            pb = PAPER["budget_curve"]
            ax.plot(list(pb), list(pb.values()), "k.", ms=4, alpha=0.5, label="paper, Table III (real)")
            ax.axhline(PAPER["synthetic_only_detection_rate"], color="k", ls="-.", lw=0.8, alpha=0.5,
                       label="paper, synthetic only")
        ax.set_xscale("log")
        ax.set_xlabel(f"training sequences of {tst.name} ({tst.noisy.shape[1]} frames each)")
        ax.set_title(title, fontsize=8)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("detection rate (95 % band)")
    axes[0].legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    return _save(fig, out / "budget_curve.png")


def _curves_figure(out: Path, ev: dict, results: dict, plt) -> str:
    """The PR curves (COCO's 101 recalls) and the FROCs of every detector and of the CFARs,
    each with its 95 % band."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    recall, fa_grid = np.array(ev["recall_grid"]), np.array(ev["fa_grid"])
    curves = [(n, d, "-") for n, d in ev["detectors"].items()]
    curves += [(_cfar_label(n), d, ":") for n, d in ev["cfar"].items()]
    for i, (name, d, ls) in enumerate(curves):
        color = f"C{i % 10}"
        for ax, key, x in ((axes[0], "pr", recall), (axes[1], "froc", fa_grid)):
            c = d[key]
            ax.plot(x, c["estimate"], ls, color=color, lw=1, label=name)
            ax.fill_between(x, c["lo"], c["hi"], color=color, alpha=0.12, lw=0)
    axes[0].set_xlabel("recall (detection rate)")
    axes[0].set_ylabel("precision (interpolated)")
    axes[0].set_title("precision-recall", fontsize=8)
    axes[1].set_xscale("log")
    axes[1].set_xlabel("false alarms per frame")
    axes[1].set_ylabel("detection rate")
    axes[1].set_title("FROC", fontsize=8)
    for x in ev["fa_rates"]:
        axes[1].axvline(x, color="grey", lw=0.6, ls="--")
    for ax in axes:
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=5, loc="upper left", ncol=2)
    fig.tight_layout()
    return _save(fig, out / "pr_froc.png")


def _save(fig, path: Path) -> str:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


# ------------------------------------------------------------------ Markdown and HTML
def _f(x, fmt=".3f"):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _under_floor_text(t: dict) -> str:
    u = t.get("objects_under_floor")
    if u is None:
        return ""
    text = (f"; {100 * u:.1f} % of the held-out objects peak under its floor, where no detector reading it can "
            f"find them (--span-db widens it)")
    f = t.get("floors_in_window")
    return text if f is None else text + f", and the noise floor of {100 * f:.1f} % of the held-out sequences shows"


def _pm(ms, fmt=".3f"):
    return f"{_f(ms[0], fmt)} +- {_f(ms[1], fmt)}"


def _blocks(r: dict, figs: dict, srcs, tst) -> list[tuple]:
    dr = r["dynamic_range"]
    st = r["settings"]
    t = r["test"]
    b: list[tuple] = [("h1", "Neural vs simulated vs measured: cost and quality")]
    # the file's name only: a report is read on other machines, and shows none of this one's paths
    by_place = t.get("split") == "places"
    where = (f" in {t['train_places']} and {t['test_places']} places (no detector trained on the test source has "
             f"seen a held-out place)" if by_place else "")
    b.append(("p", f"Test source: **{t['name']}** ({Path(t['path']).name}), split by whole "
                   f"{'places' if by_place else 'sequences'} into {t['train_sequences']} training and "
                   f"{t['test_sequences']} held-out sequences of {t['frames_per_sequence']} frames{where}."))
    for n in r["notes"]:
        b.append(("p", n))
    b.append(("p", f"Dynamic range of every number that needs one: [{dr['floor_db']:g}, {dr['ceiling_db']:g}] "
                   f"{r['power_unit']} ({dr['ceiling_db'] - dr['floor_db']:g} dB below the test source's training "
                   f"peak, rounded up){_under_floor_text(t)}. Matching: {_matching_rule_text(st)} (greedy by "
                   f"decreasing score, each "
                   f"detection taking the free box of highest IoU, one to one; "
                   f"an object split at +-v_max is one object; an unmatched detection centred inside a box is a "
                   f"duplicate, any other a false alarm). Detectors: {st['steps']} steps of batch "
                   f"{st['batch']} each, {st['seeds']} seed{'s' if st['seeds'] != 1 else ''}, MOG history "
                   f"{st['history']}, boxes of >= "
                   f"{st['min_area']} bins. Detector input: " + (
                       "each map shifted so that its median (its noise floor) sits at "
                       f"{r.get('floor_level_db', math.nan):.1f} {r['power_unit']}, the test source's training "
                       "maps' median floor, then the dynamic range" if st.get("input_normalisation") == "floor"
                       else "the maps in the dynamic range as they are (the paper's)") + "."))
    b += _answer_blocks(r, figs)
    # the paper's protocol
    rows = []
    ni = r["noisy_input"]
    own = ni.get("by_source", {})
    test_name = r["test"]["name"]

    def own_psnr(name):  # a budget row trains on the test source's own maps
        known = name in own or name.startswith(f"{test_name} x ")
        v = own.get(name, own.get(test_name) if name.startswith(f"{test_name} x ") else None)
        return "" if not known else "no noise in the window" if v is None else f"{v:.2f}"

    for name, d in r["detection"].items():
        s = d["summary"]
        rows.append([name, str(d["train_sequences"]), _pm(s["detection_rate"]), _pm(s["false_alarms_per_frame"], ".2f"),
                     _pm(s["duplicates_per_frame"], ".2f"), _pm(s["precision"]), _pm(s["f1"]), _pm(s["psnr_db"], ".2f"),
                     _pm(s["ssim"]), own_psnr(name)])
    for name, c in r["cfar"].items():
        rows.append([f"{_cfar_label(name)} ({_pfa_text(c)}, zero-Doppler row out, no training)", "0",
                     _f(c["detection_rate"]), _f(c["false_alarms_per_frame"], ".2f"),
                     _f(c["duplicates_per_frame"], ".2f"), _f(c["precision"]), _f(c["f1"]), "", "", ""])
    rows.append(["noisy input (no denoiser)", "", "", "", "", "", "", _f(ni["psnr_db"], ".2f"), _f(ni["ssim"]),
                 own_psnr(test_name)])
    p = r["paper"]
    rows.append(["paper: synthetic only / 4008 real", "", f"{p['synthetic_only_detection_rate']:.3f} / "
                 f"{p['real_4008_detection_rate']:.3f}", "", "", "", "", f"{p['denoised_psnr_db']:.2f} (noisy "
                 f"{p['noisy_psnr_db']:.2f})", "", f"{p['noisy_psnr_db']:.2f}"])
    b.append(("h2", "Detection on the held-out test part: the paper's protocol"))
    b.append(("p", "Every detection kept (the paper's detection rate ignores false alarms); +- is the spread over "
                   "training seeds only (the intervals above cover the test set too). The last column is the "
                   "noise regime of what each detector trained on: that source's own noisy maps against its own "
                   "clean ones over the dynamic range (the paper's measured maps: 6.57 dB; at most 200 sequences "
                   "of each set)."))
    b.append(("table", ["trained on", "training sequences", "detection rate", "false alarms / frame",
                        "duplicates / frame", "precision", "F1", "denoiser PSNR (dB)", "SSIM",
                        "its own noisy PSNR (dB)"], rows))
    b.append(("img", figs["budget_curve"], "Detection rate against the test source's training budget (as Table III): "
                                           "every detection kept (left, with the paper's real-data curve as dots) and "
                                           "at the headline false-alarm rate (right); synthetic-only detectors as "
                                           "horizontal lines; shaded: 95 % intervals."))
    if r.get("neural_budget"):
        nb = r["neural_budget"]
        def secs(x: float) -> str:
            return "an unrecorded time" if not math.isfinite(x) else f"{x:.0f} s"

        parts = [f"{k} ({c['iterations']} iterations, {c['fine_tune_seconds'] / 60:.1f} min fine-tuning, "
                 f"{secs(c['sample_seconds'])} sampling {c['sequences']} sequences)" for k, c in nb["budgets"].items()]
        made = [nb["denoiser"]["seconds"], *(c["fine_tune_seconds"] + c["sample_seconds"]
                                             for c in nb["budgets"].values())]
        noise_said = {"simulated": "noise from the simulator's empty maps",
                      "object-free": "noise from their own object-free bins (the clean maps the generator's alone)",
                      }.get(nb.get("noise", "object-free"),  # a results.json of before "noise": object-free
                            "their own scene: each bin from one of their frames where it is object-free, its noisy "
                            "value into the noisy map and its denoised twin into the clean map")
        this_run = f"{nb['seconds'] / 60:.1f} min"
        total = (f"{sum(made) / 60:.1f} min in all (this run: {this_run})" if all(map(math.isfinite, made))
                 else f"this run {this_run} (part of the kept work made before its cost was recorded)")
        b.append(("p", f"**Neural from k** (the paper's question asked of the generator): for each budget k the "
                       f"generator ({Path(nb['checkpoint']).name}, pretrained on the simulator) was fine-tuned on "
                       f"the same k sequences as \"{t['name']} x k\", their clean maps hidden (its targets made by "
                       f"the 3-CAE denoiser trained on {nb['denoiser']['source']}'s pairs, "
                       f"{secs(nb['denoiser']['seconds'])}), sampled with boxes of those k sequences' sizes and "
                       f"{noise_said}, and a detector trained on the samples. Cost per "
                       f"budget: " + "; ".join(parts) + f"; {total}."))
    # cost
    rows = []
    for name, c in r["cost"].items():
        det = r["detection"].get(name)
        rows.append([name, c["source"], f"{c['backend']} / {c['fidelity']}", _f(c["ms_per_frame"], ".3g"),
                     _f(c["startup_s"], ".3g"), _f(c.get("training_s"), ".0f") if "training_s" in c else "",
                     _pm(det["summary"]["train_seconds"], ".1f") if det else "", c["device"]])
    b.append(("h2", "Cost"))
    b.append(("table", ["source", "kind", "backend / fidelity", "ms per frame", "start-up (s)",
                        "generator training (s)", "detector training (s)", "measured on"], rows))
    # realism
    re = r["realism"]
    b.append(("h2", "Realism against the test part"))
    b.append(("p", f"Each distance: value / floor (half of the test part against the other half) / ceiling "
                   f"(noise only: {re['noise_only']}); relative = (value - floor) / (ceiling - floor). Features: a "
                   f"presence classifier trained on the test source's training part (training accuracy "
                   f"{re['feature_network']['train_accuracy']:.3f})."))
    rows = []
    for name, m in re["sources"].items():
        row = [name]
        for key in ("range_profile_db", "doppler_profile_db", "floor_histogram_db", "frechet", "kid"):
            v = m[key]
            row.append(f"{_f(v['value'], '.3g')} / {_f(v['floor'], '.3g')} / {_f(v['ceiling'], '.3g')} "
                       f"({_f(v['relative'], '.2f')})")
        by_frame = [x for x in m.get("box_energy_by_frame", []) if x is not None]
        row.append(_f(m["box_energy"]) + (f" ({_f(by_frame[0], '.2f')} to {_f(by_frame[-1], '.2f')})"
                                          if len(by_frame) > 1 else ""))
        nn = m.get("copying_ratio")
        row.append(f"{_f(nn['value'], '.3f')} (held out {_f(nn['held_out'], '.3f')})" if nn else "")
        rows.append(row)
    b.append(("table", ["source", "range spectrum RMS (dB)", "Doppler spectrum RMS (dB)", "floor histogram W1 (dB)",
                        "Frechet distance", "KID", "box energy (first to last frame)", "copying ratio"], rows))
    b.append(("img", figs["examples"], f"One frame of every source (noisy and clean), and the held-out {tst.name} "
                                       "frame of the last column as each source's detector denoises it."))
    b.append(("img", figs["marginals"], "Marginal spectra of the noisy maps."))
    if "envelope" in figs:
        rows = [[n, *(_f(x, ".2f") for x in m["envelope"])] for n, m in re["sources"].items() if m["envelope"]]
        b.append(("table", ["source", *(f"{x} dB" for x in M.ENVELOPE_LEVELS_DB)], rows))
        b.append(("img", figs["envelope"], "Pedestrian micro-Doppler envelope: max |v| within X dB of the peak over "
                                           "the torso's |v| (median over pedestrians, first frames, clean maps)."))
    return b


def _ci(d: dict, fmt: str = ".3f") -> str:
    """``estimate [lo, hi]`` of an interval dict."""
    return f"{_f(d['estimate'], fmt)} [{_f(d['lo'], fmt)}, {_f(d['hi'], fmt)}]"


def _paper_figure(name: str, budget) -> str:
    """The paper's detection rate for a detector like this one (Table III), or ''."""
    if budget is None:
        return f"{PAPER['synthetic_only_detection_rate']:.3f} (synthetic only)"
    v = PAPER["budget_curve"].get(budget)
    return f"{v:.3f} ({budget} real groups)" if v is not None else ""


def _compared_pairs(r: dict) -> list[tuple[str, str]]:
    """The pairs the report's differences table shows: the synthetic sources among themselves,
    each against the smallest and the largest budget, and the smallest budget against the largest."""
    det = r["detection"]
    synth = [n for n, v in det.items() if v["budget"] is None and v.get("neural_budget") is None]
    budgets = sorted((v["budget"], n) for n, v in det.items() if v["budget"] is not None)
    ends = [budgets[0][1], budgets[-1][1]] if budgets else []
    ends = list(dict.fromkeys(ends))
    pairs = [(a, b) for i, a in enumerate(synth) for b in synth[i + 1:]]
    pairs += [(a, e) for a in synth for e in ends]
    if len(ends) == 2:
        pairs.append((ends[0], ends[1]))
    # neural from k against the detector trained on those k sequences themselves, and the largest budget
    by_budget = {v["budget"]: n for n, v in det.items() if v["budget"] is not None}
    for n, v in det.items():
        k = v.get("neural_budget")
        if k is not None:
            pairs += [(n, m) for m in dict.fromkeys([by_budget.get(k), budgets[-1][1] if budgets else None]) if m]
    return pairs


def _oriented(diffs: dict, a: str, b: str, metric: str) -> dict | None:
    """The difference a - b of ``metric`` from `compare.evaluation.differences`' rows, whichever way it was taken."""
    d = diffs.get((a, b, metric))
    if d is not None:
        return d
    d = diffs.get((b, a, metric))
    return None if d is None else {"estimate": -d["estimate"], "lo": -d["hi"], "hi": -d["lo"], "real": d["real"]}


def _differences_sentence(r: dict, metric: str, label: str) -> str:
    """Which of the shown pairs differ by more than their paired interval, in words."""
    diffs = {(d["a"], d["b"], d["metric"]): d for d in r["evaluation"]["differences"]}
    real, within = [], []
    for a, b in _compared_pairs(r):
        d = _oriented(diffs, a, b, metric)
        if d is None:
            continue
        if d["real"]:
            real.append(f"{a} {'>' if d['estimate'] > 0 else '<'} {b} ({_ci(d)})")
        else:
            within.append(f"{a} vs {b} ({_ci(d)})")
    out = f"{label}, as differences with their 95 % paired intervals: "
    out += ("larger than the interval: " + "; ".join(real) + ". ") if real else "none is larger than its interval. "
    if within:
        out += "Within the interval (no difference shown): " + "; ".join(within) + "."
    return out


def _pfa_text(c: dict) -> str:
    """``Pfa 0.001``, or for a raised threshold ``Pfa 0.001 + 42.1 dB (10^-250)``."""
    if not c.get("raise_db"):
        return f"Pfa {c['pfa']:.3g}"
    return f"Pfa {c['pfa']:.3g} + {c['raise_db']:.1f} dB (Pfa 10^{c['log10_pfa']:.0f})"


def _cfar_label(name: str) -> str:
    """``ca-cfar at X's FA`` -> ``CA-CFAR at X's FA``."""
    return name.replace("ca-cfar", "CA-CFAR").replace("os-cfar", "OS-CFAR")


def _answer_blocks(r: dict, figs: dict) -> list[tuple]:
    """The report's first tables: detection at fixed false-alarm rates and AP, with intervals, and
    which differences between sources are real."""
    ev = r["evaluation"]
    fa = ev["headline_fa"]
    head = f"detection_at_{fa:g}"
    b: list[tuple] = [("h2", f"The answer: detection at {fa:g} false alarms per frame")]
    b.append(("p", f"Detection rate at the lowest score threshold that gives at most {fa:g} false alarms per frame, "
                   f"and average precision (all-point, at the report's matching rule and at IoU 0.5 strict), each "
                   f"with its {100 * ev['level']:g} % interval [lo, hi] over {ev['n_boot']} bootstrap resamples of "
                   f"the held-out sequences (training seeds resampled on top). Beside them the paper's figure: its "
                   f"detection rate keeps every detection and ignores the false alarms (here in the last columns, "
                   f"with intervals)."))
    rows = []
    for name, d in r["detection"].items():
        e = ev["detectors"][name]
        rows.append([name, str(d["train_sequences"]), _ci(e[head]), _ci(e["ap"]), _ci(e["ap50"]),
                     _ci(e["detection_rate"]), _ci(e["false_alarms_per_frame"], ".2f"),
                     _paper_figure(name, d["budget"])])
    for name, e in ev["cfar"].items():
        c = r["cfar"][name]
        rows.append([f"{_cfar_label(name)} ({_pfa_text(c)})", "0", _ci(e[head]), _ci(e["ap"]), _ci(e["ap50"]),
                     _ci(e["detection_rate"]), _ci(e["false_alarms_per_frame"], ".2f"), ""])
    b.append(("table", ["trained on", "training sequences", f"detection at {fa:g} FA / frame", "AP", "AP (IoU 0.5)",
                        "detection rate (paper's protocol)", "false alarms / frame (all kept)", "paper"], rows))
    b.append(("p", _differences_sentence(r, head, f"Detection at {fa:g} false alarms per frame") + " "
              + _differences_sentence(r, "ap", "AP")))
    # the differences table
    diffs = {(d["a"], d["b"], d["metric"]): d for d in ev["differences"]}

    def cell(a, bb, m):
        d = _oriented(diffs, a, bb, m)
        return "" if d is None else _ci(d) + (" *" if d["real"] else "")

    rows = [[f"{a} - {bb}", cell(a, bb, head), cell(a, bb, "ap"), cell(a, bb, "ap50"), cell(a, bb, "detection_rate"),
             cell(a, bb, "false_alarms_per_frame")] for a, bb in _compared_pairs(r)]
    if rows:
        b.append(("h2", "Differences between sources, paired"))
        b.append(("p", "Each difference with its 95 % paired interval (the same resampled test sequences on both "
                       "sides); * marks one whose interval excludes 0. Every pair is in results.json."))
        b.append(("table", ["difference", f"detection at {fa:g} FA / frame", "AP", "AP (IoU 0.5)",
                            "detection rate (all kept)", "false alarms / frame"], rows))
    # fixed rates
    rows = []
    for name, e in [*ev["detectors"].items(), *((_cfar_label(n), e) for n, e in ev["cfar"].items())]:
        rows.append([name, *(_ci(e[f"detection_at_{x:g}"]) for x in ev["fa_rates"]), _ci(e["ap"]), _ci(e["ap50"])])
    b.append(("h2", "Detection at fixed false-alarm rates"))
    b.append(("table", ["detector", *(f"at {x:g} FA / frame" for x in ev["fa_rates"]), "AP", "AP (IoU 0.5)"], rows))
    b.append(("img", figs["curves"], "Precision-recall (COCO's 101 recalls, interpolated precision) and FROC "
                                     "(detection rate against false alarms per frame) of every detector; dotted: "
                                     "CFAR; shaded: 95 % intervals; dashed verticals: the fixed false-alarm rates."))
    # breakdowns
    shown = [n for n, v in r["detection"].items() if v["budget"] is None and v.get("neural_budget") is None]
    budgets = sorted((v["budget"], n) for n, v in r["detection"].items() if v["budget"] is not None)
    shown += list(dict.fromkeys([n for _, n in budgets[:1] + budgets[-1:]]))
    groups = ev["groups"]
    rows = []
    for g, count in groups.items():
        if count == 0:
            continue
        kind = "false_alarms" if g.startswith("frames with") else "detection"
        fmt = ".2f" if kind == "false_alarms" else ".3f"
        rows.append([f"{g} ({count})", *(_ci(ev["detectors"][n][f"group:{g}:{kind}_at_{fa:g}"], fmt) for n in shown)])
    if rows:
        b.append(("h2", f"Breakdown at {fa:g} false alarms per frame"))
        b.append(("p", f"Detection rate of each group of held-out objects (count in brackets), and false alarms per "
                       f"frame of each group of frames, at each detector's threshold for {fa:g} false alarms per frame "
                       f"over the whole test part; with every detection kept in results.json."))
        b.append(("table", ["group", *shown], rows))
    return b


def _markdown(blocks) -> str:
    out = []
    for kind, *rest in blocks:
        if kind == "h1":
            out += [f"# {rest[0]}", ""]
        elif kind == "h2":
            out += [f"## {rest[0]}", ""]
        elif kind == "p":
            out += [rest[0], ""]
        elif kind == "table":
            head, rows = rest
            out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            out += ["| " + " | ".join(r) + " |" for r in rows]
            out.append("")
        elif kind == "img":
            out += [f"![{rest[1]}]({rest[0]})", "", rest[1], ""]
    return "\n".join(out)


def _html(blocks, out: Path) -> str:
    import re

    def inline(s):
        return re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", html.escape(s))

    body = []
    for kind, *rest in blocks:
        if kind in ("h1", "h2"):
            body.append(f"<{kind}>{html.escape(rest[0])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{inline(rest[0])}</p>")
        elif kind == "table":
            head, rows = rest
            body.append("<table><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr></thead>"
                        "<tbody>" + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                                            for r in rows) + "</tbody></table>")
        elif kind == "img":
            data = base64.b64encode((out / rest[0]).read_bytes()).decode()
            body.append(f'<figure><img alt="{html.escape(rest[0])}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{html.escape(rest[1])}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;color:#222}"
             "table{border-collapse:collapse;margin:1em 0;font-size:.85em}td,th{border:1px solid #bbb;"
             "padding:.25em .5em;text-align:right}th{background:#eee}td:first-child{text-align:left}"
             "img{max-width:100%}figcaption{font-size:.85em;color:#555}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>compare report</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")
