"""``fmcw-sim``: command-line interface. Each command is one library call."""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from pathlib import Path

from ._src import __version__
from ._src.errors import ConfigError, FmcwSimError

#: the same choices as the files' ``fidelity`` and ``backend`` keys (``raytrace`` as a
#: fidelity is the deprecated spelling of ``--backend raytrace --fidelity chirp``)
FIDELITY_CHOICES = ("rd-direct", "frame", "chirp", "sample", "auto", "raytrace")
BACKEND_CHOICES = ("auto", "analytic", "raytrace")


def _out_path(value: str, suffixes: tuple[str, ...], flag: str) -> Path:
    p = Path(value)
    if p.suffix.lower() not in suffixes:
        raise ConfigError(flag, f"{value!r} must end in {' or '.join(suffixes)}")
    if p.exists() and p.is_dir():
        raise ConfigError(flag, f"{value!r} is a directory")
    return p


def _render(args) -> int:
    from ._src.jobs import render_to_file
    from ._src.scene import load_scene

    out = _out_path(args.output, (".h5", ".hdf5"), "-o/--output")
    preview = _out_path(args.preview, (".png", ".gif"), "--preview") if args.preview else None
    scene = load_scene(args.scene).with_overrides(frames=args.frames, seed=args.seed, fidelity=args.fidelity,
                                                  backend=args.backend)
    path = render_to_file(scene, out, with_adc=args.adc, preview=preview, progress=not args.no_progress,
                          resume=not args.no_resume)
    print(f"wrote {path}" + (f" and {preview}" if preview else ""))
    return 0


def _render_dataset(args) -> int:
    from ._src.jobs import render_dataset_to_file
    from ._src.randomize import load_dataset_config, with_overrides

    if args.workers < 1:
        raise ConfigError("--workers", f"must be an integer >= 1, got {args.workers}")
    if args.chunk_sequences is not None and args.chunk_sequences < 1:
        raise ConfigError("--chunk-sequences", f"must be an integer >= 1, got {args.chunk_sequences}")
    from ._src.integrity import is_url

    p = args.output if is_url(args.output) else Path(args.output)  # an fsspec URL (s3://bucket/x.zarr) stays as written
    zarr_out = args.output.rstrip("/").lower().endswith(".zarr")
    if not zarr_out:
        out = _out_path(args.output, (".h5", ".hdf5", ".zarr"), "-o/--output")
        if args.workers > 1 or args.scheduler:
            raise ConfigError("-o/--output", f"{args.output!r}: --workers > 1 and --scheduler write a Zarr store "
                              "(the workers write their own chunks); give a path ending in .zarr (fmcw-sim convert "
                              "makes one .h5 file of it)")
    preview = _out_path(args.preview, (".png", ".gif"), "--preview") if args.preview else None
    config = with_overrides(load_dataset_config(args.config), n_sequences=args.n_sequences, frames=args.frames,
                            seed=args.seed, fidelity=args.fidelity, backend=args.backend)
    if zarr_out:
        from ._src.parallel import render_dataset_parallel

        try:
            path = render_dataset_parallel(config, p, workers=args.workers, scheduler=args.scheduler,
                                           with_adc=args.adc, chunk_sequences=args.chunk_sequences,
                                           overwrite=args.overwrite, preview=preview, progress=not args.no_progress)
        except ConfigError as exc:  # the library names its argument; the CLI names its flag
            flag = {"workers": "--workers", "scheduler": "--scheduler", "chunk_sequences": "--chunk-sequences",
                    "output": "-o/--output"}.get(exc.field)
            if flag is None:
                raise
            raise ConfigError(flag, exc.message) from None
    else:
        path = render_dataset_to_file(config, out, with_adc=args.adc, preview=preview, progress=not args.no_progress,
                                      resume=not args.no_resume, overwrite=args.overwrite)
    print(f"wrote {path}" + (f" and {preview}" if preview else ""))
    return 0


