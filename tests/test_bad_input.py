"""Malformed scenes and CLI arguments fail cleanly.

Each case is a valid base scene (``tef810x-paper`` preset, one point target) with
one defect, or a valid scene with one bad CLI argument. For every case,
``fmcw-sim render`` (and ``fmcw-sim info`` for scene cases) must:

* exit non-zero, without a traceback;
* print exactly one error line on stderr (``fmcw-sim: warning:`` lines aside)
  that names the offending field by its path (``targets[0].position_m``); for
  whole-document faults (no field) it must name the fault or the file instead;
* leave nothing behind beside ``scene.yaml``: no ``out.h5``, no
  ``out.h5.partial``, no preview.

The cases under "regressions" once crashed with a traceback.
"""

from __future__ import annotations

import warnings

import pytest

import fmcw_sim as fs
from fmcw_sim.cli import main

BASE = """\
radar: {preset: tef810x-paper}
frames: 2
seed: 0
targets:
  - type: point
    position_m: [5.0, 0.0, 1.0]
    velocity_mps: [0.0, 0.0, 0.0]
    rcs_dbsm: 0.0
noise: {thermal: true}
"""


def sub(old: str, new: str) -> str:
    """BASE with one (unique) piece of text replaced."""
    assert BASE.count(old) == 1, old
    return BASE.replace(old, new)


def radar(extra: str) -> str:
    """BASE with ``extra`` (``key: value``) added to the radar mapping."""
    return sub("preset: tef810x-paper}", f"preset: tef810x-paper, {extra}}}")


def target(key: str, value: str) -> str:
    """BASE with the target's ``key`` set to ``value`` (added if absent)."""
    line = {"position_m": "position_m: [5.0, 0.0, 1.0]", "velocity_mps": "velocity_mps: [0.0, 0.0, 0.0]",
            "rcs_dbsm": "rcs_dbsm: 0.0", "type": "type: point"}.get(key)
    if line is None:
        return sub("    rcs_dbsm: 0.0\n", f"    rcs_dbsm: 0.0\n    {key}: {value}\n")
    return sub(line, f"{key}: {value}")


def moving(kind: str, **fields) -> str:
    """A scene with one pedestrian or cyclist whose keys are overridden."""
    base = {"type": kind, "position_m": "[5.0, 0.0, 0.0]", "heading_deg": "180.0", "speed_mps": "1.2"}
    base.update({k: str(v) for k, v in fields.items()})
    body = "\n".join(f"    {k}: {v}" for k, v in base.items())
    return f"radar: {{preset: tef810x-paper}}\nframes: 2\ntargets:\n  -{body[3:]}\n"


