"""Integrity under faults: one writer per output, I/O errors mid-run, damaged partial
files, room checked before a job starts, and no NaN ever stored."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import fmcw_sim as fs
from fmcw_sim._src import jobs  # the fault tests replace the job's frame renderer
from fmcw_sim.dataset import DatasetAttrs, DatasetWriter, partial_path

ROOT = Path(__file__).resolve().parents[1]
RADAR = fs.load_preset("tef810x-paper")
SHAPE = (2, 3, RADAR.n_doppler, RADAR.range_bins)


def attrs() -> DatasetAttrs:
    return DatasetAttrs(source="neural", radar=RADAR, generator="test", backend="neural", fidelity="neural")


def scene(frames: int = 6) -> fs.Scene:
    return fs.load_scene(ROOT / "scenes" / "point_targets.yaml").with_overrides(frames=frames)


def test_second_writer_of_an_output_is_refused_and_the_first_is_untouched(tmp_path):
    out = tmp_path / "a.h5"
    with DatasetWriter(out, attrs(), SHAPE) as first:
        with pytest.raises(fs.DatasetError, match=rf"another job is writing it \(process {os.getpid()} on "):
            DatasetWriter(out, attrs(), SHAPE)
        for s in range(2):
            for f in range(3):
                m = np.full(SHAPE[2:], -90.0 - s - f, np.float32)
                first.write_frame(s, f, m, rd_clean_db=m)
        first.commit()
    assert fs.read_dataset(out).rd_db[1, 2, 0, 0] == -93.0
    assert not (tmp_path / "a.h5.lock").exists()  # released and removed at the end
    with DatasetWriter(out, attrs(), SHAPE):  # and the output can be written again
        pass


def test_concurrent_cli_runs_on_one_output(tmp_path):
    """Two `fmcw-sim render` on the same output: the second is refused at once naming the
    first's process; the first finishes with the file an uninterrupted run gives. (1200
    frames: long enough that the first is still writing when the second has started
    Python, on a loaded 2-core machine too; 400 lost that race under load.)"""
    s = tmp_path / "s.yaml"
    s.write_text((ROOT / "scenes" / "point_targets.yaml").read_text() + "\n")
    out = tmp_path / "c.h5"
    cmd = [sys.executable, "-m", "fmcw_sim.cli", "render", str(s), "-o", str(out), "--frames", "1200", "--no-progress"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    deadline = time.time() + 60
    while not (tmp_path / "c.h5.lock").exists() or not partial_path(out).exists():
        assert time.time() < deadline and first.poll() is None, "the first run did not start"
        time.sleep(0.02)
    second = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert second.returncode == 2
    err = second.stderr.strip().splitlines()
    assert len(err) == 1 and f"another job is writing it (process {first.pid} on " in err[0], second.stderr
    assert first.wait(timeout=300) == 0, first.stderr
    fresh = fs.render_to_file(scene(1200), tmp_path / "fresh.h5")
    a, b = fs.read_dataset(out), fs.read_dataset(fresh)
    assert np.array_equal(a.rd_db, b.rd_db) and np.array_equal(a.boxes, b.boxes)


def kill_9_once_started(argv: list[str], out: Path, after_s: float) -> None:
    """Start ``argv``, wait for its .partial, let it run ``after_s`` more, kill -9 it."""
    p = subprocess.Popen(argv, cwd=ROOT)
    deadline = time.time() + 60
    while not partial_path(out).exists():
        assert time.time() < deadline
        time.sleep(0.01)
    time.sleep(after_s)
    p.send_signal(signal.SIGKILL)
    p.wait()


def test_kill_9_leaves_no_stale_lock(tmp_path):
    """flock locks die with their process: after kill -9 the same command resumes."""
    out = tmp_path / "k.h5"
    code = ("import sys, fmcw_sim as fs\n"
            "fs.render_to_file(fs.load_scene('scenes/point_targets.yaml').with_overrides(frames=2000), sys.argv[1])\n")
    kill_9_once_started([sys.executable, "-c", code, str(out)], out, 0.5)
    assert (tmp_path / "k.h5.lock").exists() and not out.exists()
    with DatasetWriter(out, attrs(), SHAPE):  # the lock is free
        pass


def _interrupted_partial(tmp_path, monkeypatch, error: BaseException, at_frame: int = 4):
    out = tmp_path / "a.h5"
    real = jobs.render_frame

    def failing(sc, f, **kw):
        if f == at_frame:
            raise error
        return real(sc, f, **kw)

    monkeypatch.setattr(jobs, "render_frame", failing)
    return out, real


def test_io_error_mid_run_is_clear_and_resume_gives_correct_data(tmp_path, monkeypatch):
    """A write that fails with ENOSPC (a full disk) is one clear error; the .partial keeps
    the frames before it; the same job resumes to the file an uninterrupted run gives."""
    out = tmp_path / "a.h5"
    real_set = h5py.Dataset.__setitem__
    calls = {"n": 0}

    def full_disk(self, key, value):
        if self.name == "/rd_clean_db":
            calls["n"] += 1
            if calls["n"] == 4:
                raise OSError(28, "No space left on device")
        return real_set(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", full_disk)
    with pytest.raises(fs.DatasetError, match=r"writing frame \(0, 3\) failed \(No space left on device\); frames "
                                              r"before it are kept"):
        fs.render_to_file(scene(), out)
    monkeypatch.setattr(h5py.Dataset, "__setitem__", real_set)
    with h5py.File(partial_path(out)) as f:
        assert f["done"][0].tolist() == [True, True, True, False, False, False]
    fs.render_to_file(scene(), out)
    fresh = fs.read_dataset(fs.render_to_file(scene(), tmp_path / "fresh.h5"))
    again = fs.read_dataset(out)
    assert np.array_equal(again.rd_db, fresh.rd_db) and np.array_equal(again.rd_clean_db, fresh.rd_clean_db)
    assert np.array_equal(again.boxes, fresh.boxes)


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_FSIZE semantics are Linux's")
def test_real_write_limit_stops_cleanly_and_resumes(tmp_path):
    """A real limit on what can be written (RLIMIT_FSIZE, as a nearly full disk): the job
    stops before HDF5 meets it, with one error line and rc 2, the frames written so far
    kept; a rerun without the limit resumes to a complete, checked file."""
    out = tmp_path / "b.h5"
    argv = [sys.executable, "-m", "fmcw_sim.cli", "render", "scenes/point_targets.yaml", "-o", str(out),
            "--frames", "40", "--no-progress"]

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (6_000_000, 6_000_000))

    r = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, preexec_fn=limit)
    assert r.returncode == 2, r.stderr
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("fmcw-sim: error:") and "no room for frame (0, " in err[0], r.stderr
    assert "rerun the same command" in err[0] and partial_path(out).exists() and not out.exists()
    with h5py.File(partial_path(out)) as f:
        kept = int(f["done"][...].sum())
    assert 5 < kept < 40
    r = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    fresh = fs.read_dataset(fs.render_to_file(scene(40), tmp_path / "fresh.h5"))
    assert np.array_equal(fs.read_dataset(out).rd_db, fresh.rd_db)


def test_damaged_frame_in_a_partial_is_rendered_again_on_resume(tmp_path, monkeypatch):
    out, real = _interrupted_partial(tmp_path, monkeypatch, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        fs.render_to_file(scene(), out)
    with h5py.File(partial_path(out), "r+") as f:  # bytes damaged in a done frame while nobody held the file
        m = f["rd_db"][0, 1]
        m[10, 10] += 3.0
        f["rd_db"][0, 1] = m
    rendered = []
    monkeypatch.setattr(jobs, "render_frame", lambda sc, f, **kw: (rendered.append(f), real(sc, f, **kw))[1])
    fs.render_to_file(scene(), out)
    assert rendered == [1, 4, 5]  # the damaged frame 1 again, then the two never written
    fresh = fs.read_dataset(fs.render_to_file(scene(), tmp_path / "fresh.h5"))
    assert np.array_equal(fs.read_dataset(out).rd_db, fresh.rd_db)


def test_room_is_checked_before_any_output_exists(tmp_path, monkeypatch):
    import shutil

    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=10_000))
    with pytest.raises(fs.DatasetError, match=r"needs up to .* GiB \(uncompressed\) but .* has 9.31e-06 GiB free"):
        fs.render_to_file(scene(), tmp_path / "a.h5")
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    monkeypatch.setattr(shutil, "disk_usage", real)
    huge = (10_000_000, 100_000, 4, 4)
    with pytest.raises(fs.DatasetError, match="needs up to|of memory"):
        DatasetWriter(tmp_path / "h.h5", attrs(), huge, range_m=np.arange(4.0), velocity_mps=np.arange(4.0))
    assert not partial_path(tmp_path / "h.h5").exists()


def test_a_map_with_nan_or_inf_is_never_stored(tmp_path):
    with DatasetWriter(tmp_path / "n.h5", attrs(), SHAPE) as w:
        bad = np.zeros(SHAPE[2:], np.float32)
        bad[3, 4] = np.nan
        ok = np.zeros(SHAPE[2:], np.float32)
        with pytest.raises(fs.DatasetError, match=r"frame \(0, 1\): rd_db holds 1 NaN or infinite values"):
            w.write_frame(0, 1, bad, rd_clean_db=ok)
        assert not w.done[0, 1]
        with pytest.raises(ValueError, match="doppler_lo = 9 > doppler_hi = 5"):
            w.write_frame(0, 1, ok, rd_clean_db=ok, boxes=np.array([[0, 1, 0, 1, 9, 5, 0, 1]]))
        with pytest.raises(ValueError, match="stores rd_clean_db: give it"):
            w.write_frame(0, 1, ok)
        assert not w.done[0, 1] and w._f["boxes"].shape[0] == 0  # nothing of the frame was written


def test_unwritable_outputs_are_clear_errors(tmp_path, capsys):
    from fmcw_sim.cli import main

    partial_path(tmp_path / "d.h5").mkdir()
    assert main(["render", str(ROOT / "scenes" / "point_targets.yaml"), "-o", str(tmp_path / "d.h5"),
                 "--no-progress"]) == 2
    assert "is a directory" in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        assert main(["render", str(ROOT / "scenes" / "point_targets.yaml"), "-o", str(ro / "a.h5")]) == 2
    assert main(["render", str(ROOT / "scenes" / "point_targets.yaml"), "-o", "/proc/fmcw_sim_test/a.h5",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fmcw-sim: error:"), err


def test_a_partial_with_damaged_resume_state_is_started_again(tmp_path, monkeypatch):
    """A .partial whose bookkeeping is unreadable (its `done` table overwritten) is not
    trusted: the job starts that output again and writes a correct file."""
    out, real = _interrupted_partial(tmp_path, monkeypatch, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        fs.render_to_file(scene(), out)
    with h5py.File(partial_path(out), "r+") as f:
        del f["done"]
        f["done"] = np.zeros((3, 3), np.int8)  # the wrong shape and type
    monkeypatch.setattr(jobs, "render_frame", real)
    fs.render_to_file(scene(), out)
    fresh = fs.read_dataset(fs.render_to_file(scene(), tmp_path / "fresh.h5"))
    assert np.array_equal(fs.read_dataset(out).rd_db, fresh.rd_db)


def test_out_of_memory_is_one_line(tmp_path, capsys, monkeypatch):
    from fmcw_sim.cli import main

    def oom(*a, **k):
        raise MemoryError

    monkeypatch.setattr(jobs, "render_frame", oom)
    assert main(["render", str(ROOT / "scenes" / "point_targets.yaml"), "-o", str(tmp_path / "a.h5"),
                 "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["fmcw-sim: error: out of memory; frames written so far are kept: rerun the same command with "
                   "more memory free (or a smaller job) to resume"]
    assert partial_path(tmp_path / "a.h5").exists() and not (tmp_path / "a.h5.lock").exists()


def test_kill_9_mid_render_dataset_then_resume_gives_the_uninterrupted_file(tmp_path):
    """kill -9 while per-sequence metadata and frames are being written, then the same
    command: the file equals an uninterrupted run's (maps, labels, sequence tables)."""
    cfg = tmp_path / "d.yaml"
    cfg.write_text((ROOT / "scenes" / "paper_dataset.yaml").read_text())
    argv = [sys.executable, "-m", "fmcw_sim.cli", "render-dataset", str(cfg), "--n-sequences", "150", "--frames",
            "2", "--fidelity", "rd-direct", "--no-progress"]
    out = tmp_path / "a.h5"
    for _ in range(2):  # killed twice, at different points
        kill_9_once_started(argv + ["-o", str(out)], out, 0.4)
        if out.exists():
            pytest.skip("the run finished before it could be killed")
    assert subprocess.run(argv + ["-o", str(out)], cwd=ROOT, capture_output=True).returncode == 0
    assert subprocess.run(argv + ["-o", str(tmp_path / "b.h5")], cwd=ROOT, capture_output=True).returncode == 0
    a, b = fs.read_dataset(out), fs.read_dataset(tmp_path / "b.h5")
    assert np.array_equal(a.rd_db, b.rd_db) and np.array_equal(a.rd_clean_db, b.rd_clean_db)
    assert np.array_equal(a.boxes, b.boxes) and np.array_equal(a.targets, b.targets)
    assert a.sequences == b.sequences and len(a.sequences["scene"]) == 150
