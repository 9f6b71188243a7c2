"""``neural-gen``: train the Generator-Predictor, sample datasets from it.

    neural-gen train --data SIM.h5 [--data MORE.h5 ...] --out RUN_DIR [--recipe paper|paired]
                     [--architecture paper|sequence] [--iterations N] [--batch B] [--resume]
                     [--init CHECKPOINT] [--seed S] [--measured LABELLED.h5 --denoiser DENOISER]
    neural-gen train-denoiser --data SIM.h5 -o DENOISER [--epochs 8]
    neural-gen denoise --denoiser DENOISER --data LABELLED.h5 -o LABELLED.denoised.h5
    neural-gen sample [--checkpoint RUN_DIR/checkpoint] --n N -o OUT.h5 [--boxes random|BOXES.h5]
                      [--noise simulated|EMPTY.h5|object-free:LABELLED.h5|scene:DENOISED.h5|front-ends:CONFIG.yaml]
                      [--noise-per set|sequence] [--seed S] [--batch B]
    neural-gen evaluate --checkpoint RUN_DIR/checkpoint [--checkpoint ...] --data HELDOUT.h5 -o DIR
                        [--train TRAIN.h5]

Errors (bad input, a missing or unsafe checkpoint, mixed radars) print one line naming
the option and exit with status 2, having written nothing.
"""

from __future__ import annotations

import argparse
import re
import sys

from . import __version__
from .conditioning import CONDITIONINGS

#: the ``--help`` description: plain text (the module docstring's first line has markup)
DESCRIPTION = "neural-gen: train the Generator-Predictor, sample datasets from it."


#: per command, the library's parameter names and the flags that give them: library errors
#: name the parameter first (``recipe must be one of ...``), this CLI shows the flag instead
FLAGS = {
    "train": {"data": "--data", "paths": "--data", "out_dir": "--out", "recipe": "--recipe", "width": "--width",
              "iterations": "--iterations", "batch": "--batch", "resume": "--resume", "init": "--init",
              "checkpoint_every": "--checkpoint-every", "preview_every": "--preview-every",
              "foreground_weight": "--foreground-weight", "l1_weight": "--l1-weight", "train": "--train",
              "predictor_on_generated": "--predictor-on-generated", "seed": "--seed",
              "architecture": "--architecture", "peak_weight": "--peak-weight", "level_weight": "--level-weight",
              "profile_weight": "--profile-weight",
              "extent_weight": "--extent-weight", "measured": "--measured", "denoiser": "--denoiser"},
    "sample": {"checkpoint": "--checkpoint", "n": "--n", "out": "-o", "boxes": "--boxes", "noise": "--noise",
               "batch": "--batch", "noise_per": "--noise-per", "noise_draws": "--noise-draws"},
    "train-denoiser": {"paths": "--data", "data": "--data", "out": "-o"},
    "denoise": {"denoiser": "--denoiser", "source": "--data", "data": "--data", "out": "-o"},
    "evaluate": {"heldout": "--data", "out_dir": "-o", "train": "--train"},
}


