"""The public dataset contract: DatasetAttrs, the writer, the lazy reader, format
versions, and clear errors for every kind of bad file (library and CLI alike)."""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import pickle

import h5py
import numpy as np
import pytest

import fmcw_sim as fs
from fmcw_sim import boxes as fb
from fmcw_sim import db
from fmcw_sim.cli import main
from fmcw_sim.dataset import FORMAT_VERSION, DatasetAttrs, DatasetWriter, open_dataset, partial_path, read_dataset

RADAR = fs.load_preset("tef810x-paper")
N_SEQ, N_FRAMES = 4, 3
SHAPE = (N_SEQ, N_FRAMES, RADAR.n_doppler, RADAR.range_bins)


def neural_attrs(**kw) -> DatasetAttrs:
    return DatasetAttrs(source="neural", radar=RADAR, generator="a test generator", backend="neural",
                        fidelity="neural", seed=5, **kw)


def write_synthetic(path, *, attrs=None, sequence_fields=("note",)) -> np.ndarray:
    """A small dataset written as neural_gen would: known maps, one box per frame."""
    rng = np.random.default_rng(0)
    maps = rng.normal(-90.0, 5.0, SHAPE).astype(np.float32)
    with DatasetWriter(path, attrs or neural_attrs(), SHAPE, sequence_fields=sequence_fields) as w:
        for s in range(N_SEQ):
            w.write_sequence(s, **{f: f"{f} {s}" for f in sequence_fields})
            for f in range(N_FRAMES):
                box = np.array([[s, f, 0, 2, 10 + s, 14 + s, 20 + f, 25 + f]], np.int32)
                truth = np.array([[s, f, 0, 2, 3.0 + f, -1.5]])
                w.write_frame(s, f, maps[s, f], rd_clean_db=maps[s, f] - 1.0, boxes=box, targets=truth)
            w.add_seconds(0.25)
        w.add_startup_seconds(1.5)
        w.commit()
    return maps


# ------------------------------------------------------------------ DatasetAttrs
def test_attrs_are_checked_and_name_the_field():
    with pytest.raises(ValueError, match="'source' = 'guessed'; allowed: simulated, neural, measured"):
        DatasetAttrs(source="guessed", radar=RADAR, generator="g", backend="neural", fidelity="neural")
    with pytest.raises(ValueError, match="'backend' = 'analytic' does not fit source 'neural'"):
        DatasetAttrs(source="neural", radar=RADAR, generator="g", backend="analytic", fidelity="neural")
    with pytest.raises(ValueError, match="'power_unit' = 'furlongs'"):
        neural_attrs(power_unit="furlongs")
    with pytest.raises(ValueError, match="'render_seconds'"):
        neural_attrs(render_seconds=-1.0)
    with pytest.raises(ValueError, match="'radar' must be a RadarConfig"):
        DatasetAttrs(source="neural", radar=RADAR.model_dump(), generator="g", backend="neural", fidelity="neural")
    with pytest.raises(ValueError, match="extra attribute 'seed'"):
        neural_attrs(extra={"seed": 3})
    a = neural_attrs(extra={"epoch": 12})
    back = DatasetAttrs.from_hdf5(a.to_hdf5())
    assert back == a and back.radar == RADAR and back.format_version == FORMAT_VERSION


def test_cost_fields_are_written_for_compare(tmp_path):
    write_synthetic(tmp_path / "n.h5")
    with open_dataset(tmp_path / "n.h5") as ds:
        a = ds.attrs
        assert a.render_seconds == pytest.approx(1.0) and a.startup_seconds == pytest.approx(1.5)
        assert a.seconds_per_frame == pytest.approx(1.0 / (N_SEQ * N_FRAMES))
        assert a.cost_device.startswith("cpu: ") and a.version == fs.__version__


