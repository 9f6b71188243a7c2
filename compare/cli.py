"""``compare``: the command line of the comparison (``compare report``, ``compare realism``).

Every input is checked before any training starts; errors name the flag and the source.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from fmcw_sim import __version__  # one distribution (fmcw-synth): one version for the three packages

from .sources import ReportError

#: the ``--help`` description: plain text (the module docstring's first line has markup)
DESCRIPTION = "compare: the command line of the comparison (compare report, compare realism)."


#: the library's parameter names and the flags that give them: library errors name the
#: parameter first (``seeds must be >= 1``, ``test NAME=PATH: ...``), this CLI shows the flag
FLAGS = {"sources": "--source", "test": "--test", "measured": "--measured", "budgets": "--budgets",
         "seeds": "--seeds", "steps": "--steps", "iou": "--iou", "n_boot": "--bootstrap",
         "input_normalisation": "--normalise", "span_db": "--span-db", "neural_budgets": "--neural-budgets",
         "neural_iterations": "--neural-iterations", "neural_checkpoint": "--neural-checkpoint",
         "neural_noise": "--neural-noise"}


def in_flag_terms(message: str) -> str:
    """A library error's leading parameter name (``name:``, ``name must``, ``name NAME=PATH: ...``,
    ``name 50: ...``) as the CLI's flag."""
    m = re.match(r"([a-z_][a-z0-9_]*)(?=: | must | \S+: | \S+=)", message)
    flag = FLAGS.get(m.group(1)) if m else None
    return message if flag is None else flag + message[m.end():]


def _named(value: str, flag: str) -> tuple[str, str]:
    name, sep, path = value.partition("=")
    if not sep or not name or not path:
        raise ReportError(f"{flag} {value!r}: give NAME=PATH")
    return name, path


def _budgets(text: str, flag: str = "--budgets") -> tuple[int, ...]:
    try:
        out = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ReportError(f"{flag} {text!r}: comma-separated positive integers") from None
    if not out or min(out) < 1:
        raise ReportError(f"{flag} {text!r}: comma-separated positive integers")
    return out