def _convert(args) -> int:
    from ._src.store import convert_dataset

    from ._src.integrity import is_url

    url = is_url(args.output)
    dst = _out_path(args.output, (".h5", ".hdf5", ".zarr"), "OUTPUT") if not args.output.lower().endswith(".zarr") \
        else (args.output if url else Path(args.output))
    if args.dataset == args.output or (not url and not is_url(args.dataset)
                                       and Path(args.dataset).resolve() == Path(dst).resolve()):
        raise ConfigError("OUTPUT", "is the input itself; give another path")
    path = convert_dataset(args.dataset, dst, chunk_sequences=args.chunk_sequences, overwrite=args.overwrite)
    print(f"wrote {path}")
    return 0


def _verify(args) -> int:
    from ._src.store import verify_dataset

    report = verify_dataset(args.dataset)
    print(report.summary())
    return 0 if report.ok else 1


DATASET_SUFFIXES = (".h5", ".hdf5", ".zarr")


def _dataset_info(path: str) -> int:
    from ._src.dataset import open_dataset

    with open_dataset(path) as ds:
        a = ds.attrs
        print(f"dataset {path}: {ds.n_sequences} sequences x {ds.n_frames} frames of {ds.map_shape[0]} x "
              f"{ds.map_shape[1]} maps ({a.power_unit}), format_version {a.format_version}")
        print(f"storage {ds.storage}; source {a.source}, backend {a.backend}, fidelity {a.fidelity}, seed {a.seed}, "
              f"generator "
              f"{a.generator!r}, version {a.version}")
        print(f"cost: {a.seconds_per_frame * 1e3:.3g} ms per frame ({a.render_seconds:.3g} s in all, start-up "
              f"{a.startup_seconds:.3g} s) on {a.cost_device or 'an unrecorded device'}")
        print(f"labels: {len(ds.boxes)} boxes, {len(ds.targets)} truth rows; classes {', '.join(ds.classes)}; "
              f"clean maps {'yes' if ds.rd_clean_db is not None else 'no'}, IF cubes "
              f"{'yes' if ds.adc is not None else 'no'}")
        if ds.sequence_fields():
            print(f"per-sequence metadata: {', '.join(ds.sequence_fields())}")
        for k, v in a.extra.items():
            print(f"  {k}: {v}")
    return 0


#: keys only a dataset config has (a scene has none of them)
_CONFIG_KEYS = {"n_sequences", "objects", "class_mix", "start_range_m", "azimuth_deg", "front_end",
                "sequences_per_place"}


def _is_dataset_config(path: str) -> bool:
    """Whether a YAML file is a dataset config (it has a key only those have) rather than a scene."""
    from ._src.scene import parse_yaml, read_text_limited

    data = parse_yaml(read_text_limited(Path(path), "scene file"), source=path)
    return isinstance(data, dict) and bool(_CONFIG_KEYS & set(data))


def _config_info(path: str) -> int:
    """``fmcw-sim info CONFIG``: sequences, places, front ends, and what the first sequence resolves to."""
    from ._src.places import EnvironmentDist
    from ._src.randomize import load_dataset_config
    from ._src.resolution import resolve

    cfg = load_dataset_config(path)
    print(f"dataset config {path}: {cfg.n_sequences} sequences x {cfg.frames} frames, seed {cfg.seed}, "
          f"fidelity {cfg.fidelity}, backend {cfg.backend}, {cfg.objects.min}-{cfg.objects.max} objects a sequence")
    env = cfg.environment
    if env is None:
        print("places: free space (no environment)")
    elif isinstance(env, EnvironmentDist) and cfg.n_places > 1:
        print(f"places: {cfg.n_places} distinct places drawn (one per {cfg.sequences_per_place} sequence"
              f"{'s' if cfg.sequences_per_place > 1 else ''}; place p from seed {cfg.seed} and p alone)")
    else:
        print("places: one (every sequence in the same environment)")
    if cfg.front_end is not None:
        drawn = [k for k in type(cfg.front_end).model_fields if getattr(cfg.front_end, k) is not None]
        print(f"front end: drawn per sequence ({', '.join(drawn)})")
    first = cfg.sequence_scene(0)
    res = resolve(first)
    print(f"sequence 0: {len(first.targets)} targets, backend {res.backend} ({res.backend_reason}), level "
          f"{res.level} ({res.level_reason})")
    if first.environment is not None:
        e = first.environment
        parts = ([f"ground ({e.ground.material})"] if e.ground else []) + [
            f"{len(getattr(e, k))} {k}" for k in ("walls", "boxes", "cylinders", "meshes") if getattr(e, k)]
        print(f"sequence 0's place: {', '.join(parts) or 'nothing'}")
    return 0