# ------------------------------------------------------------------ writer
def test_writer_owns_the_tables_and_checks_what_it_is_given(tmp_path):
    w = DatasetWriter(tmp_path / "w.h5", neural_attrs(), SHAPE, sequence_fields=("scene",))
    with w:
        with pytest.raises(ValueError, match="shape"):
            w.write_frame(0, 0, np.zeros((3, 3), np.float32))
        with pytest.raises(ValueError, match="name another sequence or frame"):
            z = np.zeros(SHAPE[2:], np.float32)
            w.write_frame(0, 0, z, rd_clean_db=z, boxes=np.zeros((1, 8), np.int32) + [1, 0, 0, 0, 0, 0, 0, 0])
        with pytest.raises(ValueError, match="not a sequence field"):
            w.write_sequence(0, fidelity="chirp")
        with pytest.raises(fs.DatasetError, match="never written"):
            w.commit()
    assert not (tmp_path / "w.h5").exists() and partial_path(tmp_path / "w.h5").exists()
    with pytest.raises(TypeError, match="DatasetAttrs"):
        DatasetWriter(tmp_path / "x.h5", {"source": "neural"}, SHAPE)


# ------------------------------------------------------------------ lazy reader
def test_lazy_reader_matches_the_eager_one(tmp_path):
    maps = write_synthetic(tmp_path / "n.h5")
    eager = read_dataset(tmp_path / "n.h5")
    with open_dataset(tmp_path / "n.h5") as ds:
        assert (ds.n_sequences, ds.n_frames, ds.map_shape) == (N_SEQ, N_FRAMES, SHAPE[2:])
        assert np.array_equal(ds.rd_db[2, 1], maps[2, 1])
        assert np.array_equal(ds.rd_db[1, 1:], maps[1, 1:])
        assert np.array_equal(ds.rd_clean_db[3, 2], maps[3, 2] - 1.0)
        assert np.array_equal(np.asarray(ds.rd_db), eager.rd_db)
        for s in range(N_SEQ):
            assert ds.sequence_info(s) == {"note": f"note {s}"}
            assert np.array_equal(ds.sequence_boxes(s), fb.frame_rows(eager.boxes, s))
            for f in range(N_FRAMES):
                assert np.array_equal(ds.frame_boxes(s, f), fb.frame_rows(eager.boxes, s, f))
                assert ds.frame_targets(s, f)[0, fb.Truth.RANGE_M] == 3.0 + f
        with pytest.raises(IndexError):
            ds.frame_boxes(N_SEQ, 0)
    assert eager.sequences == {"note": [f"note {s}" for s in range(N_SEQ)]}
    assert ds._f is None  # closed by the context manager


def _read_in_child(reader, index, queue):
    queue.put(float(reader.rd_db[index].sum()))


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_reader_is_safe_in_several_processes(tmp_path, method):
    """An open reader handed to worker processes (as a DataLoader does) reads there:
    a forked child reopens its own handle, a spawned one gets the path by pickle."""
    maps = write_synthetic(tmp_path / "n.h5")
    ctx = mp.get_context(method)
    with open_dataset(tmp_path / "n.h5") as ds:
        ds.rd_db[0, 0]  # the parent's handle is open before the children start
        q = ctx.Queue()
        procs = [ctx.Process(target=_read_in_child, args=(ds, (s, 1), q)) for s in range(N_SEQ)]
        for p in procs:
            p.start()
        got = sorted(q.get(timeout=60) for _ in procs)
        for p in procs:
            p.join(timeout=60)
            assert p.exitcode == 0
        assert np.array_equal(ds.rd_db[3, 1], maps[3, 1])  # the parent's handle still works
    assert got == pytest.approx(sorted(float(maps[s, 1].sum()) for s in range(N_SEQ)))
    again = pickle.loads(pickle.dumps(ds))
    assert np.array_equal(again.rd_db[2, 2], maps[2, 2])


# ------------------------------------------------------------------ format versions
def write_format_1(path, *, fidelity="chirp", backend="analytic"):
    """A file in format 1, as the writer made it before format_version existed."""
    with h5py.File(path, "w") as f:
        f["rd_db"] = np.zeros((1, 2) + SHAPE[2:], np.float32)
        f["rd_clean_db"] = np.zeros((1, 2) + SHAPE[2:], np.float32)
        f["range_m"] = RADAR.range_axis_m
        f["velocity_mps"] = RADAR.velocity_axis_mps
        b = f.create_dataset("boxes", data=np.array([[0, 1, 0, 1, 3, 5, 7, 9]], np.int32), maxshape=(None, 8))
        b.attrs["classes"] = json.dumps(list(fs.CLASSES))
        b.attrs["columns"] = json.dumps(list(fb.BOX_COLUMNS))
        f.create_dataset("targets", data=np.array([[0, 1, 0, 1, 4.0, -1.0]]), maxshape=(None, 6))
        f.create_dataset("sequence_scenes", data=["radar: {}"], dtype=h5py.string_dtype())
        for k, v in {"source": "simulated", "scene_yaml": "frames: 2", "radar_json": RADAR.to_json(), "seed": 3,
                     "fidelity": fidelity, "fidelity_requested": fidelity, "fidelity_reason": "set in the scene",
                     "precision": "float64", "backend": backend, "generator": "fmcw_sim 0.1.0",
                     "power_unit": "dBm", "version": 1, "render_seconds": 0.5}.items():
            f.attrs[k] = v