def build_parser() -> argparse.ArgumentParser:
    """The ``compare`` argument parser: ``report`` and ``realism``, with ``--version``."""
    p = argparse.ArgumentParser(prog="compare", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("report", help="train detectors on every source and budget; write the cost/quality report")
    r.add_argument("--source", action="append", default=[], metavar="NAME=PATH",
                   help="a dataset to train a detector on (repeatable); none: the built-in default set")
    r.add_argument("--test", metavar="NAME=PATH", help="the labelled source the detectors are tested on (its "
                   "held-out part) and whose training part gives the budget curve; required with --source")
    r.add_argument("--budgets", help="training sequences of the test source, comma-separated "
                   "(default 10,20,40,80,100,200,400,1000, with --reference streets ...,400,800; --quick 2,5)")
    r.add_argument("--seeds", type=int, help="seeds per detector (default 3; --quick 2)")
    r.add_argument("--steps", type=int, help="optimiser steps per detector (default 300; --quick 20)")
    r.add_argument("--iou", type=float, default=0.25, help="IoU of a hit (default 0.25)")
    r.add_argument("--normalise", choices=("range", "floor"), default="range",
                   help="the detector's input: range, the maps in the fixed dynamic range (the paper's, default); "
                        "floor, each map first shifted so that its noise floor (median) sits at the test source's")
    r.add_argument("--bootstrap", type=int, metavar="N",
                   help="bootstrap resamples of the held-out sequences behind every interval (default 1000; "
                        "--quick 200)")
    r.add_argument("--test-fraction", type=float, default=0.2, help="held-out share of the test source")
    r.add_argument("--span-db", type=float,
                   help="the dynamic range every map is read in: this many dB below the test source's training "
                        "peak (default 80 with the streets reference, which brings most of its drawn noise floors "
                        "into the window, as measured maps have them; 60, the paper's, otherwise)")
    r.add_argument("--quick", action="store_true", help="the whole default on tiny sizes (a few minutes)")
    r.add_argument("--reference", choices=("streets", "one-place"),
                   help="the default set's reference (without --source): drawn streets (100 places, a front end "
                        "per sequence; default), which adds the fast-streets training set, or one place (concrete "
                        "ground, a wall, one front end: the reference before 0.8)")
    r.add_argument("--neural-budgets", help="budgets k of the \"neural from k\" curve, comma-separated (e.g. "
                   "10,40,200): the generator fine-tuned on k sequences of the test source's training part, its "
                   "clean maps hidden, sampled and a detector trained on the samples (default: none; its own time, "
                   "about --neural-iterations x 0.6 s a budget on 2 CPU cores)")
    r.add_argument("--neural-iterations", type=int,
                   help="fine-tuning iterations per neural budget (default 1000; --quick 3)")
    r.add_argument("--neural-checkpoint", help="the simulator-pretrained checkpoint fine-tuned for --neural-budgets "
                   "(default: the shipped one)")
    # the choices are compare.report.NEURAL_NOISES (not imported here: the parser stays light; tested)
    r.add_argument("--neural-noise", choices=("scene", "object-free", "simulated"), default="scene",
                   help="the noise step of --neural-budgets: the k sequences' own scene (default: their object-free "
                        "bins into the noisy maps, the same bins of their denoised targets into the clean ones), "
                        "their object-free bins alone (the paper's step) or the simulator's empty maps (as the "
                        "report's neural set)")
    r.add_argument("--device", default="auto", help="auto | cpu | cuda")
    r.add_argument("-o", "--out", required=True, help="output folder (report.md, report.html, results.json, PNGs)")
    r.set_defaults(func=_report)

    z = sub.add_parser("realism", help="label-free checks of sources against measured maps without boxes")
    z.add_argument("--measured", required=True, metavar="NAME=PATH", help="measured maps (fmcw-sim import-adc)")
    z.add_argument("--source", action="append", default=[], required=True, metavar="NAME=PATH",
                   help="a source to check (repeatable), e.g. simulated at the measured radar's preset")
    z.add_argument("--moving-mps", type=float, default=1.0, help="bins faster than this place the noise floor")
    z.add_argument("-o", "--out", required=True, help="output folder (realism.md, realism.json, realism.png)")
    z.set_defaults(func=_realism)
    return p


def _realism(args) -> int:
    from .realism import run_realism

    out = Path(args.out)
    if (out / "realism.md").exists():
        raise ReportError(f"-o {out}: holds a realism report already; give a new folder")
    sources = dict(_named(v, "--source") for v in args.source)
    run_realism(_named(args.measured, "--measured"), sources, out, moving_mps=args.moving_mps)
    print(f"wrote {out / 'realism.md'}")
    return 0


def _report(args) -> int:
    from .report import DEFAULT_BUDGETS, ReportSettings, run_report

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ReportError(f"-o {out}: exists and is not a folder")
    if (out / "report.md").exists():
        raise ReportError(f"-o {out}: holds a report already; give a new folder")
    sources = dict(_named(v, "--source") for v in args.source)
    if len(sources) != len(args.source):
        raise ReportError("--source: every NAME must differ")
    if sources and args.reference is not None:
        raise ReportError("--reference chooses the default set's reference; with --source give --test instead")
    if sources and not args.test:
        raise ReportError("--test NAME=PATH is required with --source (the labelled source to test on)")
    quick = args.quick
    device = args.device
    if device == "auto":
        import torch

        device = "cuda" if torch.cuda.is_available() else "cpu"
    from .defaults import BUDGETS_STREETS, SPAN_DB, SPAN_DB_STREETS

    streets = not sources and (args.reference or "streets") == "streets"
    default_budgets = BUDGETS_STREETS if streets else DEFAULT_BUDGETS
    span_db = (SPAN_DB_STREETS if streets else SPAN_DB) if args.span_db is None else args.span_db
    st = ReportSettings(budgets=_budgets(args.budgets) if args.budgets else ((2, 5) if quick else default_budgets),
                        seeds=(2 if quick else 3) if args.seeds is None else args.seeds,
                        steps=(20 if quick else 300) if args.steps is None else args.steps,
                        iou=args.iou, test_fraction=args.test_fraction, device=device, quick=quick,
                        feature_epochs=1 if quick else 4, history=50 if quick else 200,
                        n_boot=(200 if quick else 1000) if args.bootstrap is None else args.bootstrap,
                        input_normalisation=args.normalise, span_db=span_db,
                        neural_budgets=_budgets(args.neural_budgets, "--neural-budgets") if args.neural_budgets else (),
                        neural_iterations=(3 if quick else 1000) if args.neural_iterations is None
                        else args.neural_iterations, neural_checkpoint=args.neural_checkpoint,
                        neural_noise=args.neural_noise)
    notes = []
    if sources:
        test = _named(args.test, "--test")
        for name, path in [*sources.items(), test]:  # fail on a missing path before anything else
            if not Path(path).exists():
                raise ReportError(f"{'--test' if (name, path) == test else '--source'} {name}={path}: no such file")
    else:
        if args.test:
            raise ReportError("--test needs --source (without --source the default set brings its own test source)")
        from .defaults import build

        sources, test, notes = build(out / "data", quick=quick, world="streets" if streets else "one-place")
    run_report(sources, test, out, st, notes=notes)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``compare`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status
    (2 for a bad input, with the error in flag terms on stderr)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ReportError, FileExistsError) as exc:
        print(f"compare: error: {in_flag_terms(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("compare: interrupted; the rendered data sets are kept (rerun to reuse them)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