def _info(args) -> int:
    from ._src.prediction import predict_errors
    from ._src.resolution import resolve
    from ._src.scene import load_scene, scene_warnings

    if Path(args.scene).suffix.lower() in DATASET_SUFFIXES:
        return _dataset_info(args.scene)
    if _is_dataset_config(args.scene):
        return _config_info(args.scene)
    scene = load_scene(args.scene)
    radar = scene.radar
    print(f"scene {args.scene}: {scene.frames} frames, seed {scene.seed}, backend {scene.backend}, "
          f"fidelity {scene.fidelity}, {len(scene.targets)} targets")
    print("radar derived quantities:")
    for name, value in radar.derived().items():
        print(f"  {name:26s} {value:.6g}")
    res = resolve(scene)
    print(f"backend: {scene.backend} -> {res.backend} ({res.backend_reason})")
    print(f"fidelity: {scene.fidelity} -> {res.level} ({res.level_reason})")
    env = scene.environment
    if res.backend == "raytrace":
        rt = scene.raytrace
        parts = [] if env is None else ([f"ground ({env.ground.material})"] if env.ground else []) + [
            f"{len(getattr(env, k))} {k}" for k in ("walls", "boxes", "meshes") if getattr(env, k)]
        print(f"environment: {', '.join(parts) or 'free space'}")
        print(f"ray tracing: re-trace every {res.retrace_every_chirps} of {radar.chirps_per_frame} chirps "
              f"({res.retrace_reason}), {rt.extrapolation} extrapolation, max_depth {rt.max_depth}, "
              f"{rt.samples_per_point} rays per scattering point, clutter {'on' if rt.clutter else 'off'}, "
              f"device {rt.device}")
    pred = predict_errors(scene)
    if scene.fidelity != "auto":
        auto, auto_why = pred.pick(scene.tolerance_db)
        print(f"fidelity auto would pick {auto}: {auto_why}")
    what = "direct paths' kinematics" if res.backend == "raytrace" else "kinematics"
    print(f"predicted error on the target region vs sample, from the {what} (dB): "
          + ", ".join(f"{k} {v:.3f}" for k, v in pred.errors_db.items())
          + f"; tolerance_db {scene.tolerance_db:g}")
    for w in scene_warnings(scene):
        print(f"warning: {w}")
    return 0


def _import_adc(args) -> int:
    from ._src.jobs import import_adc_to_file
    from ._src.scene import load_radar

    out = _out_path(args.output, (".h5", ".hdf5"), "-o/--output")
    preview = _out_path(args.preview, (".png", ".gif"), "--preview") if args.preview else None
    try:
        radar = load_radar(args.radar)
    except ConfigError as exc:  # the library names its argument; the CLI names its flag
        raise ConfigError("--radar" if exc.field == "radar" else f"--radar: {exc.field}", exc.message) from None
    try:
        path = import_adc_to_file(args.file, radar, out, codes=args.codes, iq_order=args.iq_order, with_adc=args.adc,
                                  preview=preview, nonfinite=args.nonfinite)
    except ConfigError as exc:  # the library names its argument; the CLI names its flag
        flag = {"codes": "--codes", "iq_order": "--iq-order", "nonfinite": "--nonfinite"}.get(exc.field)
        if flag is None:
            raise
        raise ConfigError(flag, exc.message) from None
    print(f"wrote {path}" + (f" and {preview}" if preview else ""))
    return 0