def test_format_1_files_still_read(tmp_path):
    write_format_1(tmp_path / "old.h5")
    write_format_1(tmp_path / "old_rt.h5", fidelity="raytrace", backend="raytrace")
    old = read_dataset(tmp_path / "old.h5")
    assert old.attrs.format_version == 1 and old.attrs.version == "0.1.0"
    assert (old.attrs.backend, old.attrs.fidelity, old.attrs.seed) == ("analytic", "chirp", 3)
    assert old.sequences == {"scene": ["radar: {}"]} and old.boxes.tolist() == [[0, 1, 0, 1, 3, 5, 7, 9]]
    rt = read_dataset(tmp_path / "old_rt.h5")
    assert (rt.attrs.backend, rt.attrs.fidelity) == ("raytrace", "chirp")  # format 1 named the backend so


def test_a_newer_format_is_a_clear_error(tmp_path):
    write_synthetic(tmp_path / "n.h5")
    with h5py.File(tmp_path / "n.h5", "r+") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(fs.DatasetError, match=f"format_version {FORMAT_VERSION + 1} is newer than this reader's"):
        open_dataset(tmp_path / "n.h5")


# ------------------------------------------------------------------ bad files
def _damage(path, how, tmp_path):
    """Make the file at ``path`` bad in one way; returns the path to read."""
    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif how == "overwritten":  # bytes zeroed in the middle of the compressed maps
        data = bytearray(path.read_bytes())
        mid = len(data) // 2
        data[mid:mid + 4096] = bytes(4096)
        path.write_bytes(bytes(data))
    elif how == "png":
        path.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(200))
    elif how == "npz":
        np.savez(str(path) + ".npz", rd_db=np.zeros(3))
        (tmp_path / "n.h5.npz").rename(path)
    elif how == "other-hdf5":
        path.unlink()
        with h5py.File(path, "w") as f:
            f["images"] = np.zeros((2, 2))
    elif how == "partial":
        target = tmp_path / "n2.h5"
        with DatasetWriter(target, neural_attrs(), SHAPE) as w:
            w.write_frame(0, 0, np.zeros(SHAPE[2:], np.float32), rd_clean_db=np.zeros(SHAPE[2:], np.float32))
        return partial_path(target)
    elif how == "partial-renamed":
        target = tmp_path / "n2.h5"
        with DatasetWriter(target, neural_attrs(), SHAPE) as w:
            w.write_frame(0, 0, np.zeros(SHAPE[2:], np.float32), rd_clean_db=np.zeros(SHAPE[2:], np.float32))
        partial_path(target).rename(path)
    elif how == "directory":
        path.unlink()
        path.mkdir()
    else:
        key, value = how.split("=", 1)
        with h5py.File(path, "r+") as f:
            if key == "boxes":
                f["boxes"][0] = [0, 0, 0, 2, 1048637, 127, 0, 1]
            elif key == "targets":
                f["targets"][0, 4] = np.nan
            elif key == "range":
                r = f["range_m"][...]
                r.view(np.uint64)[3] ^= 1 << 40  # one flipped bit
                f["range_m"][...] = r
            elif key == "map":
                m = f["rd_db"][2, 1]
                m.view(np.uint32)[5, 7] ^= 1 << 3
                f["rd_db"][2, 1] = m
            elif key == "crc":
                f["frame_crc"][0, 0, 1] ^= 1
            elif key == "drop":
                del f.attrs[value]
            else:
                f.attrs[key] = value
    return path


