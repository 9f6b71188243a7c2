"""Randomised datasets: reproducible, resumable, distributions as configured."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

import fmcw_sim as fs
from fmcw_sim import dataset_config_from_dict, load_dataset_config, render_dataset_to_file
from fmcw_sim._src import jobs  # the crash test replaces the job's frame renderer
from fmcw_sim.cli import main


CONFIG = {
    "radar": {"preset": "tef810x-paper"},
    "frames": 3,
    "n_sequences": 6,
    "seed": 5,
    "objects": {"min": 1, "max": 2},
    "class_mix": {"pedestrian": 1.0, "cyclist": 1.0},
    "start_range_m": {"uniform": [3.0, 10.0]},
    "heading": {"towards": 0.5, "spread_deg": 10.0},
    "pedestrian": {"speed_mps": {"uniform": [0.8, 1.6]}},
    "cyclist": {"speed_mps": {"uniform": [2.0, 5.0]}, "n_spokes": 16},
}


def test_same_seed_same_dataset_and_labels_match_the_scenes(tmp_path):
    cfg = dataset_config_from_dict(CONFIG)
    a = fs.read_dataset(render_dataset_to_file(cfg, tmp_path / "a.h5"))
    b = fs.read_dataset(render_dataset_to_file(cfg, tmp_path / "b.h5"))
    assert a.rd_db.shape == (6, 3, 128, 128)
    assert np.array_equal(a.rd_db, b.rd_db) and np.array_equal(a.boxes, b.boxes)
    with h5py.File(tmp_path / "a.h5") as f:
        texts = [t.decode() for t in f["sequence_scenes"][...]]
    for s, text in enumerate(texts):
        scene = fs.scene_from_yaml(text)
        assert scene == cfg.sequence_scene(s)
        assert 1 <= len(scene.targets) <= 2
        rows = a.targets[a.targets[:, 0] == s]
        assert len(rows) == 3 * len(scene.targets)
        names = {t.class_name for t in scene.targets}
        assert {fs.CLASSES[int(c)] for c in rows[:, 3]} == names
    other = fs.read_dataset(render_dataset_to_file(
        dataset_config_from_dict({**CONFIG, "seed": 6}), tmp_path / "c.h5"))
    assert not np.array_equal(a.rd_clean_db, other.rd_clean_db)


def test_progress_goes_to_a_log_as_lines(tmp_path, capsys, monkeypatch):
    """Where stderr is not a terminal (a log file, CI) a progress bar would show nothing
    until the end: the render says how far it is in lines instead, and at its end."""
    monkeypatch.setattr(jobs, "_LOG_EVERY_S", 0.0)
    render_dataset_to_file(dataset_config_from_dict({**CONFIG, "n_sequences": 2, "frames": 1}), tmp_path / "a.h5",
                           progress=True)
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("rendering dataset: ")]
    assert lines and lines[-1].startswith("rendering dataset: 2/2 in ") and "left)" in lines[-1]


def test_distributions_are_respected():
    cfg = dataset_config_from_dict({**CONFIG, "n_sequences": 300, "heading": {"towards": 1.0, "spread_deg": 0.0}})
    peds, cycs, ranges = [], [], []
    for s in range(300):
        for t in cfg.sequence_scene(s).targets:
            (peds if t.class_name == "pedestrian" else cycs).append(t.speed_mps)
            r = np.hypot(t.position_m[0], t.position_m[1])
            ranges.append(r)
            # towards with no spread: heading points back at the radar
            bearing = np.degrees(np.arctan2(t.position_m[1], t.position_m[0]))
            assert (t.heading_deg - bearing - 180.0 + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-9)
    assert 0.8 <= min(peds) and max(peds) <= 1.6 and 2.0 <= min(cycs) and max(cycs) <= 5.0
    assert 3.0 <= min(ranges) and max(ranges) <= 10.0
    assert 0.4 < len(peds) / (len(peds) + len(cycs)) < 0.6


def test_interrupted_dataset_resumes(tmp_path, monkeypatch):
    cfg = dataset_config_from_dict(CONFIG)
    real = jobs.render_frame
    count = {"n": 0}

    def dying(scene, f, **kw):
        count["n"] += 1
        if count["n"] == 8:
            raise KeyboardInterrupt
        return real(scene, f, **kw)

    monkeypatch.setattr(jobs, "render_frame", dying)
    with pytest.raises(KeyboardInterrupt):
        render_dataset_to_file(cfg, tmp_path / "a.h5")
    assert not (tmp_path / "a.h5").exists()
    monkeypatch.setattr(jobs, "render_frame", real)
    resumed = fs.read_dataset(render_dataset_to_file(cfg, tmp_path / "a.h5"))
    fresh = fs.read_dataset(render_dataset_to_file(cfg, tmp_path / "b.h5"))
    assert np.array_equal(resumed.rd_db, fresh.rd_db) and np.array_equal(resumed.boxes, fresh.boxes)


def test_cli_render_dataset_with_overrides(tmp_path, capsys):
    rc = main(["render-dataset", str(fs_root() / "scenes" / "paper_dataset.yaml"), "-o", str(tmp_path / "d.h5"),
               "--n-sequences", "3", "--frames", "2", "--seed", "1", "--no-progress", "--preview",
               str(tmp_path / "d.png")])
    assert rc == 0
    ds = fs.read_dataset(tmp_path / "d.h5")
    assert ds.rd_db.shape[:2] == (3, 2) and ds.attrs.seed == 1
    assert (tmp_path / "d.png").exists()


@pytest.mark.parametrize("change, field", [
    ({"objects": {"min": 3, "max": 1}}, "objects.max"),
    ({"class_mix": {"pedestrian": -1.0}}, "class_mix"),
    ({"class_mix": {"tank": 1.0}}, "class_mix"),
    ({"start_range_m": {"uniform": [5.0, 2.0]}}, "start_range_m"),
    ({"pedestrian": {"height_m": {"gauss": [1.7, 0.1]}}}, "pedestrian.height_m"),
    ({"cyclist": {"n_spokes": 0}}, "cyclist.n_spokes"),
    ({"n_sequences": 0}, "n_sequences"),
    ({"colour": "red"}, "colour"),
    ({"backend": "analytic", "environment": {"meshes": [{"file": "car.ply", "units": "m", "material": "metal"}]}},
     "backend"),
    # distributions are checked at load against the field they feed (named by the config's keys)
    ({"cyclist": {"gear_ratio": {"uniform": [0, 0]}}}, "cyclist.gear_ratio"),
    ({"cyclist": {"gear_ratio": {"uniform": [0.01, 1.0]}}}, "cyclist.gear_ratio"),  # 1.7e4 rpm at 6 m/s
    ({"pedestrian": {"height_m": {"normal": [1.72, 3.0]}}}, "pedestrian.height_m"),  # no clip: any height
    ({"pedestrian": {"height_m": {"normal": [1.72, 0.1], "clip": [2.0, 1.5]}}}, "pedestrian.height_m.clip"),
    ({"start_range_m": {"uniform": [30.0, 40.0]}}, "start_range_m"),  # beyond the unambiguous range
    ({"cyclist": {"speed_mps": {"uniform": [2.0, 40.0]}}}, "cyclist.speed_mps"),
    ({"azimuth_deg": 1e300}, "azimuth_deg"),
    ({"backend": "raytrace", "environment": {"ground": {"material": "brick"}}}, "environment.ground.material"),
    ({"backend": "raytrace", "raytrace": {"max_depth": 0}}, "raytrace.max_depth"),
])
def test_bad_dataset_config_names_the_field(change, field):
    with pytest.raises(fs.ConfigError) as info:
        dataset_config_from_dict({**CONFIG, **change})
    assert field in str(info.value)


def test_missing_config_file_is_a_clear_error(tmp_path):
    with pytest.raises(fs.ConfigError, match="does not exist"):
        load_dataset_config(tmp_path / "nope.yaml")


def fs_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[1]