def _import_rd(args) -> int:
    from ._src.jobs import check_writable
    from ._src.rd_import import import_rd_maps_to_file
    from ._src.scene import load_radar

    out = _out_path(args.output, (".h5", ".hdf5"), "-o/--output")
    try:
        radar = load_radar(args.radar)
    except ConfigError as exc:
        raise ConfigError("--radar" if exc.field == "radar" else f"--radar: {exc.field}", exc.message) from None
    check_writable(out)
    path = import_rd_maps_to_file(args.root, args.layout, radar, out, frames=args.frames, values=args.values,
                                  power_unit=args.power_unit, flip_doppler=args.flip_doppler)
    print(f"wrote {path}")
    return 0


def _preview(args) -> int:
    from ._src.jobs import write_preview

    png = _out_path(args.output, (".png", ".gif"), "-o/--output")
    if args.sequence < 0:
        raise ConfigError("--sequence", f"must be >= 0, got {args.sequence}")
    from ._src.dataset import open_dataset

    with open_dataset(args.dataset) as ds:
        if args.sequence >= ds.n_sequences:
            raise ConfigError("--sequence", f"{args.sequence} is outside 0..{ds.n_sequences - 1} for {args.dataset}")
    write_preview(args.dataset, png, sequence=args.sequence)
    print(f"wrote {png}")
    return 0