BAD = [
    ("truncated", "truncated|corrupt"),
    ("overwritten", "corrupt"),
    ("png", "not an HDF5 file"),
    ("npz", "not an HDF5 file"),
    ("other-hdf5", "missing dataset 'rd_db'"),
    ("partial", "unfinished render"),
    ("partial-renamed", "unfinished render"),
    ("directory", "is a directory"),
    ("source=guessed", "attribute 'source' = 'guessed'; allowed"),
    ("backend=magic", "attribute 'backend' = 'magic'; allowed"),
    ("fidelity=raytraced", "attribute 'fidelity' = 'raytraced'; allowed"),
    ("power_unit=furlongs", "attribute 'power_unit' = 'furlongs'; allowed"),
    ("radar_json={\"bandwidth_hz\": -1}", "attribute 'radar_json' is not a valid radar"),
    ("drop=format_version", "format_version|not a dataset of this project"),
    ("boxes=flipped", "table 'boxes' fails its checksum"),
    ("targets=nan", "table 'targets' fails its checksum"),
    ("range=bitflip", "table 'range_m' fails its checksum"),
    ("map=bitflip", "rd_db of sequence 2, frame 1 fails its checksum"),
    ("crc=bitflip", "rd_clean_db of sequence 0, frame 0 fails its checksum"),
]


@pytest.mark.parametrize("how, message", BAD, ids=[b[0].split("=")[0] if "=" in b[0] and b[0].startswith(
    ("boxes", "targets", "drop", "range", "map", "crc")) else b[0] for b in BAD])
def test_bad_files_are_clear_errors_everywhere(tmp_path, capsys, how, message):
    """open_dataset, read_dataset and every CLI that reads a dataset (info, preview):
    one DatasetError / one error line saying what is wrong, never a traceback."""
    path = tmp_path / "n.h5"
    write_synthetic(path)
    path = _damage(path, how, tmp_path)

    def check(call):
        with pytest.raises(fs.DatasetError, match=message):
            call()

    check(lambda: read_dataset(path))
    if how in ("overwritten", "map=bitflip", "crc=bitflip"):
        # the header and labels are intact: opening works and reading the damaged frame
        # fails, naming it (above); the preview of another sequence does not touch it
        with open_dataset(path) as ds:
            check(lambda: (ds.rd_db[...], ds.rd_clean_db[...]))
        return
    check(lambda: open_dataset(path))
    for argv in (["info", str(path)], ["preview", str(path), "-o", str(tmp_path / "p.png")]):
        rc = main(argv)
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith("fmcw-sim: error:"), err
    assert not (tmp_path / "p.png").exists()


def test_cli_reads_a_good_dataset(tmp_path, capsys):
    write_synthetic(tmp_path / "n.h5")
    assert main(["info", str(tmp_path / "n.h5")]) == 0
    out = capsys.readouterr().out
    assert "4 sequences x 3 frames" in out and "source neural" in out and "ms per frame" in out
    assert main(["preview", str(tmp_path / "n.h5"), "-o", str(tmp_path / "p.png"), "--sequence", "2"]) == 0
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["preview", str(tmp_path / "n.h5"), "-o", str(tmp_path / "q.png"), "--sequence", "9"]) == 2
    assert "--sequence" in capsys.readouterr().err


# ------------------------------------------------------------------ boxes and dB
def test_box_columns_masks_and_wrap_split():
    assert fb.BOX_COLUMNS[fb.Box.DOPPLER_LO] == "doppler_lo" and fb.class_id("cyclist") == 2
    assert fb.class_name(1) == "pedestrian"
    with pytest.raises(ValueError, match="unknown class 'tank'"):
        fb.class_id("tank")
    # a span from -3 to 2 on a 16-bin axis wraps: two rows at the map's edges
    assert fb.wrap_doppler_span(-3, 2, 16) == [(13, 15), (0, 2)]
    assert fb.wrap_doppler_span(4, 30, 16) == [(0, 15)]
    box = np.array([[0, 0, 0, 1, 14, 15, 3, 4]])
    m = fb.box_mask(box, (16, 10))
    assert m.sum() == 4 and m[14:16, 3:5].all()
    d = fb.box_mask(box, (16, 10), dilate=1)  # grows circularly in Doppler (into bin 0), clipped in range
    assert d[13:16, 2:6].all() and d[0, 2:6].all() and d.sum() == 4 * 4
    edge = fb.box_mask(np.array([[0, 0, 0, 1, 5, 5, 0, 0]]), (16, 10), dilate=2)
    assert edge[3:8, 0:3].all() and edge.sum() == 5 * 3
    assert fb.validate_boxes(np.array([[0, 0, 0, 1, 9, 5, 0, 1]]), n_sequences=1, n_frames=1, n_doppler=16,
                             n_range=10).startswith("boxes row 0: doppler_lo = 9 > doppler_hi = 5")


