"""Importers of labelled RD maps (``fmcw-sim import-rd``): fixtures written here in the
plain layout and in CARRADA's published layout (valeoai/carrada_dataset:
annotations_frame_oriented.json, <recording>/range_doppler_numpy/<frame>.npy of
shape (n_range, n_doppler))."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmcw_sim.boxes import Box
from fmcw_sim.dataset import DatasetError, open_dataset

import fmcw_sim as fs
from fmcw_sim import cli

RADAR = {"preset": "tef810x-paper", "samples_per_chirp": 64, "sample_rate_hz": 640000.0, "chirps_per_frame": 32,
         "range_bins": 32}


@pytest.fixture()
def radar():
    return fs.radar_from_dict(RADAR)


def write_plain(root, n_frames=(6, 5), boxes_format="csv"):
    rng = np.random.default_rng(0)
    rows = []
    for k, n in enumerate(n_frames):
        rec = root / f"rec{k}"
        rec.mkdir(parents=True)
        for f in range(n):
            m = rng.normal(-90, 2, (32, 32)).astype(np.float32)
            m[10 + f, 4 + k] = -40.0
            np.save(rec / f"{f:04d}.npy", m)
            rows.append({"recording": f"rec{k}", "frame": f"{f:04d}", "class": "pedestrian" if k == 0 else "cyclist",
                         "doppler_lo": 9 + f, "doppler_hi": 11 + f, "range_lo": 3 + k, "range_hi": 5 + k,
                         "target": 7})
    if boxes_format == "csv":
        keys = list(rows[0])
        (root / "boxes.csv").write_text(",".join(keys) + "\n" + "".join(
            ",".join(str(r[k]) for k in keys) + "\n" for r in rows))
    else:
        (root / "boxes.json").write_text(json.dumps(rows))
    return rows


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_plain_layout_imports_maps_and_boxes(tmp_path, radar, fmt):
    write_plain(tmp_path / "in", boxes_format=fmt)
    out = fs.import_rd_maps_to_file(tmp_path / "in", "plain", radar, tmp_path / "m.h5", frames=5)
    ds = open_dataset(out)
    assert ds.attrs.source == "measured" and ds.rd_clean_db is None
    assert (ds.n_sequences, ds.n_frames, *ds.map_shape) == (2, 5, 32, 32)
    assert ds.attrs.extra["frames_dropped"] == 1          # rec0's 6th frame
    b = ds.frame_boxes(0, 3)
    assert b[:, Box.DOPPLER_LO:].tolist() == [[12, 14, 3, 5]] and ds.classes[b[0, Box.CLASS_ID]] == "pedestrian"
    assert ds.classes[ds.frame_boxes(1, 0)[0, Box.CLASS_ID]] == "cyclist"
    assert np.asarray(ds.rd_db[0, 3])[13, 4] == pytest.approx(-40.0)


def test_plain_layout_power_values_become_db(tmp_path, radar):
    rec = tmp_path / "in" / "r"
    rec.mkdir(parents=True)
    for f in range(5):
        np.save(rec / f"{f}.npy", np.full((32, 32), 1e-9))
    (tmp_path / "in" / "boxes.json").write_text("[]")
    ds = open_dataset(fs.import_rd_maps_to_file(tmp_path / "in", "plain", radar, tmp_path / "m.h5", values="power"))
    assert np.asarray(ds.rd_db[0, 0]) == pytest.approx(np.full((32, 32), -90.0), abs=1e-4)


def write_carrada(root, frames=7, car=True):
    rec = root / "2020-02-28-13-09-58"
    (rec / "range_doppler_numpy").mkdir(parents=True)
    rng = np.random.default_rng(1)
    ann = {rec.name: {}}
    for f in range(frames):
        m = rng.normal(50, 1, (32, 32))          # (range, Doppler), dB
        m[8, 20] = 90.0
        np.save(rec / "range_doppler_numpy" / f"{f:06d}.npy", m)
        inst = {"3": {"range_doppler": {"box": [[7, 19], [9, 21]], "label": 1, "dense": []},
                      "range_angle": {"box": [[0, 0], [1, 1]], "label": 1}}}
        if car and f == 1:
            inst["4"] = {"range_doppler": {"box": [[20, 2], [22, 4]], "label": 3}}
        ann[rec.name][f"{f:06d}"] = inst
    (root / "annotations_frame_oriented.json").write_text(json.dumps(ann))
    return rec.name


def test_carrada_layout_transposes_and_maps_labels(tmp_path, radar):
    write_carrada(tmp_path / "c")
    ds = open_dataset(fs.import_rd_maps_to_file(tmp_path / "c", "carrada", radar, tmp_path / "c.h5"))
    assert (ds.n_sequences, ds.n_frames) == (1, 5)
    assert ds.attrs.extra["boxes_dropped"] == 1 and ds.attrs.extra["frames_dropped"] == 2
    m = np.asarray(ds.rd_db[0, 2])
    assert m[20, 8] == pytest.approx(90.0)                # (range 8, Doppler 20) -> row 20, column 8
    b = ds.frame_boxes(0, 1)
    assert b[:, Box.DOPPLER_LO:].tolist() == [[19, 21, 7, 9]] and ds.classes[b[0, Box.CLASS_ID]] == "pedestrian"
    assert b[0, Box.TARGET] == 3


def test_carrada_flip_doppler(tmp_path, radar):
    write_carrada(tmp_path / "c", car=False)
    ds = open_dataset(fs.import_rd_maps_to_file(tmp_path / "c", "carrada", radar, tmp_path / "c.h5",
                                                flip_doppler=True))
    assert ds.frame_boxes(0, 0)[:, Box.DOPPLER_LO:Box.DOPPLER_HI + 1].tolist() == [[31 - 21, 31 - 19]]
    assert np.asarray(ds.rd_db[0, 0])[31 - 20, 8] == pytest.approx(90.0)


@pytest.mark.parametrize("case, message", [
    ("no_boxes", "no boxes.csv or boxes.json"),
    ("bad_class", "unknown class 'car'"),
    ("wrong_size", r"map of shape \(16, 32\); the radar's maps are \(32, 32\)"),
    ("box_outside", "range_hi = 40 is outside 0..31"),
    ("too_few", "no recording has 5 frames"),
])
def test_plain_layout_bad_input(tmp_path, radar, case, message):
    root = tmp_path / "in"
    rows = write_plain(root, n_frames=(5,) if case != "too_few" else (3,))
    if case == "no_boxes":
        (root / "boxes.csv").unlink()
    elif case == "bad_class":
        (root / "boxes.csv").write_text("recording,frame,class,doppler_lo,doppler_hi,range_lo,range_hi\n"
                                        "rec0,0000,car,1,2,1,2\n")
    elif case == "wrong_size":
        np.save(root / "rec0" / "0002.npy", np.zeros((16, 32)))
    elif case == "box_outside":
        r = dict(rows[0], range_hi=40)
        (root / "boxes.json").write_text(json.dumps([r]))
        (root / "boxes.csv").unlink()
    with pytest.raises(DatasetError, match=message):
        fs.import_rd_maps_to_file(root, "plain", radar, tmp_path / "m.h5")
    assert not (tmp_path / "m.h5").exists()


def test_import_rd_cli(tmp_path, capsys):
    import yaml

    write_carrada(tmp_path / "c")
    (tmp_path / "radar.yaml").write_text(yaml.safe_dump(RADAR))
    rc = cli.main(["import-rd", str(tmp_path / "c"), "--layout", "carrada", "--radar", str(tmp_path / "radar.yaml"),
                   "-o", str(tmp_path / "c.h5")])
    assert rc == 0 and open_dataset(tmp_path / "c.h5").n_sequences == 1
    rc = cli.main(["import-rd", str(tmp_path / "c"), "--layout", "nope", "--radar", str(tmp_path / "radar.yaml"),
                   "-o", str(tmp_path / "d.h5")])
    assert rc == 2 and "layout 'nope' is not known (allowed: plain, carrada)" in capsys.readouterr().err
