"""Long-running jobs: render a scene to a dataset file, with progress and resume."""

from __future__ import annotations

import contextlib
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .boxes import frame_rows
from .dataset import DatasetAttrs, DatasetWriter, job_identity, open_dataset
from .core.processing import window
from .labelling import label_paths
from .resolution import resolve
from .render import backend_for, render_frame
from .scene import Scene

#: at most this many frames go into an animated GIF preview
MAX_GIF_FRAMES = 200


def check_writable(*paths) -> None:
    """Refuse, before any work, an output whose folder cannot be made or written."""
    import os

    from .errors import DatasetError
    from .integrity import existing_folder

    for p in paths:
        if p is None:
            continue
        p = Path(p)
        if p.is_dir():
            raise DatasetError(f"{p}: is a directory; give a file name")
        folder = existing_folder(p)
        if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
            raise DatasetError(f"{p}: cannot be written (no writable folder {folder})")


def start_backend(scene: Scene):
    """The scene's backend, with the one-off costs paid (the ray tracer's scene, the
    windows, the lazily imported scipy modules, a walker's gait curves), so that a
    dataset's ``startup_seconds`` holds them and ``render_seconds`` only the frames."""
    backend = backend_for(scene)  # the ray tracer fails here, before any output exists, if it cannot run
    radar = scene.radar
    window(radar.window, radar.samples_per_chirp)
    window(radar.window, radar.chirps_per_frame)
    label_paths(scene, 0)
    return backend


#: seconds between progress lines where stderr is not a terminal
_LOG_EVERY_S = 60.0


def _minutes(seconds: float) -> str:
    """``'12 min 5 s'``, ``'40 s'``, ``'?'``."""
    if not math.isfinite(seconds):
        return "?"
    m, sec = divmod(int(round(seconds)), 60)
    return f"{m} min {sec} s" if m else f"{sec} s"


@contextlib.contextmanager
def progress_lines(total: int, description: str):
    """Progress for a log file or CI, where a bar would show nothing until the end: a line
    on stderr at most once a minute and at the end (done, rate, time left). Yields an
    ``advance(n=1)`` callable."""
    t0, last, done = time.perf_counter(), -math.inf, 0

    def advance(n=1):
        nonlocal done, last
        done += n
        now = time.perf_counter()
        if now - last >= _LOG_EVERY_S or done >= total:
            last, rate = now, done / max(now - t0, 1e-9)
            left = (total - done) / rate if rate > 0 else math.inf
            print(f"{description}: {done}/{total} in {_minutes(now - t0)} ({rate:.3g}/s, ~{_minutes(left)} left)",
                  file=sys.stderr, flush=True)

    yield advance


@contextlib.contextmanager
def _progress(total: int, description: str, enabled: bool):
    """A rich progress bar on stderr when enabled (lines where stderr is not a terminal);
    yields an ``advance()`` callable."""
    if not enabled:
        yield lambda n=1: None
        return
    if not sys.stderr.isatty():
        with progress_lines(total, description) as advance:
            yield advance
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)


def render_to_file(scene: Scene, out: str | Path, *, with_adc: bool = False, preview: str | Path | None = None,
                   progress: bool = False, resume: bool = True) -> Path:
    """Render every frame of ``scene`` into the HDF5 dataset ``out``.

    The file appears only when complete (atomic rename). An interrupted render
    leaves ``out.partial``; calling again with the same scene resumes from it and
    gives the same file as an uninterrupted run (noise is seeded per frame).

    Parameters
    ----------
    scene : Scene
    out : path
        The ``.h5`` file to write (replaced if it exists).
    with_adc : bool
        Also store the noisy IF cubes (``adc``, complex64).
    preview : path, optional
        A ``.png`` (first frame) or ``.gif`` (all frames) with axes, colour bar and boxes.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    Path
        ``out``: maps (1, frames, n_doppler, range_bins) in dBm, clean maps, boxes and
        truth rows; the scene's YAML in its attributes.

    Raises
    ------
    ConfigError
        ``with_adc`` at ``rd-direct``, or an output that cannot be written.
    """
    check_writable(out, preview)
    radar = scene.radar
    res = resolve(scene)
    t_start = time.perf_counter()
    backend = start_backend(scene)
    startup = time.perf_counter() - t_start
    attrs = DatasetAttrs(
        source="simulated", radar=radar, generator=f"fmcw_sim {__version__} render", backend=backend.name,
        fidelity=res.level, seed=scene.seed, scene_yaml=scene.to_yaml(), precision=scene.precision,
        fidelity_requested=scene.fidelity, fidelity_reason=res.why, power_unit="dBm",
        extra={} if res.retrace_every_chirps is None else {"retrace_every_chirps": res.retrace_every_chirps},
    )
    shape = (1, scene.frames, radar.n_doppler, radar.range_bins)
    adc_shape = (radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp) if with_adc else None
    with DatasetWriter(out, attrs, shape, adc_shape=adc_shape, resume=resume) as writer:
        todo = [f for f in range(scene.frames) if not writer.done[0, f]]
        if todo:
            writer.add_startup_seconds(startup)
        with _progress(len(todo), "rendering", progress and len(todo) > 1) as advance:
            for f in todo:
                t_start = time.perf_counter()
                fr = render_frame(scene, f, with_adc=with_adc, backend=backend, level=res.level)
                writer.add_seconds(time.perf_counter() - t_start)
                writer.write_frame(0, f, fr.rd_db, fr.rd_clean_db, fr.adc, fr.boxes, fr.targets)
                advance()
        path = writer.commit()
    if preview is not None:
        write_preview(path, preview)
    return path