def _spectrogram(args) -> int:
    from ._src.jobs import _progress
    from ._src.scene import load_scene
    from ._src.spectrogram import compute_spectrogram, save_spectrogram

    png = _out_path(args.output, (".png",), "-o/--output")
    scene = load_scene(args.scene).with_overrides(seed=args.seed, fidelity=args.fidelity, backend=args.backend)
    if args.duration_s is not None and not (math.isfinite(args.duration_s) and args.duration_s > 0):
        raise ConfigError("--duration-s", f"must be a finite number of seconds > 0, got {args.duration_s}")
    if args.duration_s is not None and args.duration_s * scene.radar.frame_rate_hz > 10_000_000:
        raise ConfigError("--duration-s", f"{args.duration_s:g} s is more than 10^7 frames at "
                          f"{scene.radar.frame_rate_hz:g} frames/s (the most a scene has)")
    n = scene.frames if args.duration_s is None else max(1, math.ceil(args.duration_s * scene.radar.frame_rate_hz))
    with _progress(n, "spectrogram", not args.no_progress and n > 1) as advance:
        spec = compute_spectrogram(scene, duration_s=args.duration_s, clean=args.clean, progress=advance)
    png, npz = save_spectrogram(spec, png, title=f"{Path(args.scene).name}: range-summed micro-Doppler",
                                extra={"radar_json": scene.radar.to_json()})
    print(f"wrote {png} and {npz}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``fmcw-sim`` argument parser: one subcommand each, with ``--version``."""
    p = argparse.ArgumentParser(prog="fmcw-sim", description="Physics-backed FMCW radar simulator.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    _add_render(sub)
    _add_render_dataset(sub)
    _add_convert(sub)
    _add_verify(sub)
    _add_spectrogram(sub)
    _add_info(sub)
    _add_preview(sub)
    _add_import_adc(sub)
    _add_import_rd(sub)
    return p


def _add_render(sub) -> None:
    """The ``render`` command's arguments."""
    r = sub.add_parser("render", help="render a scene to an HDF5 dataset")
    r.add_argument("scene", help="scene YAML file")
    r.add_argument("-o", "--output", required=True, help="output .h5 file (written atomically)")
    r.add_argument("--frames", type=int, help="override the scene's frame count")
    r.add_argument("--seed", type=int, help="override the scene's seed")
    r.add_argument("--preview", help="also write a preview image: .png (first frame) or .gif (all frames)")
    r.add_argument("--adc", action="store_true", help="also store the noisy IF cubes")
    r.add_argument("--fidelity", choices=FIDELITY_CHOICES, help="override the scene's fidelity level")
    r.add_argument("--backend", choices=BACKEND_CHOICES, help="override the scene's backend")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-resume", action="store_true", help="ignore a .partial file of an interrupted run")
    r.set_defaults(func=_render)


def _add_render_dataset(sub) -> None:
    """The ``render-dataset`` command's arguments."""
    d = sub.add_parser("render-dataset", help="render a randomised dataset from a config of distributions")
    d.add_argument("config", help="dataset config YAML (see scenes/paper_dataset.yaml)")
    d.add_argument("-o", "--output", required=True, help="output .h5 file (written atomically, resumable) or .zarr "
                   "store (sharded, written by the workers, resumable)")
    d.add_argument("--n-sequences", type=int, help="override the config's n_sequences")
    d.add_argument("--frames", type=int, help="override the frames per sequence")
    d.add_argument("--seed", type=int, help="override the config's seed")
    d.add_argument("--preview", help="preview of sequence 0: .png or .gif")
    d.add_argument("--adc", action="store_true", help="also store the noisy IF cubes")
    d.add_argument("--fidelity", choices=FIDELITY_CHOICES, help="override the config's fidelity level")
    d.add_argument("--backend", choices=BACKEND_CHOICES, help="override the config's backend")
    d.add_argument("--no-progress", action="store_true")
    d.add_argument("--no-resume", action="store_true", help="(.h5) ignore a .partial file of an interrupted run")
    d.add_argument("--workers", type=int, default=1, help="local worker processes (default 1; > 1 needs a .zarr "
                   "output)")
    d.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://host:8786) whose workers "
                   "render; they must see the .zarr output at the same path")
    d.add_argument("--chunk-sequences", type=int, help="(.zarr) sequences per chunk (default: about 8 MiB of maps)")
    d.add_argument("--overwrite", action="store_true", help="replace an output made with another config")
    d.set_defaults(func=_render_dataset)


def _add_convert(sub) -> None:
    """The ``convert`` command's arguments."""
    c = sub.add_parser("convert", help="copy a dataset between one HDF5 file (.h5) and a Zarr store (.zarr)")
    c.add_argument("dataset", help="input .h5 file or .zarr store")
    c.add_argument("output", help="output .h5 or .zarr")
    c.add_argument("--chunk-sequences", type=int, help="(.zarr output) sequences per chunk")
    c.add_argument("--overwrite", action="store_true", help="replace an existing output")
    c.set_defaults(func=_convert)


def _add_verify(sub) -> None:
    """The ``verify`` command's arguments."""
    v = sub.add_parser("verify", help="check a dataset's manifest and every checksum; name each bad chunk or frame "
                                      "(exit 1 when anything is bad or unfinished)")
    v.add_argument("dataset", help=".h5 file or .zarr store")
    v.set_defaults(func=_verify)


def _add_spectrogram(sub) -> None:
    """The ``spectrogram`` command's arguments."""
    sp = sub.add_parser("spectrogram", help="micro-Doppler spectrogram (range-summed slow-time STFT) of a scene")
    sp.add_argument("scene")
    sp.add_argument("-o", "--output", required=True, help="output .png; the arrays go to the .npz beside it")
    sp.add_argument("--duration-s", type=float, help="render this long (default: the scene's frames)")
    sp.add_argument("--seed", type=int, help="override the scene's seed")
    sp.add_argument("--clean", action="store_true", help="use the noise-free signal")
    sp.add_argument("--fidelity", choices=FIDELITY_CHOICES, help="override the scene's fidelity level")
    sp.add_argument("--backend", choices=BACKEND_CHOICES, help="override the scene's backend")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=_spectrogram)


def _add_info(sub) -> None:
    """The ``info`` command's arguments."""
    i = sub.add_parser("info", help="a scene: derived radar quantities, backend, level, warnings; "
                                    "a dataset config: sequences, distinct places, front ends; "
                                    "a dataset (.h5): its attributes, shapes, labels and cost")
    i.add_argument("scene", help="scene YAML file, dataset config YAML file, or a dataset .h5 file")
    i.set_defaults(func=_info)


