"""Environments drawn per place (dataset config ``environment`` as distributions, issue 31
item 2): reproducible from (seed, place), shared by a place's sequences, stored as plain
environments, impossible layouts drawn again then refused naming the distribution, bad
ranges refused at load, and the radar's height and pitch."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import fmcw_sim as fs
from fmcw_sim import ConfigError
from fmcw_sim._src.environment import Environment

SCENES = Path(__file__).resolve().parents[1] / "scenes"

STREET = {
    "ground": {"material": {"choice": ["concrete", "asphalt"]}, "scattering_coefficient": {"uniform": [0.0, 0.3]}},
    "walls": {"count": {"min": 0, "max": 2}, "distance_m": {"uniform": [3.0, 9.0]}, "length_m": {"uniform": [6, 20]},
              "height_m": {"uniform": [2.5, 6.0]}, "material": {"choice": ["concrete", "glass"]}},
    "cars": {"count": {"min": 0, "max": 4}, "kerb_m": {"uniform": [1.5, 3.0]}},
    "poles": {"count": {"min": 0, "max": 3}, "distance_m": {"uniform": [1.0, 4.0]}},
    "radar": {"height_m": {"uniform": [0.5, 1.5]}, "pitch_deg": {"uniform": [-5.0, 5.0]}},
}


def config(environment=None, **over) -> dict:
    c = {"radar": {"preset": "tef810x-paper", "position_m": [0, 0, 1]}, "frames": 1, "n_sequences": 40,
         "seed": 5, "fidelity": "frame", "backend": "raytrace", "sequences_per_place": 4,
         "environment": STREET if environment is None else environment}
    return c | over


def test_places_are_reproducible_shared_and_independent_of_the_rest():
    """Place p = s // sequences_per_place, drawn from (seed, p) alone: its sequences share it,
    neighbouring places differ, another n_sequences changes no place, and the targets and
    front ends are those of the same config without an environment."""
    cfg = fs.dataset_config_from_dict(config())
    assert cfg.n_places == 10
    envs = [cfg.sequence_scene(s).environment for s in range(40)]
    assert all(envs[s] == envs[4 * (s // 4)] for s in range(40))
    assert len({e.model_dump_json() for e in envs}) == 10
    more = fs.dataset_config_from_dict(config(n_sequences=400))
    assert more.n_places == 100 and more.sequence_scene(13).environment == envs[13]
    free = fs.dataset_config_from_dict(config(environment={}, sequences_per_place=1, backend="analytic"))
    assert free.n_places == 0
    for s in (0, 7, 21):
        assert cfg.sequence_scene(s).targets == free.sequence_scene(s).targets
    again = fs.dataset_config_from_dict(yaml.safe_load(cfg.to_yaml()))  # the config's own YAML reads back
    assert again.sequence_scene(9) == cfg.sequence_scene(9)


def test_a_sequences_stored_scene_holds_its_place_as_a_plain_environment():
    """The scene a dataset stores for a sequence is plain: ground, walls, boxes (cars),
    cylinders (posts) with numbers, and the radar's drawn height and pitch; read back it is
    the same scene."""
    cfg = fs.dataset_config_from_dict(config())
    kinds = set()
    for s in range(0, 40, 4):
        sc = cfg.sequence_scene(s)
        doc = yaml.safe_load(yaml.safe_dump(sc.to_dict()))
        env = doc["environment"]
        assert isinstance(env["ground"]["material"], str) and isinstance(env.get("walls", []), list)
        Environment.model_validate(env)
        assert fs.scene_from_dict(doc) == sc
        kinds |= {k for k in ("walls", "boxes", "cylinders") if env.get(k)}
        z = sc.radar.position_m[2] - sc.environment.ground.height_m
        assert 0.5 <= z <= 1.5 and -5 <= sc.radar.pitch_deg <= 5
    assert kinds == {"walls", "boxes", "cylinders"}


def _rect_corners(x, y, lx, ly):
    return np.array([[x - lx / 2, y - ly / 2], [x + lx / 2, y + ly / 2]])


def test_no_drawn_object_stands_over_the_radar_or_through_another():
    """Over 200 places (cars and walls axis-aligned here, so that plain interval tests check
    the layout independently of the drawing code): no car or post within the clearance of
    the radar, no two cars overlapping, no post inside a car or a wall, no car through a wall."""
    env = {**STREET, "walls": {**STREET["walls"], "distance_m": {"uniform": [2.0, 5.0]}},
           "cars": {**STREET["cars"], "kerb_m": {"uniform": [0.0, 3.0]}},
           "poles": {**STREET["poles"], "distance_m": {"uniform": [0.0, 4.0]}, "along_m": {"uniform": [-1, 8]}}}
    cfg = fs.dataset_config_from_dict(config(env, n_sequences=200, sequences_per_place=1))
    for s in range(200):
        e = cfg.sequence_scene(s).environment
        rects = [_rect_corners(b.position_m[0], b.position_m[1], b.size_m[0], b.size_m[1]) for b in e.boxes]
        rects += [_rect_corners(w.position_m[0], w.position_m[1], w.size_m[0], w.thickness_m) for w in e.walls]
        n_cars = len(e.boxes)
        for i, a in enumerate(rects):
            gap = math.hypot(max(a[0, 0], 0.0, -a[1, 0]), max(a[0, 1], 0.0, -a[1, 1]))  # radar at (0, 0)
            assert gap >= 0.5 - 1e-9, (s, i, gap)
            for j, b in enumerate(rects[:i]):
                if i >= n_cars and j >= n_cars:
                    continue  # walls may meet
                inter = (min(a[1, 0], b[1, 0]) - max(a[0, 0], b[0, 0]), min(a[1, 1], b[1, 1]) - max(a[0, 1], b[0, 1]))
                assert min(inter) <= 1e-9, (s, i, j)
        for c in e.cylinders:
            x, y, r = c.position_m[0], c.position_m[1], c.radius_m
            assert math.hypot(x, y) >= 0.5 + r - 1e-9
            for a in rects:
                dx = max(a[0, 0] - x, 0, x - a[1, 0])
                dy = max(a[0, 1] - y, 0, y - a[1, 1])
                assert math.hypot(dx, dy) >= r - 1e-9


@pytest.mark.parametrize("environment, field, message", [
    ({"poles": {"count": {"min": 1, "max": 1}, "distance_m": 0.0, "along_m": 0.0}}, "environment.poles",
     "the radar"),
    ({"walls": {"count": {"min": 1, "max": 1}, "distance_m": 3.0, "along_m": 5.0, "length_m": 20.0, "height_m": 3.0},
      "cars": {"count": {"min": 1, "max": 1}, "kerb_m": 2.5, "side": "left"}}, "environment.cars", "walls"),
    ({"walls": {"count": {"min": 1, "max": 2}, "distance_m": 3.0, "length_m": 5.0, "height_m": 3.0,
                "material": {"choice": ["concrete", "brick"]}}}, "environment.walls.material", "brick"),
    ({"walls": {"count": {"min": 1, "max": 1}, "distance_m": 3.0, "length_m": {"uniform": [-1, 5]},
                "height_m": 3.0}}, "environment.walls.length_m", "> 0"),
    ({"walls": {"count": {"min": 0, "max": 501}, "distance_m": 3.0, "length_m": 5.0, "height_m": 3.0}},
     "environment.walls.count.max", "less than or equal to 500"),
    ({"cars": {"kerb_m": 2.0, "meshes": "cars"}}, "environment.cars.units", "required with meshes"),
    ({"ground": {"material": "concrete", "scattering_coefficient": {"uniform": [0, 2]}}},
     "environment.ground.scattering_coefficient", r"\[0, 1\]"),
    ({"radar": {"pitch_deg": {"uniform": [-90, 0]}}}, "environment.radar.pitch_deg", r"\[-60, 60\]"),
    ({"cars": {"count": {"min": 1, "max": 1}, "kerb_m": 2.0}, "lamps": {}}, "environment.lamps", "unknown key"),
])
def test_impossible_or_bad_places_are_refused_at_load_naming_the_distribution(environment, field, message):
    """A layout that cannot be (a post on the radar, a car through a wall) is drawn again,
    each object at most max_redraws times, then refused; ranges outside what the field
    takes are refused before any draw. Every error starts with the field's path."""
    with pytest.raises(ConfigError, match=message) as exc:
        fs.dataset_config_from_dict(config(environment))
    assert str(exc.value).startswith(field), str(exc.value)