def in_flag_terms(command: str, message: str) -> str:
    """A library error's leading parameter name (``name:`` or ``name must``) as the command's flag."""
    m = re.match(r"([a-z_][a-z0-9_]*)(?=: | must )", message)
    flag = FLAGS.get(command, {}).get(m.group(1)) if m else None
    return message if flag is None else flag + message[m.end():]


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _train(args) -> int:
    from .train import Trainer, TrainSettings

    # no --conditioning: the Trainer keeps a resumed run's own, a fine-tune its checkpoint's
    settings = TrainSettings(recipe=args.recipe, conditioning=args.conditioning, width=args.width,
                             iterations=args.iterations, batch=args.batch, seed=args.seed, mirror=not args.no_mirror,
                             combine=args.combine, checkpoint_every=args.checkpoint_every,
                             preview_every=args.preview_every, device=args.device,
                             time_limit_min=args.time_limit_min, foreground_weight=args.foreground_weight,
                             l1_weight=args.l1_weight, train=args.train,
                             predictor_on_generated=args.predictor_on_generated, architecture=args.architecture,
                             peak_weight=args.peak_weight, level_weight=args.level_weight,
                             profile_weight=args.profile_weight, extent_weight=args.extent_weight)
    trainer = Trainer(args.data or [], args.out, settings, resume=args.resume, init=args.init,
                      measured=args.measured or [], denoiser=args.denoiser, log=print)
    every = max(1, settings.iterations // 50)

    def progress(it, total, losses):
        if it % every == 0 or it == total:
            d, g, l1, p = losses
            if settings.train == "predictor":
                print(f"iteration {it}/{total}: predictor {p:.5f}", flush=True)
                return
            extra = f" L1 {l1:.4f}" if settings.recipe == "paired" else ""
            extra += "" if settings.architecture == "sequence" else f" predictor {p:.5f}"
            print(f"iteration {it}/{total}: D {d:.4f} G {g:.4f}{extra}", flush=True)

    ckpt = trainer.run(progress=progress)
    print(f"checkpoint: {ckpt} ({trainer.iteration} iterations, {trainer.seconds:.0f} s)")
    return 0


def _sample(args) -> int:
    from .checkpoint import default_checkpoint
    from .sample import sample

    sample(args.checkpoint or default_checkpoint(), args.n, args.out, boxes=args.boxes, noise=args.noise,
           seed=args.seed, batch=args.batch, device=args.device, overwrite=args.overwrite, noise_per=args.noise_per,
           noise_draws=args.noise_draws)
    return 0


def _train_denoiser(args) -> int:
    from .denoiser import DenoiserSettings, train_on_dataset

    settings = DenoiserSettings(epochs=args.epochs, width=args.width)
    train_on_dataset(args.data, args.out, settings, seed=args.seed, device=args.device)
    return 0


def _denoise(args) -> int:
    from pathlib import Path

    from .denoiser import denoise_dataset

    if Path(args.out).exists() and not args.overwrite:
        raise FileExistsError(f"out: {args.out} exists (--overwrite replaces it)")
    denoise_dataset(args.denoiser, args.data, args.out, device=args.device)
    return 0


def _evaluate(args) -> int:
    from .evaluate import evaluate

    evaluate(args.checkpoint, args.data, args.out, train=args.train, max_sequences=args.max_sequences,
             device=args.device)
    print(f"wrote {args.out}/report.md")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``neural-gen`` argument parser (``train``, ``sample``, ``evaluate``)."""
    ap = argparse.ArgumentParser(prog="neural-gen", description=DESCRIPTION)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train generator and predictor on datasets with clean maps and boxes")
    t.add_argument("--data", action="append", help="a dataset (repeat for more; one radar); one without clean maps "
                                                   "is learnt as --measured")
    t.add_argument("--measured", action="append",
                   help="a labelled set learnt without its clean maps (never read): its targets are the --denoiser's "
                        "output (repeat for more)")
    t.add_argument("--denoiser", help="a denoiser folder (neural-gen train-denoiser) for --measured sets")
    t.add_argument("--out", required=True, help="run directory (checkpoint/, sample grids, losses.png)")
    t.add_argument("--recipe", default="paper", choices=("paper", "paired"))
    t.add_argument("--conditioning", default=None, choices=CONDITIONINGS,
                   help="box-map input (default: the --resume'd run's or the --init checkpoint's, else paper for "
                        "--recipe paper and centre for paired; class: the objects' class and direction, centre: "
                        "class with each object's Doppler centre marked)")
    t.add_argument("--width", type=float, default=1.0, help="channel multiplier of every network (default 1)")
    t.add_argument("--iterations", type=_positive_int, default=1000)
    t.add_argument("--batch", type=_positive_int, default=16)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--resume", action="store_true", help="continue the run in --out")
    t.add_argument("--init", help="start from this checkpoint's weights (fine-tuning)")
    t.add_argument("--no-mirror", action="store_true", help="no velocity-mirroring augmentation")
    t.add_argument("--combine", type=float, default=0.25,
                   help="probability of adding a second frame's objects (default 0.25)")
    t.add_argument("--checkpoint-every", type=_positive_int, default=500)
    t.add_argument("--preview-every", type=_positive_int, default=500)
    t.add_argument("--device", default="auto", help="auto (CUDA when present), cpu or cuda")
    t.add_argument("--foreground-weight", type=float, default=None,
                   help="extra weight of above-floor bins in the L1 and predictor losses (default: 0 paper, 20 paired)")
    t.add_argument("--l1-weight", type=float, default=100.0,
                   help="weight of the paired recipe's L1 term against the adversarial one (default 100, pix2pix's)")
    t.add_argument("--train", default="all", choices=("all", "predictor"),
                   help="all networks (default), or the predictor alone (fine-tuning a pretrained checkpoint's "
                        "predictor on its generator's frames: with --init)")
    t.add_argument("--predictor-on-generated", type=float, default=0.0,
                   help="probability that a predictor input is the generator's frame for the window's boxes "
                        "instead of the simulator's (default 0, the paper's)")
    t.add_argument("--architecture", default="paper", choices=("paper", "frames", "sequence"),
                   help="paper (default: generator of frame t -> predictor of t..t+4), frames (the generator of "
                        "every frame from its own box map) or sequence (one generator of the five frames from "
                        "every frame's box map)")
    t.add_argument("--peak-weight", type=float, default=0.0,
                   help="weight, relative to --l1-weight, of the L1 between 4 x 4 max-pooled maps (paired; "
                        "default 0)")
    t.add_argument("--level-weight", type=float, default=0.0,
                   help="weight, relative to --l1-weight, of the distance between the generated and true levels "
                        "inside each class's boxes, wherever in the box they are (paired; default 0)")
    t.add_argument("--profile-weight", type=float, default=0.0,
                   help="weight, relative to --l1-weight, of the same distance between the generated and true "
                        "Doppler and range profiles inside each class's boxes (paired; default 0)")
    t.add_argument("--extent-weight", type=float, default=0.0,
                   help="weight, relative to --l1-weight, of the difference between the generated and true extents "
                        "(Doppler rows, range columns within 20 dB of each box's true peak, counted softly; paired; "
                        "default 0)")
    t.add_argument("--time-limit-min", type=float, default=None,
                   help="stop with a checkpoint after this many minutes (resume later with --resume)")
    t.set_defaults(func=_train)
    s = sub.add_parser("sample", help="generate a dataset of 5-frame sequences")
    s.add_argument("--checkpoint", help="a checkpoint directory (RUN_DIR/checkpoint); default: the shipped one")
    s.add_argument("--n", type=int, required=True, help="sequences to generate (>= 1)")
    s.add_argument("-o", "--out", required=True, help="output dataset (.h5)")
    s.add_argument("--boxes", default="random", help="random (default) or a dataset whose first frames' boxes to use")
    s.add_argument("--noise", default="simulated",
                   help="simulated (default: 50 empty maps rendered by fmcw-sim), a dataset of empty maps, "
                        "object-free:LABELLED.h5 (its bins outside the boxes), scene:DENOISED.h5 (the same, and the "
                        "clean maps keep its clean maps' background: a measured set's from neural-gen denoise) or "
                        "front-ends:CONFIG.yaml (empty maps of front ends drawn from a dataset config, one per "
                        "sequence)")
    s.add_argument("--noise-per", default="set", choices=("set", "sequence"),
                   help="a noise dataset's maps pooled (set, the paper's) or one of its sequences per generated one")
    s.add_argument("--noise-draws", type=_positive_int, default=32,
                   help="front ends drawn for --noise front-ends:CONFIG (default 32)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--batch", type=_positive_int, default=64)
    s.add_argument("--overwrite", action="store_true")
    s.add_argument("--device", default="auto")
    s.set_defaults(func=_sample)
    d = sub.add_parser("train-denoiser", help="train the paper's 3-CAE denoiser on simulated (noisy, clean) pairs "
                                              "(it makes the clean targets of --measured sets)")
    d.add_argument("--data", action="append", required=True, help="a dataset with clean maps (repeat for more)")
    d.add_argument("-o", "--out", required=True, help="the denoiser's folder (config.json, denoiser.safetensors)")
    d.add_argument("--epochs", type=_positive_int, default=8)
    d.add_argument("--width", type=float, default=1.0)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--device", default="cpu")
    d.set_defaults(func=_train_denoiser)
    n = sub.add_parser("denoise", help="a labelled set's copy whose clean maps are the denoiser's output (its clean "
                                       "maps never read): a measured set's targets, and its scene for sample "
                                       "--noise scene:")
    n.add_argument("--denoiser", required=True, help="a denoiser folder (neural-gen train-denoiser)")
    n.add_argument("--data", required=True, help="a labelled dataset (boxes; an import-rd import, for example)")
    n.add_argument("-o", "--out", required=True, help="the dataset to write (.h5)")
    n.add_argument("--overwrite", action="store_true")
    n.add_argument("--device", default="cpu")
    n.set_defaults(func=_denoise)
    e = sub.add_parser("evaluate", help="compare generated frames with held-out simulated ones")
    e.add_argument("--checkpoint", action="append", required=True, help="a checkpoint (repeat to compare several)")
    e.add_argument("--data", required=True, help="held-out simulated dataset (clean maps, boxes)")
    e.add_argument("-o", "--out", required=True, help="report directory (report.md, metrics.json, PNGs)")
    e.add_argument("--train", help="the training dataset, for the memorisation check")
    e.add_argument("--max-sequences", type=_positive_int, default=200)
    e.add_argument("--device", default="auto")
    e.set_defaults(func=_evaluate)
    return ap


def main(argv=None) -> int:
    """Run ``neural-gen`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status
    (2 for a bad input, with the error in flag terms on stderr)."""
    args = build_parser().parse_args(argv)
    from fmcw_sim.dataset import DatasetError

    from .checkpoint import CheckpointError
    from .data import DataError
    from .evaluate import EvaluateError
    from .sample import SampleError

    try:
        return args.func(args)
    except (CheckpointError, DataError, SampleError, EvaluateError, DatasetError, FileExistsError,
            ValueError) as exc:
        print(f"neural-gen {args.command}: error: {in_flag_terms(args.command, str(exc))}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