# (scene YAML, substring the error line must contain: the field path, or for a
# whole-document fault the fault or file name)
SCENE_CASES = [
    # keys
    pytest.param(BASE + "speed: 3\n", "speed", id="unknown-top-level-key"),
    pytest.param(target("colour", "red"), "targets[0].colour", id="unknown-target-key"),
    pytest.param(radar("antennas: 4"), "radar.antennas", id="unknown-radar-key"),
    pytest.param(BASE.split("\n", 1)[1], "radar", id="missing-radar"),
    pytest.param(sub("tef810x-paper", "tef9999"), "radar.preset", id="unknown-preset"),
    pytest.param(BASE + "frames: 3\n", "duplicate key 'frames'", id="duplicate-key"),
    # types
    pytest.param(sub("frames: 2", 'frames: "five"'), "frames", id="frames-string"),
    pytest.param(sub("frames: 2", "frames: 2.5"), "frames", id="frames-float"),
    pytest.param(sub("frames: 2", "frames: true"), "frames", id="frames-bool"),
    pytest.param(radar("bandwidth_hz: 1.5 GHz"), "radar.bandwidth_hz", id="number-as-string"),
    pytest.param(radar("bandwidth_hz: true"), "radar.bandwidth_hz", id="number-as-bool"),
    pytest.param(target("rcs_dbsm", "true"), "targets[0].rcs_dbsm", id="target-number-as-bool"),
    pytest.param(sub("noise: {thermal: true}", 'noise: {thermal: "yes"}'), "noise.thermal", id="thermal-string"),
    pytest.param(sub("radar: {preset: tef810x-paper}", "radar: tef810x-paper"), "radar", id="radar-not-mapping"),
    pytest.param(BASE.split("targets:")[0] + "targets: {type: point, position_m: [5.0, 0.0, 1.0]}\n"
                 "noise: {thermal: true}\n", "targets", id="targets-not-list"),
    pytest.param(BASE.split("targets:")[0] + "targets: [5]\n", "targets[0]", id="target-not-mapping"),
    # values
    pytest.param(sub("frames: 2", "frames: 0"), "frames", id="frames-zero"),
    pytest.param(sub("seed: 0", "seed: -1"), "seed", id="seed-negative"),
    pytest.param(radar("range_bins: -4"), "radar.range_bins", id="range-bins-negative"),
    pytest.param(radar("bandwidth_hz: -1.5e9"), "radar.bandwidth_hz", id="bandwidth-negative"),
    pytest.param(radar("bandwidth_hz: .nan"), "radar.bandwidth_hz", id="radar-nan"),
    pytest.param(radar("carrier_frequency_hz: .inf"), "radar.carrier_frequency_hz", id="radar-inf"),
    pytest.param(target("position_m", "[.nan, 0.0, 1.0]"), "targets[0].position_m", id="target-nan"),
    pytest.param(target("velocity_mps", "[-.inf, 0.0, 0.0]"), "targets[0].velocity_mps", id="target-inf"),
    pytest.param(target("position_m", "[5.0, 0.0]"), "targets[0].position_m", id="position-2-elements"),
    pytest.param(target("type", "car"), "targets[0].type", id="unknown-target-type"),
    pytest.param(radar("sampling: iq"), "radar.sampling", id="sampling-iq"),
    pytest.param(radar("window: kaiser"), "radar.window", id="window-kaiser"),
    pytest.param(BASE + "environment: {mesh: street.obj}\n", "environment", id="environment-non-empty"),
    # cross-field consistency
    pytest.param(radar("chirp_interval_s: 50.0e-6"), "chirp_interval_s", id="adc-window-too-long"),
    pytest.param(radar("frame_rate_hz: 100"), "frame_rate_hz", id="chirps-exceed-frame"),
    pytest.param(radar("range_bins: 300"), "range_bins", id="range-bins-over-256"),
    pytest.param(target("position_m", "[30.0, 0.0, 1.0]"), "targets[0].position_m", id="target-beyond-max-range"),
    # whole document
    pytest.param(sub("{preset: tef810x-paper}", "{preset: tef810x-paper"), "not valid YAML", id="unclosed-bracket"),
    pytest.param("", "mapping", id="empty-file"),
    pytest.param("- radar: {preset: tef810x-paper}\n- frames: 2\n", "mapping", id="scene-is-list"),
    # pedestrians and cyclists: each names the field and the allowed range
    pytest.param(moving("pedestrian", height_m=2.8), "targets[0].height_m", id="pedestrian-too-tall"),
    pytest.param(moving("pedestrian", height_m=0.3), "targets[0].height_m", id="pedestrian-too-short"),
    pytest.param(moving("pedestrian", speed_mps=3.0, height_m=1.7), "targets[0].speed_mps", id="walking-rv-above-3"),
    pytest.param(moving("pedestrian", speed_mps=-1.0), "targets[0].speed_mps", id="walking-negative-speed"),
    pytest.param(moving("pedestrian", gait_phase=1.5), "targets[0].gait_phase", id="gait-phase-past-1"),
    pytest.param(moving("pedestrian", arms="waving"), "targets[0].arms", id="arms-unknown"),
    pytest.param(moving("pedestrian", waypoints_m="[[3.0, 1.0]]"), "targets[0].heading_deg",
                 id="heading-with-waypoints"),
    pytest.param(moving("cyclist", n_spokes=0), "targets[0].n_spokes", id="zero-spokes"),
    pytest.param(moving("cyclist", gear_ratio=-2.0), "targets[0].gear_ratio", id="negative-gear-ratio"),
    pytest.param(moving("cyclist", wheel_radius_m=3.4), "targets[0].wheel_radius_m", id="wheel-radius-in-dm"),
    pytest.param(moving("cyclist", coasting="maybe"), "targets[0].coasting", id="coasting-not-bool"),
    pytest.param(moving("cyclist", pedals=2), "targets[0].pedals", id="cyclist-unknown-key"),
    # regressions: these once crashed with a traceback instead of a one-line error
    pytest.param(sub("{preset: tef810x-paper}", "{preset: [tef810x-paper]}"), "radar.preset", id="preset-is-list"),
    pytest.param(BASE + "? [a, b]\n: 1\n", "not valid YAML", id="unhashable-key"),
    pytest.param(radar("bandwidth_hz: 1" + "0" * 400), "radar.bandwidth_hz", id="huge-int"),
    pytest.param(radar("bandwidth_hz: 1.0e-300"), "radar.bandwidth_hz", id="derived-infinite"),
]