def dataset_attrs(config) -> DatasetAttrs:
    """The file attributes of a randomised dataset (one file or a store alike)."""
    probe = config.model_copy(update={"objects": config.objects.model_copy(update={"min": 0, "max": 0})})
    backend_name = resolve(probe.sequence_scene(0)).backend  # the same for every sequence
    return DatasetAttrs(
        source="simulated", radar=config.radar, generator=f"fmcw_sim {__version__} render-dataset",
        backend=backend_name, fidelity=config.fidelity, seed=config.seed, scene_yaml=config.to_yaml(),
        precision=config.precision, fidelity_requested=config.fidelity,
        fidelity_reason="set in the config" if config.fidelity != "auto" else "per sequence (sequence_fidelity)",
        power_unit="dBm")


def _refuse_another_job(out: Path, identity: dict) -> None:
    """A finished dataset at ``out`` made with another config is not silently replaced."""
    from .dataset import DatasetReader, identity_difference
    from .errors import DatasetError

    out = Path(out)
    if not out.is_file():
        return
    try:
        with DatasetReader(out) as ds:
            old = job_identity(ds.attrs, ds.shape, adc_shape=None if ds.adc is None else ds.adc.shape[2:],
                               with_clean=ds.rd_clean_db is not None, sequence_fields=ds.sequence_fields())
    except DatasetError:
        raise DatasetError(f"{out}: exists and is not a readable dataset; remove it or pass overwrite=True") from None
    if old != identity:
        raise DatasetError(f"{out}: holds a dataset made with another config ({identity_difference(old, identity)}); "
                           "write elsewhere or pass overwrite=True to replace it")


def render_dataset_to_file(config, out: str | Path, *, with_adc: bool = False, preview: str | Path | None = None,
                          progress: bool = False, resume: bool = True, overwrite: bool = False) -> Path:
    """Render a randomised dataset: ``config.n_sequences`` scenes of ``config.frames`` frames.

    Sequence s is the scene ``config.sequence_scene(s)``; its noise is seeded by
    (seed, s, frame). Atomic and resumable like `render_to_file`; the YAML of
    every sequence's scene is stored in the dataset ``sequence_scenes``. A finished
    file of another config at ``out`` is refused (naming the difference) unless
    ``overwrite``; one of the same config is rendered again. For many workers or a
    cluster, see `fmcw_sim.render_dataset_parallel` (a Zarr store).

    Parameters
    ----------
    config : DatasetConfig
        The randomised dataset (`load_dataset_config`, `dataset_config_from_dict`).
    out : str or Path
        The ``.h5`` file to write.
    with_adc : bool
        Also store the noisy IF cubes (``adc``, complex64).
    preview : str or Path, optional
        A ``.png`` (first frame) or ``.gif`` preview of sequence 0.
    progress : bool
        Show a progress bar on stderr.
    resume : bool
        Continue an ``out.partial`` of the same config.
    overwrite : bool
        Replace a finished file of another config.

    Returns
    -------
    Path
        ``out``, maps of shape (n_sequences, frames, n_doppler, range_bins) in dBm.

    Raises
    ------
    DatasetError
        ``out`` holds a dataset of another config, or cannot be written.
    """
    check_writable(out, preview)
    radar = config.radar
    attrs = dataset_attrs(config)
    n_seq, n_frames = config.n_sequences, config.frames
    shape = (n_seq, n_frames, radar.n_doppler, radar.range_bins)
    adc_shape = (radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp) if with_adc else None
    if not overwrite:
        _refuse_another_job(out, job_identity(attrs, shape, adc_shape=adc_shape,
                                              sequence_fields=("scene", "fidelity")))
    backend = None  # one, reused over sequences (the ray tracer keeps its compiled scenes)
    with DatasetWriter(out, attrs, shape, adc_shape=adc_shape, sequence_fields=("scene", "fidelity"),
                       resume=resume) as writer:
        done = writer.done
        todo = [s for s in range(n_seq) if not done[s].all()]
        with _progress(int((~done).sum()), "rendering dataset", progress) as advance:
            for s in todo:
                scene = config.sequence_scene(s)
                level = resolve(scene).level
                if backend is None:
                    t_start = time.perf_counter()
                    backend = start_backend(scene)
                    writer.add_startup_seconds(time.perf_counter() - t_start)
                writer.write_sequence(s, scene=scene.to_yaml(), fidelity=level)
                for f in range(n_frames):
                    if done[s, f]:
                        continue
                    t_start = time.perf_counter()
                    fr = render_frame(scene, f, sequence=s, with_adc=with_adc, backend=backend, level=level)
                    writer.add_seconds(time.perf_counter() - t_start)
                    writer.write_frame(s, f, fr.rd_db, fr.rd_clean_db, fr.adc, fr.boxes, fr.targets)
                    advance()
        path = writer.commit()
    if preview is not None:
        write_preview(path, preview)
    return path