def test_db_conventions():
    dr = db.DynamicRange(-120.0, -40.0)
    x = np.array([-200.0, -120.0, -80.0, -40.0, 0.0])
    assert dr.to_unit(x).tolist() == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert np.allclose(dr.from_unit(dr.to_unit(x)), dr.clip(x))
    assert dr.to_uint8(np.array([-120.0, -80.0, -40.0])).tolist() == [0, 128, 255]
    with pytest.raises(ValueError, match="ceiling_db > floor_db"):
        db.DynamicRange(-40.0, -40.0)
    with pytest.raises(ValueError, match="finite"):
        db.DynamicRange(-math.inf, 0.0)
    peak = db.DynamicRange.below_peak(np.array([-90.0, -30.0]), 60.0)
    assert (peak.floor_db, peak.ceiling_db) == (-90.0, -30.0)
    # 1 mW is 0 dBm is -30 dBW (definition of the dBm)
    assert db.power_to_db(1e-3, "dBm") == pytest.approx(0.0)
    assert db.convert_db(0.0, "dBm", "dBW") == pytest.approx(-30.0)
    assert db.db_to_power(-30.0, "dBW") == pytest.approx(1e-3)
    assert db.power_to_db(0.0, "dBm") == db.MAP_FLOOR_DB  # never log of zero
    with pytest.raises(ValueError, match="no absolute calibration"):
        db.convert_db(0.0, "dB re 1 ADC code^2", "dBm")
    with pytest.raises(ValueError, match="not known"):
        db.db_offset("dBx")


def test_a_file_the_format_1_writer_made_still_reads(tmp_path, capsys):
    """tests/data/format1_dataset.h5 was written by the code before this format
    (commit e1ad803: render-dataset of scenes/paper_dataset.yaml on a 16-chirp,
    32-bin paper preset, 2 sequences x 2 frames, one walker each)."""
    from pathlib import Path

    path = Path(__file__).parent / "data" / "format1_dataset.h5"
    ds = read_dataset(path)
    assert ds.attrs.format_version == 1 and ds.attrs.version == "0.1.0" and ds.attrs.source == "simulated"
    assert (ds.attrs.backend, ds.attrs.fidelity, ds.attrs.seed) == ("analytic", "chirp", 2020)
    assert ds.rd_db.shape == (2, 2, 16, 32) and ds.attrs.radar.chirps_per_frame == 16
    assert ds.boxes.tolist() == [[0, 0, 0, 1, 6, 11, 22, 31], [0, 1, 0, 1, 6, 11, 22, 31],
                                 [1, 0, 0, 1, 7, 15, 28, 31], [1, 1, 0, 1, 7, 15, 28, 31]]
    scenes = [fs.scene_from_yaml(t) for t in ds.sequences["scene"]]
    assert [len(s.targets) for s in scenes] == [1, 1] and ds.sequences["fidelity"] == ["chirp", "chirp"]
    with open_dataset(path) as lazy:
        assert np.array_equal(lazy.rd_clean_db[1, 1], ds.rd_clean_db[1, 1])
    assert main(["info", str(path)]) == 0 and "format_version 1" in capsys.readouterr().out


def test_a_file_open_for_writing_elsewhere_is_a_clear_error(tmp_path):
    """Reading a file another process holds open for writing (HDF5's file lock) says so."""
    import subprocess
    import sys

    path = tmp_path / "busy.h5"
    with h5py.File(path, "w") as f:
        f["rd_db"] = np.zeros((1, 1, 2, 2), np.float32)
        f.flush()
        code = ("import sys, fmcw_sim as fs\ntry:\n    fs.open_dataset(sys.argv[1])\n"
                "except fs.DatasetError as e:\n    print(e)\n")
        out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=60)
    assert "is open for writing by another process" in out.stdout, out.stdout + out.stderr