# (changes to the render arguments, substring the error line must contain)
CLI_CASES = [
    pytest.param({"extra": ["--frames", "0"]}, "frames", id="frames-override-zero"),
    pytest.param({"extra": ["--seed", "-1"]}, "seed", id="seed-override-negative"),
    pytest.param({"out": "out.txt"}, "-o/--output", id="output-not-h5"),
    pytest.param({"preview": "p.jpg"}, "--preview", id="preview-not-png-gif"),
    pytest.param({"scene": "missing.yaml"}, "missing.yaml", id="scene-file-missing"),
]


def render_argv(tmp_path, scene="scene.yaml", out="out.h5", preview="p.png", extra=()):
    return ["render", str(tmp_path / scene), "-o", str(tmp_path / out), "--no-progress",
            "--preview", str(tmp_path / preview), *extra]


def check_fails(argv, expected, tmp_path, capsys):
    rc = main(argv)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("fmcw-sim: warning:")]
    assert rc != 0
    assert len(lines) == 1 and lines[0].strip(), lines
    assert expected in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.yaml"]


@pytest.mark.parametrize("command", ["render", "info"])
@pytest.mark.parametrize("text, expected", SCENE_CASES)
def test_bad_scene(command, text, expected, tmp_path, capsys):
    (tmp_path / "scene.yaml").write_text(text)
    argv = render_argv(tmp_path) if command == "render" else ["info", str(tmp_path / "scene.yaml")]
    check_fails(argv, expected, tmp_path, capsys)


@pytest.mark.parametrize("change, expected", CLI_CASES)
def test_bad_cli_argument(change, expected, tmp_path, capsys):
    (tmp_path / "scene.yaml").write_text(BASE)
    check_fails(render_argv(tmp_path, **change), expected, tmp_path, capsys)


