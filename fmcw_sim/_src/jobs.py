"""Long-running jobs: render a scene to a dataset file, with progress and resume."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np

from . import __version__
from .dataset import DatasetWriter, read_dataset
from .render import AnalyticBackend, backend_for, render_frame
from .scene import Scene
from .targets import CLASSES

#: at most this many frames go into an animated GIF preview
MAX_GIF_FRAMES = 200


@contextlib.contextmanager
def _progress(total: int, description: str, enabled: bool):
    """A rich progress bar on stderr when enabled; yields an ``advance()`` callable."""
    if not enabled:
        yield lambda n=1: None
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
    """
    from .fidelity import resolve_level

    radar = scene.radar
    level, why = resolve_level(scene)
    backend = backend_for(scene)  # the ray tracer fails here, before any output exists, if it cannot run
    attrs = {
        "source": "simulated",
        "scene_yaml": scene.to_yaml(),
        "radar_json": radar.to_json(),
        "seed": scene.seed,
        "fidelity": level,
        "fidelity_requested": scene.fidelity,
        "fidelity_reason": why,
        "precision": scene.precision,
        "backend": backend.name,
        "generator": f"fmcw_sim {__version__}",
        "power_unit": "dBm",
    }
    shape = (1, scene.frames, radar.n_doppler, radar.range_bins)
    adc_shape = (radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp) if with_adc else None
    with DatasetWriter(out, shape, radar.range_axis_m, radar.velocity_axis_mps, attrs,
                       adc_shape=adc_shape, resume=resume) as writer:
        todo = [f for f in range(scene.frames) if not writer.done[0, f]]
        with _progress(len(todo), "rendering", progress and len(todo) > 1) as advance:
            for f in todo:
                t_start = time.perf_counter()
                fr = render_frame(scene, f, with_adc=with_adc, backend=backend, level=level)
                writer.add_seconds(time.perf_counter() - t_start)
                writer.write_frame(0, f, fr.rd_db, fr.rd_clean_db, fr.adc, fr.boxes, fr.targets)
                advance()
        path = writer.commit()
    if preview is not None:
        write_preview(path, preview)
    return path


def render_dataset_to_file(config, out: str | Path, *, with_adc: bool = False, preview: str | Path | None = None,
                          progress: bool = False, resume: bool = True) -> Path:
    """Render a randomised dataset: ``config.n_sequences`` scenes of ``config.frames`` frames.

    Sequence s is the scene ``config.sequence_scene(s)``; its noise is seeded by
    (seed, s, frame). Atomic and resumable like :func:`render_to_file`; the YAML of
    every sequence's scene is stored in the dataset ``sequence_scenes``.
    """
    import h5py

    from .fidelity import resolve_level

    radar = config.radar
    attrs = {
        "source": "simulated",
        "scene_yaml": config.to_yaml(),
        "radar_json": radar.to_json(),
        "seed": config.seed,
        "fidelity": config.fidelity,
        "precision": config.precision,
        "backend": "raytrace" if config.fidelity == "raytrace" or config.environment is not None
        else AnalyticBackend.name,
        "generator": f"fmcw_sim {__version__}",
        "power_unit": "dBm",
    }
    n_seq, n_frames = config.n_sequences, config.frames
    shape = (n_seq, n_frames, radar.n_doppler, radar.range_bins)
    adc_shape = (radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp) if with_adc else None
    backends: dict[str, object] = {}  # one per backend kind, reused over sequences (ray tracer: compiled scenes)
    with DatasetWriter(out, shape, radar.range_axis_m, radar.velocity_axis_mps, attrs,
                       adc_shape=adc_shape, resume=resume) as writer:
        done = writer.done
        todo = [s for s in range(n_seq) if not done[s].all()]
        for name in ("sequence_scenes", "sequence_fidelity"):
            if name not in writer.f:
                writer.f.create_dataset(name, shape=(n_seq,), dtype=h5py.string_dtype())
        with _progress(int((~done).sum()), "rendering dataset", progress) as advance:
            for s in todo:
                scene = config.sequence_scene(s)
                level = resolve_level(scene)[0]
                kind = "raytrace" if level == "raytrace" else "analytic"
                if kind not in backends:
                    backends[kind] = backend_for(scene)
                backend = backends[kind]
                writer.f["sequence_scenes"][s] = scene.to_yaml()
                writer.f["sequence_fidelity"][s] = level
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
    """Draw a preview of one sequence of a dataset file (PNG: first frame; GIF: all)."""
    from .preview import save_preview

    ds = read_dataset(dataset_path, load_adc=False)
    n = min(ds.rd_db.shape[1], MAX_GIF_FRAMES)
    boxes = ds.boxes[ds.boxes[:, 0] == sequence] if len(ds.boxes) else ds.boxes
    title = f"{Path(dataset_path).name} ({ds.attrs.get('source')})"
    return save_preview(preview, ds.rd_db[sequence, :n], ds.range_m, ds.velocity_mps, boxes,
                        ds.classes or CLASSES, title=title, unit=str(ds.attrs.get("power_unit", "dB")))


def import_adc_to_file(capture: str | Path, radar, out: str | Path, *, codes: str = "auto", iq_order: str = "iq",
                       with_adc: bool = False, preview: str | Path | None = None) -> Path:
    """Process a raw TI capture into a dataset (``source: measured``, no boxes).

    Each frame goes through the simulator's chain (window, range FFT, Doppler FFT,
    non-coherent mean over channels). Maps are in dB re 1 ADC code^2.
    """
    from .core.processing import range_doppler_map
    from .measured import load_adc

    cube = load_adc(capture, radar, codes=codes, iq_order=iq_order)  # (frames, channels, chirps, samples)
    t_start = time.perf_counter()
    rd = range_doppler_map(cube, window_name=radar.window, sampling=radar.sampling, range_bins=radar.range_bins,
                           offset_db=0.0)  # (frames, n_doppler, range_bins)
    seconds = time.perf_counter() - t_start
    attrs = {
        "source": "measured",
        "scene_yaml": "",
        "radar_json": radar.to_json(),
        "seed": -1,
        "fidelity": "measured",
        "capture": str(Path(capture).name),
        "generator": f"fmcw_sim {__version__}",
        "power_unit": "dB re 1 ADC code^2",
    }
    shape = (1, rd.shape[0]) + rd.shape[1:]
    with DatasetWriter(out, shape, radar.range_axis_m, radar.velocity_axis_mps, attrs, with_clean=False,
                       adc_shape=cube.shape[1:] if with_adc else None, resume=False) as writer:
        for f in range(rd.shape[0]):
            writer.write_frame(0, f, rd[f].astype(np.float32), adc=cube[f].astype(np.complex64) if with_adc else None)
        writer.add_seconds(seconds)
        path = writer.commit()
    if preview is not None:
        write_preview(path, preview)
    return path