def write_preview(dataset_path: str | Path, preview: str | Path, *, sequence: int = 0) -> Path:
    """Draw a preview of one sequence of a dataset file (PNG: first frame; GIF: all).

    Parameters
    ----------
    dataset_path : str or Path
        A dataset (``.h5`` or ``.zarr``).
    preview : str or Path
        The image to write; its suffix (``.png`` or ``.gif``) picks the kind.
    sequence : int
        The sequence drawn.

    Returns
    -------
    Path
        ``preview``.

    Raises
    ------
    IndexError
        ``sequence`` outside the dataset."""
    from .preview import save_preview

    with open_dataset(dataset_path) as ds:
        if not 0 <= sequence < ds.n_sequences:
            raise IndexError(f"sequence {sequence} is outside 0..{ds.n_sequences - 1}")
        n = min(ds.n_frames, MAX_GIF_FRAMES)
        frames = ds.rd_db[sequence, :n] if Path(preview).suffix.lower() == ".gif" else ds.rd_db[sequence, :1]
        title = f"{Path(dataset_path).name} ({ds.attrs.source})"
        return save_preview(preview, frames, ds.range_m, ds.velocity_mps, frame_rows(ds.boxes, sequence),
                            ds.classes, title=title, unit=ds.attrs.power_unit, n_frames=n)


def import_adc_to_file(capture: str | Path, radar, out: str | Path, *, codes: str = "auto", iq_order: str = "iq",
                       with_adc: bool = False, preview: str | Path | None = None, nonfinite: str = "error") -> Path:
    """Process a raw TI capture into a dataset (``source: measured``, no boxes).

    Each frame goes through the simulator's chain (window, range FFT, Doppler FFT,
    non-coherent mean over channels). Maps are in dB re 1 ADC code^2.

    Parameters
    ----------
    capture : str or Path
        The raw capture: a DCA1000 ``.bin`` (little-endian int16) or a ``.npy`` array
        of (chirps, samples), (chirps, channels, samples) or (frames, chirps,
        channels, samples).
    radar : RadarConfig
        The radar the capture was made with (the ``openradar-xwr`` preset, say); its
        shape must fit the capture's.
    out : str or Path
        The ``.h5`` dataset to write (``source: measured``).
    codes : {"auto", "uint16", "signed"}
        How ADC codes are stored in a ``.npy`` capture.
    iq_order : {"iq", "iiqq"}
        Interleaving of I and Q in a complex ``.bin`` (``"iiqq"``: the 2-lane LVDS
        order of xWR16xx boards).
    with_adc : bool
        Also store the cube.
    preview : str or Path, optional
        A ``.png`` or ``.gif`` preview.
    nonfinite : {"error", "zero"}
        Refuse a capture with NaN or infinite samples, or set them to 0 (counted in
        the dataset's attributes).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    ConfigError
        The capture is missing or does not fit ``radar`` (naming the field), or a
        parameter is not allowed (naming it).
    """
    from .core.processing import range_doppler_map
    from .measured import load_adc_counted

    check_writable(out, preview)
    cube, zeroed = load_adc_counted(capture, radar, codes=codes, iq_order=iq_order, nonfinite=nonfinite)
    # cube: (frames, channels, chirps, samples)
    t_start = time.perf_counter()
    rd = range_doppler_map(cube, window_name=radar.window, sampling=radar.sampling, range_bins=radar.range_bins,
                           offset_db=0.0)  # (frames, n_doppler, range_bins)
    seconds = time.perf_counter() - t_start
    attrs = DatasetAttrs(source="measured", radar=radar, generator=f"fmcw_sim {__version__} import-adc",
                         backend="measured", fidelity="measured", power_unit="dB re 1 ADC code^2",
                         extra={"capture": str(Path(capture).name), "nonfinite_samples_zeroed": zeroed})
    shape = (1, rd.shape[0]) + rd.shape[1:]
    with DatasetWriter(out, attrs, shape, with_clean=False, adc_shape=cube.shape[1:] if with_adc else None,
                       resume=False) as writer:
        for f in range(rd.shape[0]):
            writer.write_frame(0, f, rd[f].astype(np.float32), adc=cube[f].astype(np.complex64) if with_adc else None)
        writer.add_seconds(seconds)
        path = writer.commit()
    if preview is not None:
        write_preview(path, preview)
    return path