def test_sequences_per_place_needs_a_drawn_environment():
    with pytest.raises(ConfigError, match="draws no environment") as exc:
        fs.dataset_config_from_dict(config({"ground": {"material": "concrete"}}))
    assert str(exc.value).startswith("sequences_per_place")
    plain = fs.dataset_config_from_dict(config({"ground": {"material": "concrete"}}, sequences_per_place=1))
    assert plain.n_places == 1 and isinstance(plain.environment, Environment)


def test_car_meshes_are_drawn_from_a_folder_and_stand_on_the_ground(tmp_path):
    """cars.meshes: each car one of the folder's files, in its units, its footprint's centre
    on the drawn slot and its lowest point on the ground; the footprint is the file's."""
    import trimesh

    folder = tmp_path / "cars"
    folder.mkdir()
    for name, ext in (("hatch", (3900, 1750, 1450)), ("estate", (4700, 1850, 1500))):
        m = trimesh.creation.box(extents=ext)
        m.apply_translation([1000.0, 200.0, 300.0])  # the file's origin is not the car's centre
        m.export(str(folder / f"{name}.ply"))
    env = {"ground": {"material": "concrete", "height_m": 0.2},
           "cars": {"count": {"min": 3, "max": 3}, "kerb_m": 2.0, "side": "right", "meshes": "cars", "units": "mm"}}
    cfg = fs.dataset_config_from_dict(config(env, sequences_per_place=1), base_dir=tmp_path)
    from fmcw_sim._src.environment import mesh_world

    files = set()
    for s in range(6):
        e = cfg.sequence_scene(s).environment
        assert len(e.meshes) == 3 and not e.boxes
        for m in e.meshes:
            v, _ = mesh_world(m, tmp_path)
            files.add(Path(m.file).name)
            assert v[:, 2].min() == pytest.approx(0.2)
            assert v[:, 1].max() == pytest.approx(-2.0)  # the near side on the kerb line
    assert files == {"hatch.ply", "estate.ply"}


