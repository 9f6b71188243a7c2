"""Parallel and distributed rendering of randomised datasets on Dask distributed.

One code path for a laptop and a cluster: :func:`render_dataset_parallel` gets a Dask
client, either of N local worker processes (a ``LocalCluster``, one thread each) or of
an existing scheduler (``--scheduler tcp://host:8786``), and submits one task per chunk
of sequences. Each task renders its sequences and writes them into the Zarr store
itself (:mod:`.store`): only a few kilobytes of bookkeeping come back to the client.

Determinism: sequence s is ``config.sequence_scene(s)`` (drawn from
``SeedSequence([seed, s])``) and its noise is seeded by (seed, s, frame), so a store's
content does not depend on the number of workers or on the order in which they finish.
Each worker keeps its backend (and the ray tracer's compiled scenes) for every chunk of
the job it renders.

Workers of a cluster must see the output at the same path (a shared filesystem) and
run the same version of the package (checked: the version is in each chunk's key).
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np

from .dataset import cost_device
from .errors import ConfigError, DatasetError
from .resolution import resolve
from .dataset import read_manifest
from .integrity import OutputLock, is_url
from .jobs import check_writable, dataset_attrs, progress_lines, start_backend, write_preview
from .render import render_frame
from .store import StoreLayout, ZarrStore, default_chunk_sequences, is_store_path

#: seconds to wait for a scheduler to answer before giving up
CONNECT_TIMEOUT_S = 10.0


# =============================================================================== worker side
_WORKER: dict = {}  # per worker process: the job it renders (config, backend, store)


def _job(spec: dict) -> dict:
    """The worker's state for the job ``spec`` (made at its first chunk, then reused)."""
    if _WORKER.get("key") != spec["key"]:
        import yaml

        from .randomize import dataset_config_from_dict

        _WORKER.clear()
        _WORKER.update(key=spec["key"], config=dataset_config_from_dict(yaml.safe_load(spec["config_yaml"])),
                       store=ZarrStore.open(spec["path"]), backend=None)
        if _WORKER["store"].layout.identity() != spec["identity"]:
            raise DatasetError(f"{spec['path']}: the store on this worker is not the one the job prepared (is the "
                               "path shared between the machines, and is the package version the same?)")
    return _WORKER


def check_chunk(spec: dict, chunk: int) -> bool:
    """Whether chunk ``chunk`` of the job's store is done and intact (else its record is
    dropped, so that it is rendered again)."""
    store = _job(spec)["store"]
    if store.chunk_ok(chunk):
        return True
    store.discard(chunk)
    return False


def render_chunk(spec: dict, chunk: int) -> dict:
    """Render the sequences of chunk ``chunk`` and write them into the store."""
    job = _job(spec)
    config, store = job["config"], job["store"]
    lay = store.layout
    seqs = lay.sequences(chunk)
    startup = 0.0
    n_frames = lay.shape[1]
    arrays = {"rd_db": np.empty((len(seqs),) + lay.shape[1:], np.float32),
              "rd_clean_db": np.empty((len(seqs),) + lay.shape[1:], np.float32)}
    if lay.adc_shape is not None:
        arrays["adc"] = np.empty((len(seqs), n_frames) + lay.adc_shape, np.complex64)
    boxes, targets, scenes, levels = [], [], [], []
    seconds = 0.0
    for i, s in enumerate(seqs):
        scene = config.sequence_scene(s)
        level = resolve(scene).level
        if job["backend"] is None:
            t0 = time.perf_counter()
            job["backend"] = start_backend(scene)
            startup = time.perf_counter() - t0
        scenes.append(scene.to_yaml())
        levels.append(level)
        for f in range(n_frames):
            t0 = time.perf_counter()
            fr = render_frame(scene, f, sequence=s, with_adc=lay.adc_shape is not None, backend=job["backend"],
                              level=level)
            seconds += time.perf_counter() - t0
            arrays["rd_db"][i, f] = fr.rd_db
            arrays["rd_clean_db"][i, f] = fr.rd_clean_db
            if lay.adc_shape is not None:
                arrays["adc"][i, f] = fr.adc
            boxes.append(fr.boxes)
            targets.append(fr.targets)
    rec = store.write_chunk(chunk, arrays, boxes=np.concatenate(boxes) if boxes else None,
                            targets=np.concatenate(targets) if targets else None,
                            sequences={"scene": scenes, "fidelity": levels}, render_seconds=seconds,
                            startup_seconds=startup, worker=f"{socket.gethostname()}:{os.getpid()}")
    return {"chunk": chunk, "sequences": len(seqs), "seconds": seconds, "worker": rec["worker"]}


