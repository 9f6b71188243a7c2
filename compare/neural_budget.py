"""The paper's question asked of the generator: "neural from k" (``compare report
--neural-budgets``).

Table III's claim is that synthetic maps generated from a *small* labelled real set train
a detector as well as up to 1 300 real groups. For each budget k of the test source's
training part (the same k sequences as the "reference x k" detector's, their clean maps
hidden, as if measured):

1. the k sequences are written as a labelled set without clean maps;
2. their clean targets are made by the paper's 3-CAE denoiser, trained once on a
   simulated source's (noisy, clean) pairs (`neural_gen.denoiser`);
3. the simulator-pretrained generator (the shipped checkpoint, or ``neural_checkpoint``)
   is fine-tuned on them (``neural-gen train --init ... --measured ... --denoiser ...``)
   for ``neural_iterations`` iterations;
4. as many sequences as the synthetic sources have are sampled from it, their boxes drawn
   from the k sequences' box sizes, their noise from the k sequences' own scene (one
   sequence's per generated sequence): each bin from one of its frames where the bin is
   object-free, the noisy bin into the noisy map and its denoised twin (the targets of
   step 2) into the clean map, so that the static scene is in both as in the measured
   pairs (``neural_noise="scene"``, `neural_gen.sample`'s ``scene:``);
   ``"object-free"``: the noisy bins alone, the clean map the generator's (the
   paper's step; a detector trained on it learns to remove the objects with the
   street); ``"simulated"``: the simulator's empty maps, as the report's neural set;
5. a detector is trained on those (every seed) and tested on the held-out part, beside
   "reference x k".

Everything is kept under ``OUT/neural_budget`` and reused by a rerun (a fine-tune resumes);
``cost.json`` there keeps the seconds each piece took when it was made, so a rerun reports
what the kept work cost, not the seconds it took to find it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from fmcw_sim.boxes import Box, Truth
from fmcw_sim.dataset import DatasetAttrs, DatasetWriter

from .sources import ReportError, Source, load_source, source_identity


class _Ledger:
    """Seconds each piece of kept work took when it was made (``cost.json``, written
    atomically), so that a rerun that reuses the piece reports its cost. A piece made
    before the ledger existed has no entry: its cost is unknown (NaN), not zero."""

    def __init__(self, path: Path):
        self.path = path
        try:
            self.entries = json.loads(path.read_text()) if path.is_file() else {}
        except (OSError, ValueError):
            self.entries = {}

    def record(self, what: str, seconds: float) -> None:
        self.entries[what] = float(seconds)
        tmp = self.path.with_suffix(".json.part")
        tmp.write_text(json.dumps(self.entries, indent=1, sort_keys=True))
        tmp.replace(self.path)

    def seconds(self, what: str) -> float:
        return float(self.entries.get(what, float("nan")))


def budget_order(n_train: int) -> np.ndarray:
    """The seeded order of the test source's training sequences whose first k make budget k.

    Parameters
    ----------
    n_train : int
        Sequences in the training part.

    Returns
    -------
    ndarray of int, shape (n_train,)
    """
    return np.random.default_rng(1).permutation(n_train)


def write_measured(src: Source, path: Path) -> Path:
    """``src`` as a labelled set without clean maps (noisy maps, boxes, truths), atomically.

    Parameters
    ----------
    src : Source
    path : Path

    Returns
    -------
    Path
    """
    a = src.attrs
    attrs = DatasetAttrs(source=a.source, radar=a.radar, generator=a.generator, backend=a.backend, fidelity=a.fidelity,
                         power_unit=a.power_unit, seed=a.seed,
                         extra={"clean_maps": "hidden (compare report --neural-budgets)", "of": Path(src.path).name})
    with DatasetWriter(path, attrs, src.noisy.shape, velocity_mps=src.velocity_mps, with_clean=False,
                       resume=False) as w:
        for s in range(src.n_sequences):
            boxes = src.boxes[src.boxes[:, Box.SEQUENCE] == s]
            targets = src.targets[src.targets[:, Truth.SEQUENCE] == s]
            for f in range(src.noisy.shape[1]):
                w.write_frame(s, f, src.noisy[s, f], boxes=boxes[boxes[:, Box.FRAME] == f],
                              targets=targets[targets[:, Truth.FRAME] == f])
        return w.commit()


def denoiser_source(srcs: dict[str, Source], name: str | None) -> Source:
    """The simulated source whose (noisy, clean) pairs train the targets' denoiser.

    Parameters
    ----------
    srcs : dict of str to Source
        The report's sources.
    name : str or None
        The one asked for; None: ``fast-streets`` where present, else the first
        simulated source with clean maps.

    Returns
    -------
    Source

    Raises
    ------
    ReportError
        ``name`` is not a source with clean maps, or no source qualifies.
    """
    if name is not None:
        if name not in srcs or srcs[name].clean is None:
            raise ReportError(f"neural_denoiser_source: {name!r} is not a source with clean maps (sources: "
                              f"{', '.join(srcs)})")
        return srcs[name]
    for cand in ("fast-streets", *srcs):
        s = srcs.get(cand)
        if s is not None and s.clean is not None and s.attrs.source == "simulated":
            return s
    raise ReportError("neural_budgets: no simulated source with clean maps to train the targets' denoiser on")


def neural_budget_jobs(out: Path, srcs: dict[str, Source], tst: Source, test_train: Source, st, log,
                       ) -> tuple[list, dict]:
    """Make (or reuse) the "neural from k" sets and return their detector jobs.

    Parameters
    ----------
    out : Path
        The report's folder (the work goes under ``out/neural_budget``).
    srcs : dict of str to Source
        The report's sources (the denoiser's pairs come from one of them).
    tst : Source
        The test source.
    test_train : Source
        Its training part (budget k: the first k of `budget_order`).
    st : compare.report.ReportSettings
        ``neural_budgets``, ``neural_iterations``, ``neural_checkpoint``,
        ``neural_sequences``, ``neural_denoiser_source``, ``neural_noise``, ``device``, ``quick``.
    log : callable

    Returns
    -------
    jobs : list of (name, Source, None, what)
        `compare.report`'s detector jobs, ``what`` holding ``neural_budget``.
    cost : dict
        Seconds of the denoiser, each fine-tune and each sampling, and what was made.
    """
    from neural_gen.checkpoint import default_checkpoint, load_config
    from neural_gen.denoiser import DenoiserSettings, train_on_dataset
    from neural_gen.sample import sample
    from neural_gen.train import LOSS_WEIGHTS, Trainer, TrainSettings, denoised_target

    work = out / "neural_budget"
    work.mkdir(parents=True, exist_ok=True)
    pretrained = Path(st.neural_checkpoint) if st.neural_checkpoint else default_checkpoint()
    base = load_config(pretrained)
    cost: dict = {"checkpoint": str(pretrained), "iterations": st.neural_iterations, "noise": st.neural_noise,
                  "budgets": {}}
    made = _Ledger(work / "cost.json")
    # the denoiser that makes every budget's targets, trained once on simulated pairs
    den_src = denoiser_source(srcs, st.neural_denoiser_source)
    den = work / "denoiser"
    if not (den / "config.json").is_file():
        log(f"neural from k: training the targets' denoiser on {den_src.name}'s pairs")
        t0 = time.perf_counter()
        train_on_dataset([den_src.path], den, DenoiserSettings(epochs=1 if st.quick else 4, width=st.width), seed=0,
                         device=st.device, log=lambda *_: None)
        made.record("denoiser", time.perf_counter() - t0)
    cost["denoiser"] = {"source": den_src.name, "seconds": made.seconds("denoiser")}
    n_sample = st.neural_sequences or max((s.n_sequences for s in srcs.values()), default=100)
    order = budget_order(test_train.n_sequences)
    jobs = []
    for k in st.neural_budgets:
        kdir = work / f"k{k}"
        kdir.mkdir(exist_ok=True)
        measured = kdir / "measured.h5"
        if not measured.exists():
            write_measured(test_train.subset(np.sort(order[:k])), measured)
        run = kdir / "run"
        t0 = time.perf_counter()
        # the conditioning: the pretrained checkpoint's (the Trainer keeps it when none is given)
        settings = TrainSettings(recipe=base["recipe"], architecture=base.get("architecture", "paper"),
                                 width=base["width"], frames_out=base["frames_out"],
                                 iterations=st.neural_iterations, seed=k,
                                 checkpoint_every=max(1, min(500, st.neural_iterations)),
                                 preview_every=10**9, device=st.device,
                                 # the pretrained recipe's loss weights (absent: the defaults)
                                 **{w: base["settings"][w] for w in LOSS_WEIGHTS if w in base["settings"]})
        done = (run / "checkpoint" / "config.json").is_file()
        if not done or load_config(run / "checkpoint")["iteration"] < st.neural_iterations:
            log(f"neural from {k}: fine-tuning {pretrained.name} on {k} sequences ({st.neural_iterations} iterations)")
            Trainer([], run, settings, resume=done, init=None if done else pretrained, measured=[measured],
                    denoiser=den, log=lambda *_: None).run()
        tuned = time.perf_counter() - t0
        # the k sequences' own scene (one sequence's per generated sequence), their
        # object-free bins, or the simulator's empty maps: each kept in its own file
        noise = {"scene": f"scene:{denoised_target(run, 0, measured)}", "object-free": f"object-free:{measured}",
                 "simulated": "simulated"}[st.neural_noise]
        own = st.neural_noise == "object-free"  # the name of the files before the scene step
        neural = kdir / ("neural.h5" if own else f"neural-{st.neural_noise}.h5")
        piece = f"sample k{k}" + ("" if own else f" {st.neural_noise}")
        if not neural.exists():
            t0 = time.perf_counter()
            sample(run / "checkpoint", n_sample, neural, noise=noise,
                   noise_per="set" if st.neural_noise == "simulated" else "sequence", seed=k, device=st.device,
                   log=lambda *_: None)
            made.record(piece, time.perf_counter() - t0)
        cfg = load_config(run / "checkpoint")
        cost["budgets"][k] = {"fine_tune_seconds": float(cfg["train_seconds"]), "wall_seconds": tuned,
                              "sample_seconds": made.seconds(piece), "sequences": n_sample,
                              "iterations": int(cfg["iteration"])}
        src = load_source(f"neural from {k}", neural)
        jobs.append((f"neural from {k}", src, None, {"neural_budget": k, "source": source_identity(neural)}))
    return jobs, cost