@pytest.mark.parametrize("units, ok", [("mm", True), ("m", False), ("cm", False)])
def test_car_meshes_in_the_wrong_units_are_refused_naming_units(tmp_path, units, ok):
    """A car file in millimetres read as metres is a car of kilometres (or of centimetres
    read as millimetres): refused at load, naming environment.cars.units and the file."""
    import trimesh

    folder = tmp_path / "cars"
    folder.mkdir()
    trimesh.creation.box(extents=(4300, 1800, 1500)).export(str(folder / "saloon.ply"))
    env = {"cars": {"count": {"min": 1, "max": 1}, "kerb_m": 2.0, "meshes": "cars", "units": units}}
    if ok:
        fs.dataset_config_from_dict(config(env, sequences_per_place=1), base_dir=tmp_path)
        return
    with pytest.raises(ConfigError, match="saloon.ply is 4300 m long") if units == "m" else \
            pytest.raises(ConfigError, match="saloon.ply is 43 m long") as exc:
        fs.dataset_config_from_dict(config(env, sequences_per_place=1), base_dir=tmp_path)
    assert str(exc.value).startswith("environment.cars.units")


def test_radar_pitch_turns_the_antenna_pattern():
    """A boresight pitched up by p sees the direction of elevation p as boresight, and the
    horizontal as elevation -p (Gaussian pattern: exp(-4 ln2 (el / theta_el)^2))."""
    radar = fs.load_preset("tef810x-paper").model_copy(update={
        "antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 100.0, "elevation_beamwidth_deg": 20.0,
        "pitch_deg": 10.0})
    up = np.array([math.cos(math.radians(10)), 0.0, math.sin(math.radians(10))])
    assert radar.pattern_gain(up) == pytest.approx(1.0)
    assert radar.pattern_gain(np.array([1.0, 0.0, 0.0])) == pytest.approx(math.exp(-4 * math.log(2) * 0.25))


def test_info_says_how_many_places_a_config_gives(capsys):
    from fmcw_sim.cli import main

    assert main(["info", str(SCENES / "streets_dataset.yaml")]) == 0
    out = capsys.readouterr().out
    assert "200 distinct places drawn (one per 5 sequences" in out and "sequence 0's place: ground" in out
    cfg = fs.load_dataset_config(SCENES / "streets_dataset.yaml")
    assert cfg.n_places == 200 and len({cfg.sequence_scene(5 * p).environment.model_dump_json()
                                        for p in range(20)}) == 20


def test_drawn_streets_render_reproducibly_at_the_analytic_levels(tmp_path):
    """render-dataset of drawn streets with the image method: the same seed gives the same
    bytes in every table (maps, clean maps, boxes, truths, scenes; the timing attributes
    differ), another seed other places and other maps."""
    cfg = fs.load_dataset_config(SCENES / "streets_dataset.yaml").with_overrides(
        n_sequences=2, frames=1, sequences_per_place=1, backend="analytic", fidelity="rd-direct")
    runs = []
    for name, c in (("a", cfg), ("b", cfg), ("c", cfg.with_overrides(seed=cfg.seed + 1))):
        d = fs.read_dataset(fs.render_dataset_to_file(c, tmp_path / f"{name}.h5"))
        runs.append((d.rd_db.tobytes(), d.rd_clean_db.tobytes(), d.boxes.tobytes(), d.targets.tobytes(),
                     tuple(d.sequences["scene"])))
    assert runs[0] == runs[1]
    assert runs[0][0] != runs[2][0] and runs[0][4] != runs[2][4]