def _add_preview(sub) -> None:
    """The ``preview`` command's arguments."""
    pv = sub.add_parser("preview", help="draw a preview of one sequence of a dataset (any source)")
    pv.add_argument("dataset", help="dataset .h5 file")
    pv.add_argument("-o", "--output", required=True, help=".png (first frame) or .gif (all frames)")
    pv.add_argument("--sequence", type=int, default=0, help="which sequence (default 0)")
    pv.set_defaults(func=_preview)


def _add_import_adc(sub) -> None:
    """The ``import-adc`` command's arguments."""
    m = sub.add_parser("import-adc", help="process a raw TI capture (.npy or DCA1000 .bin) into a dataset")
    m.add_argument("file", help="capture file")
    m.add_argument("--radar", required=True, help="preset name or radar YAML file")
    m.add_argument("-o", "--output", required=True, help="output .h5 file")
    m.add_argument("--codes", default="auto", help="auto | uint16 | signed: how ADC codes are stored (.npy)")
    m.add_argument("--iq-order", default="iq", help="iq | iiqq: I/Q interleaving of a .bin capture")
    m.add_argument("--adc", action="store_true", help="also store the IF cubes")
    m.add_argument("--nonfinite", default="error", help="error | zero: what to do with NaN or infinite samples")
    m.add_argument("--preview", help="preview image .png or .gif")
    m.set_defaults(func=_import_adc)


def _add_import_rd(sub) -> None:
    """The ``import-rd`` command's arguments."""
    m = sub.add_parser("import-rd", help="import labelled range-Doppler maps (plain or CARRADA layout) into a dataset")
    m.add_argument("root", help="folder in the layout (see the measured-import page of the docs)")
    m.add_argument("--layout", required=True, help="plain | carrada")
    m.add_argument("--radar", required=True, help="preset name or radar YAML file of the radar the maps come from")
    m.add_argument("-o", "--output", required=True, help="output .h5 file")
    m.add_argument("--frames", type=int, default=5, help="frames per sequence (recordings are cut into groups)")
    m.add_argument("--values", default="db", help="db | power | amplitude: what the .npy maps hold")
    m.add_argument("--power-unit", default="dB re 1 ADC code^2", help="unit of the dB maps: dBm | dBW | "
                   "'dB re 1 ADC code^2'")
    m.add_argument("--flip-doppler", action="store_true", help="reverse the Doppler axis (opposite sign convention)")
    m.set_defaults(func=_import_rd)


def in_flag_terms(message: str) -> str:
    """A library error's ``pass overwrite=True`` hint as this CLI's ``--overwrite`` flag."""
    return message.replace("pass overwrite=True", "pass --overwrite")


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"fmcw-sim: warning: {message}", file=sys.stderr)


def _quiet_hdf5_cleanup(unraisable) -> None:
    """HDF5's own failed clean-up after an I/O error the CLI has already reported (only then)."""
    from ._src import dataset

    hdf5 = "h5py" in repr(getattr(unraisable, "object", "")) or "ObjectID" in str(unraisable.err_msg or "")
    if not (dataset.HDF5_ABANDONED and hdf5):
        sys.__unraisablehook__(unraisable)


def main(argv: list[str] | None = None) -> int:
    """Run ``fmcw-sim`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = build_parser().parse_args(argv)
    warnings.showwarning = _show_warning
    sys.unraisablehook = _quiet_hdf5_cleanup
    try:
        code = args.func(args)
        sys.stdout.flush()  # here, so that a closed pipe is caught below rather than at exit
        return code
    except FmcwSimError as exc:
        print(f"fmcw-sim: error: {in_flag_terms(str(exc))}", file=sys.stderr)
        from ._src import dataset

        if dataset.HDF5_ABANDONED and argv is None:  # the fmcw-sim command itself, not a caller of main()
            sys.stderr.flush()
            sys.stdout.flush()
            os._exit(2)  # HDF5's exit-time clean-up would retry the failed writes
        return 2
    except KeyboardInterrupt:
        print("fmcw-sim: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    except MemoryError:
        print("fmcw-sim: error: out of memory; frames written so far are kept: rerun the same command with "
              "more memory free (or a smaller job) to resume", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that stopped (`fmcw-sim info x.h5 | head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's own flush at exit would raise again
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