def test_base_scene_is_valid(tmp_path):
    """The table's defects are the only faults: the base scene loads without warnings."""
    (tmp_path / "scene.yaml").write_text(BASE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(fs.load_scene(tmp_path / "scene.yaml").targets) == 1


@pytest.mark.parametrize("field, fields", [
    pytest.param("carrier_frequency_hz", {"carrier_frequency_hz": 77}, id="carrier-in-GHz"),
    pytest.param("bandwidth_hz", {"bandwidth_hz": 1.5}, id="bandwidth-in-GHz"),
    pytest.param("chirp_interval_s", {"chirp_interval_s": 146.0, "chirps_per_frame": 1, "frame_rate_hz": 1e-3},
                 id="chirp-interval-in-us"),
])
def test_unit_mistake_warns(field, fields):
    """A valid but implausible value loads, with a UserWarning naming the field."""
    with pytest.warns(UserWarning, match=rf"radar\.{field} = ") as record:
        radar = fs.radar_from_dict({"preset": "tef810x-paper", **fields})
    assert getattr(radar, field) == fields[field]
    assert [str(w.message).split(" = ")[0] for w in record] == [f"radar.{field}"]


@pytest.mark.parametrize("text, field", [
    pytest.param(radar("bandwidth_hz: 1.5 GHz"), "radar.bandwidth_hz", id="radar-number"),
    pytest.param(target("position_m", "[.nan, 0.0, 1.0]"), "targets[0].position_m[0]", id="target-vector"),
])
def test_error_field_is_exact_path(text, field, tmp_path):
    (tmp_path / "scene.yaml").write_text(text)
    with pytest.raises(fs.ConfigError) as info:
        fs.load_scene(tmp_path / "scene.yaml")
    assert info.value.field == field


# ------------------------------------------------------------------ environments (ray tracing)
ENV_BASE = BASE + "backend: raytrace\n"
BOX_M = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n" \
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n" \
        "0 0 0\n{s} 0 0\n{s} {s} 0\n0 {s} {s}\n3 0 1 2\n3 0 2 3\n"


def env(section: str) -> str:
    return ENV_BASE + f"environment:\n  {section}\n"


# (scene YAML, extra files {name: text}, substring of the error line)
ENV_CASES = [
    pytest.param(env("ground: {material: unobtainium}"), {}, "environment.ground.material", id="unknown-material"),
    pytest.param(env("walls: [{position_m: [8, 0, 1], size_m: [4, 2], material: brick}]"), {},
                 "environment.walls[0].material", id="material-undefined-at-77GHz"),
    pytest.param(env("meshes: [{file: nowhere.ply, units: m, material: metal}]"), {},
                 "environment.meshes[0].file", id="mesh-missing"),
    pytest.param(env("meshes: [{file: junk.ply, units: m, material: metal}]"), {"junk.ply": "hello, not a mesh\n"},
                 "environment.meshes[0].file", id="mesh-not-a-mesh"),
    pytest.param(env("meshes: [{file: car.stl, units: m, material: metal}]"), {"car.stl": "solid x\nendsolid x\n"},
                 "environment.meshes[0].file", id="mesh-wrong-format"),
    pytest.param(env("meshes: [{file: car_mm.ply, units: m, material: metal}]"), {"car_mm.ply": BOX_M.format(s=4500)},
                 "environment.meshes[0].units", id="mesh-in-mm-declared-m"),
    pytest.param(env("meshes: [{file: tiny.ply, units: mm, material: metal}]"), {"tiny.ply": BOX_M.format(s=2)},
                 "environment.meshes[0].units", id="mesh-absurdly-small"),
    pytest.param(env("meshes: [{file: car.ply, material: metal}]"), {"car.ply": BOX_M.format(s=4)},
                 "environment.meshes[0].units", id="mesh-units-missing"),
    pytest.param(env("meshes: [{file: car.ply, units: km, material: metal}]"), {"car.ply": BOX_M.format(s=4)},
                 "environment.meshes[0].units", id="mesh-units-unknown"),
    pytest.param(env("walls: [{position_m: [8, 0, 1], size_m: [-4, 2], material: concrete}]"), {},
                 "environment.walls[0]", id="wall-negative-size"),
    pytest.param(env("trees: []"), {}, "environment.trees", id="environment-unknown-key"),
    pytest.param(env("ground: {material: concrete, scattering_coefficient: 1.5}"), {},
                 "environment.ground.scattering_coefficient", id="scattering-coefficient-above-1"),
    pytest.param(env("materials: {mud: {relative_permittivity: 0.5, conductivity_s_per_m: 1}}"), {},
                 "environment.materials.mud.relative_permittivity", id="custom-permittivity-below-1"),
    pytest.param(BASE + "backend: analytic\nfidelity: raytrace\n", {}, "fidelity",
                 id="deprecated-raytrace-fidelity-with-analytic-backend"),
    pytest.param(BASE + "backend: sionna\n", {}, "backend", id="backend-unknown"),
    pytest.param(ENV_BASE + "raytrace: {retrace_every_chirps: 0}\n", {}, "raytrace.retrace_every_chirps",
                 id="retrace-zero"),
    pytest.param(ENV_BASE + "raytrace: {device: tpu}\n", {}, "raytrace.device", id="raytrace-device-unknown"),
]


@pytest.mark.parametrize("command", ["render", "info"])
@pytest.mark.parametrize("text, files, expected", ENV_CASES)
def test_bad_environment(command, text, files, expected, tmp_path, capsys):
    (tmp_path / "scene.yaml").write_text(text)
    for name, body in files.items():
        (tmp_path / name).write_text(body)
    argv = render_argv(tmp_path) if command == "render" else ["info", str(tmp_path / "scene.yaml")]
    rc = main(argv)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("fmcw-sim: warning:")]
    assert rc != 0
    assert len(lines) == 1 and expected in lines[0], lines
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["scene.yaml", *files])