# =============================================================================== client side
@contextlib.contextmanager
def dask_client(*, workers: int = 1, scheduler: str | None = None, timeout_s: float = CONNECT_TIMEOUT_S):
    """A Dask client: of ``workers`` local processes (one thread each), or of the
    scheduler at ``scheduler``.

    A context manager: the client (and a local cluster) close when the block ends.

    Parameters
    ----------
    workers : int
        Local worker processes, >= 1 (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running scheduler (``tcp://host:8786``).
    timeout_s : float
        Seconds to wait for the scheduler to answer.

    Yields
    ------
    distributed.Client

    Raises
    ------
    ConfigError
        ``workers`` < 1, or the scheduler cannot be reached within ``timeout_s``.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("workers", f"must be an integer >= 1, got {workers!r}")
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except Exception as exc:  # OSError / TimeoutError / ValueError (a malformed address)
            raise ConfigError("scheduler", f"cannot reach a Dask scheduler at {scheduler!r} within {timeout_s:g} s "
                              f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); start it "
                              "(dask scheduler) or check the address") from None
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    # Dask's nannies set MALLOC_TRIM_THRESHOLD_ in their workers, which turns off glibc's dynamic mmap
    # threshold: every large temporary array is then mmap-ed and unmapped again, which made the `sample`
    # level 25 % slower here (sys time). One thread per worker as Dask sets it (OMP/MKL/OpenBLAS = 1).
    env = {k: v for k, v in dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {}).items()
           if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def store_layout(config, *, with_adc: bool = False, chunk_sequences: int | None = None) -> StoreLayout:
    """The Zarr store layout of a dataset config (shape, chunking, cube shape, attributes)."""
    radar = config.radar
    shape = (config.n_sequences, config.frames, radar.n_doppler, radar.range_bins)
    adc_shape = (radar.n_channels, radar.chirps_per_frame, radar.samples_per_chirp) if with_adc else None
    if chunk_sequences is None:
        chunk_sequences = default_chunk_sequences(config.frames, shape[2:], adc_shape)
    if isinstance(chunk_sequences, bool) or not isinstance(chunk_sequences, int) or chunk_sequences < 1:
        raise ConfigError("chunk_sequences", f"must be an integer >= 1, got {chunk_sequences!r}")
    return StoreLayout(dataset_attrs(config), shape, chunk_sequences, adc_shape, True, ("scene", "fidelity"))


def render_dataset_parallel(config, out: str | Path, *, workers: int = 1, scheduler: str | None = None,
                            with_adc: bool = False, chunk_sequences: int | None = None, overwrite: bool = False,
                            preview: str | Path | None = None, progress: bool = False,
                            timeout_s: float = CONNECT_TIMEOUT_S) -> Path:
    """Render a randomised dataset into the Zarr store ``out`` on Dask workers.

    Parameters
    ----------
    config : DatasetConfig
        The randomised dataset (`load_dataset_config`,
        `dataset_config_from_dict`); sequence s is ``config.sequence_scene(s)``.
    out : path
        A ``.zarr`` folder. An unfinished store of the same job is continued (only
        chunks without an intact record are rendered); a finished one is checked and
        any damaged chunk rendered again.
    workers : int
        Local worker processes (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running Dask scheduler; its workers must see ``out``.
    chunk_sequences : int, optional
        Sequences per chunk (default: about 8 MiB of maps per chunk).
    overwrite : bool
        Replace a store (or anything else) at ``out`` made by another job.
    with_adc : bool
        Also store the noisy IF cubes.
    preview : path, optional
        A ``.png`` or ``.gif`` preview of the first sequence, written after the store.
    progress : bool
        Show a progress bar (chunks done) on stderr.
    timeout_s : float
        Seconds to wait for ``scheduler`` to answer.

    Returns
    -------
    Path
        ``out``: a complete store that `open_dataset` reads, the same whatever
        the number of workers (noise is seeded by (seed, sequence, frame)).

    Raises
    ------
    ConfigError
        ``workers`` < 1, an unreachable scheduler (before any output is touched).
    DatasetError
        ``out`` holds a dataset of another config (naming the difference), or is not
        writable.

    Examples
    --------
    Two sequences of one pedestrian each, on one local worker process:

    >>> import pathlib, tempfile
    >>> import fmcw_sim as fs
    >>> config = fs.dataset_config_from_dict({
    ...     "radar": {"preset": "tef810x-paper"}, "frames": 2, "n_sequences": 2, "seed": 1,
    ...     "fidelity": "rd-direct", "objects": {"min": 1, "max": 1},
    ...     "class_mix": {"pedestrian": 1.0}, "start_range_m": {"uniform": [3.0, 8.0]}})
    >>> out = fs.render_dataset_parallel(config, pathlib.Path(tempfile.mkdtemp()) / "train.zarr")
    >>> with fs.open_dataset(out) as ds:
    ...     print(ds.rd_db.shape, ds.storage, sorted(set(ds.boxes[:, 3].tolist())))
    (2, 2, 128, 128) zarr [1]
    """
    remote = is_url(out)
    out = out if remote else Path(out)
    if not is_store_path(out):
        raise ConfigError("output", f"{str(out)!r}: parallel rendering writes a Zarr store; give a path ending in "
                          ".zarr (fmcw-sim convert makes a single .h5 file of it)")
    if not remote:
        check_writable(out.with_name(out.name + ".probe"), preview)
    if chunk_sequences is None:  # a rerun keeps the store's chunking
        with contextlib.suppress(DatasetError, KeyError, TypeError, ValueError, OSError):
            chunk_sequences = int(read_manifest(out)["layout"]["chunk_sequences"])
    layout = store_layout(config, with_adc=with_adc, chunk_sequences=chunk_sequences)
    # one coordinator per store: a lock file beside a local store (object storage has no locks:
    # run one job per URL)
    lock = contextlib.nullcontext() if remote else OutputLock(out)
    with dask_client(workers=workers, scheduler=scheduler, timeout_s=timeout_s) as client, lock:
        store = ZarrStore.prepare(out, layout, overwrite=overwrite)
        spec = {"key": store.key, "identity": layout.identity(),
                "config_yaml": config.to_yaml(), "path": out if remote else str(out.resolve())}
        spec_on_workers = client.scatter(spec, broadcast=True)  # sent once, not with every task
        recorded = sorted(store.recorded())
        ok = client.gather(client.map(check_chunk, [spec_on_workers] * len(recorded), recorded,
                                      pure=False)) if recorded else []
        todo = sorted((set(range(layout.n_chunks)) - set(recorded)) | {c for c, good in zip(recorded, ok) if not good})
        if todo:
            store.mark_incomplete()
        if todo or not read_manifest(out).get("complete"):
            _run(client, spec, spec_on_workers, todo, layout, config, progress)
            store.finalize(cost_device=_cluster_device(client))
    if preview is not None:
        write_preview(out, preview)
    return out


def _run(client, spec: dict, spec_on_workers, todo: list[int], layout: StoreLayout, config, progress: bool) -> None:
    from dask.distributed import as_completed

    n_seq = sum(len(layout.sequences(c)) for c in todo)
    cost = _chunk_costs(config, todo, layout)
    futures = [client.submit(render_chunk, spec_on_workers, c, pure=False, priority=int(cost.get(c, 0)),
                             key=f"render-chunk-{c}-{spec['key'][:12]}-{time.time_ns()}") for c in todo]
    with _progress(n_seq, progress) as advance:
        try:
            for fut in as_completed(futures):
                advance(fut.result()["sequences"])  # a task's error is raised here, as it was in the worker
        except BaseException:
            client.cancel(futures)
            raise


#: above this many sequences the client does not draw every scene to order the chunks (0.3 ms each)
_ORDER_MAX_SEQUENCES = 50_000


def _chunk_costs(config, todo: list[int], layout: StoreLayout) -> dict[int, float]:
    """A rough cost of each chunk (scatterers of its scenes: a pedestrian has 16, a
    cyclist's wheels about 15 per spoke), so that the dearest chunks start first and
    the job does not end waiting on one slow chunk (longest-processing-time-first).
    Empty for jobs too large to draw every scene on the client."""
    if sum(len(layout.sequences(c)) for c in todo) > _ORDER_MAX_SEQUENCES:
        return {}
    from .targets import CyclistTarget, PedestrianTarget

    def scatterers(t) -> float:
        if isinstance(t, CyclistTarget):
            return 15.0 * t.n_spokes
        return 16.0 if isinstance(t, PedestrianTarget) else 1.0

    return {c: sum(1.0 + sum(scatterers(t) for t in config.sequence_scene(s).targets) for s in layout.sequences(c))
            for c in todo}


@contextlib.contextmanager
def _progress(total: int, enabled: bool):
    """Sequences done, rate and time left on stderr: a bar on a terminal, else (a log
    file, CI) a line at most once a minute and at the end."""
    if not enabled or total == 0:
        yield lambda n=1: None
        return
    if not sys.stderr.isatty():
        with progress_lines(total, "rendering sequences") as advance:
            yield advance
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    t0 = time.perf_counter()
    with Progress(TextColumn("rendering sequences"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[rate]}"), TimeRemainingColumn(), console=Console(stderr=True),
                  transient=True) as bar:
        task = bar.add_task("render", total=total, rate="")
        done = 0

        def advance(n=1):
            nonlocal done
            done += n
            rate = done / max(time.perf_counter() - t0, 1e-9)
            bar.update(task, advance=n, rate=f"{rate:.3g} seq/s")

        yield advance


def _cluster_device(client) -> str:
    """Where the costs were measured: the workers' machines and how many workers."""
    try:
        info = client.scheduler_info(n_workers=-1)["workers"]
        hosts = sorted({w.get("host", "?") for w in info.values()})
        threads = sum(w.get("nthreads", 1) for w in info.values())
        return f"{cost_device()} (dask: {len(info)} workers, {threads} threads on {', '.join(hosts)[:200]})"
    except Exception:
        return cost_device()
