"""Ray-traced backend (Sionna RT) against closed forms and the analytic backend.

Each scene is tiny (one point target, a plane or a wall) so that a case costs one JIT
compilation (1-2 s on a 2-core CPU) and a few traces. Skipped where Sionna RT or a
libLLVM >= 19 is missing (``.ci/run`` installs both).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy import constants

import fmcw_sim as fs
from fmcw_sim._src.core.paths import Paths
from fmcw_sim._src.core.processing import power_db, range_doppler_spectrum
from fmcw_sim._src.core.synthesis import synthesize_if
from fmcw_sim import clean_map_db
from fmcw_sim._src.materials import ITU_MATERIALS, fresnel_reflection, material_properties
from fmcw_sim import backend_for



def _ray_tracer_available() -> bool:
    try:
        import importlib.util

        from fmcw_sim._src.raytrace.llvm import find_libllvm

        if importlib.util.find_spec("sionna") is None:
            return False
        find_libllvm()
        return True
    except Exception:
        return False


#: CI installs the ray tracer (.ci/system-deps.sh): there a missing one fails instead of skipping
pytestmark = pytest.mark.skipif(not _ray_tracer_available() and os.environ.get("CI") != "true",
                                reason="Sionna RT or libLLVM >= 19 missing")

RADAR = {"preset": "tef810x-paper", "position_m": [0.0, 0.0, 1.0]}


def rt_scene(targets, environment=None, radar=RADAR, **kw) -> fs.Scene:
    d = {"radar": radar, "frames": 1, "backend": "raytrace", "targets": targets, "noise": {"thermal": False}, **kw}
    if environment is not None:
        d["environment"] = environment
    return fs.scene_from_dict(d)


def point(pos, vel=(0.0, 0.0, 0.0), rcs_dbsm=0.0):
    return {"type": "point", "position_m": list(pos), "velocity_mps": list(vel), "rcs_dbsm": rcs_dbsm}


def map_of(scene, paths: Paths) -> np.ndarray:
    r = scene.radar
    cube = synthesize_if(paths.amplitude, paths.delay_s, paths.doppler_hz, n_samples=r.samples_per_chirp,
                         carrier_frequency_hz=r.carrier_frequency_hz, slope_hz_per_s=r.slope_hz_per_s,
                         sample_rate_hz=r.sample_rate_hz, sampling=r.sampling)
    return power_db(range_doppler_spectrum(cube, window_name=r.window, sampling=r.sampling, range_bins=r.range_bins))


# ------------------------------------------------------------------ free space
@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
@pytest.mark.parametrize("pos,vel", [((6.0, 0.3, 1.0), (-1.5, 0.0, 0.0)), ((2.5, -0.4, 1.2), (0.8, 0.3, 0.0))])
def test_free_space_point_matches_analytic(preset, pos, vel):
    """Same peak bin, amplitude within 1 dB (issue 4); measured: within 0.01 dB."""
    radar = {"preset": preset, "position_m": [0.0, 0.0, 1.0]}
    scene = rt_scene([point(pos, vel)], radar=radar)
    traced = clean_map_db(scene, 0, "chirp", backend=backend_for(scene))
    analytic = clean_map_db(scene.with_overrides(fidelity="chirp"), 0, "chirp")
    i = np.unravel_index(np.argmax(analytic), analytic.shape)
    assert np.unravel_index(np.argmax(traced), traced.shape) == i
    assert abs(traced[i] - analytic[i]) < 1.0
    region = analytic > analytic[i] - 20.0
    assert np.max(np.abs(traced - analytic)[region]) < 0.1


# ------------------------------------------------------------------ two-ray ground
def two_ray_paths(scene, target_pos, ground_z, material):
    """Image-method model: direct and ground-reflected legs on transmit and receive.

    Four two-way paths (direct-direct, direct-ground, ground-direct, ground-ground) with
    the half-space Fresnel coefficient of the ground at the grazing angle
    (Rappaport, *Wireless Communications*, 2nd ed., sec. 4.6, two-ray model; radar
    form: Skolnik, *Radar Handbook*, 3rd ed., ch. 26, multipath propagation factor).
    Each leg carries the antennas' field pattern toward its end at the radar: the
    target for a direct leg, the target's mirror image in the ground for a bounce leg
    (Skolnik's pattern factor f(theta)); the Gaussian lobe is written out here from the
    radar's beamwidths.
    """
    r = scene.radar
    lam = r.wavelength_m
    radar = np.asarray(r.position_m)
    p = np.asarray(target_pos, dtype=float)
    image = radar * [1, 1, -1] + [0, 0, 2 * ground_z]  # radar mirrored in the ground plane
    p_image = p * [1, 1, -1] + [0, 0, 2 * ground_z]  # target mirrored: where a bounce leg leaves the radar
    d_dir = np.linalg.norm(p - radar)
    d_gnd = np.linalg.norm(p - image)
    grazing = np.arcsin(((radar[2] - ground_z) + (p[2] - ground_z)) / d_gnd)
    eps = material_properties(material, r.carrier_frequency_hz).complex_permittivity(r.carrier_frequency_hz)
    gamma = fresnel_reflection(eps, grazing, "V")

    def field(v):  # one-way field pattern, sqrt of the Gaussian power lobe
        if r.antenna_pattern == "isotropic":
            return 1.0
        az, el = np.arctan2(v[1], v[0]), np.arctan2(v[2], np.hypot(v[0], v[1]))
        a, e = np.radians(r.azimuth_beamwidth_deg), np.radians(r.elevation_beamwidth_deg)
        return np.exp(-2 * np.log(2) * ((az / a) ** 2 + (el / e) ** 2))

    legs = [(d_dir, field(p - radar)), (d_gnd, gamma * field(p_image - radar))]
    scale = np.sqrt(r.tx_power_w) * r.antenna_gain_linear * lam / (4 * np.pi) ** 1.5  # sigma = 1 m^2
    amp, delay = [], []
    for d1, g1 in legs:
        for d2, g2 in legs:
            amp.append(scale * g1 * g2 / (d1 * d2))
            delay.append((d1 + d2) / constants.c)
    n = r.chirps_per_frame
    shape = (1, n, 4)
    return Paths(np.broadcast_to(np.asarray(amp), shape).copy(), np.broadcast_to(np.asarray(delay), shape).copy(),
                 np.zeros(shape))


@pytest.mark.parametrize("material", ["concrete", "ground"])
def test_ground_return_follows_two_ray_model(material):
    """Target return vs range over a flat ground: within 1 dB of the analytic two-ray
    model on the whole target region, at ranges where the bounce paths merge with the
    direct one and where they separate."""
    env = {"ground": {"height_m": 0.0, "material": material}}
    scene = None
    for x in (2.0, 4.0, 7.0, 11.0):
        pos = (x, 0.0, 0.6)
        scene = rt_scene([point(pos)], env, raytrace={"clutter": False})
        backend = backend_for(scene)
        traced = backend.paths(scene, 0.0).paths
        assert np.count_nonzero(np.abs(traced.amplitude[0, 0]) > 0) == 4  # LoS and ground on both legs
        ref_paths = two_ray_paths(scene, pos, 0.0, material)
        # each path: amplitude (incl. Fresnel phase) and length against the image method
        a_rt = np.sort_complex(traced.amplitude[0, 0][np.abs(traced.amplitude[0, 0]) > 0])
        a_ref = np.sort_complex(ref_paths.amplitude[0, 0].astype(complex))
        np.testing.assert_allclose(np.sort(traced.delay_s[0, 0][np.abs(traced.amplitude[0, 0]) > 0]),
                                   np.sort(ref_paths.delay_s[0, 0]), atol=1e-6 / constants.c)
        assert np.max(np.abs(20 * np.log10(np.abs(a_rt) / np.abs(a_ref)))) < 0.1
        m_rt, m_ref = map_of(scene, traced), map_of(scene, ref_paths)
        region = m_ref > m_ref.max() - 20.0
        assert abs(m_rt.max() - m_ref.max()) < 1.0
        assert np.mean(np.abs(m_rt - m_ref)[region]) < 1.0


# ------------------------------------------------------------------ wall: clutter and ghost
def test_wall_gives_static_return_at_its_range_and_a_ghost_at_the_bounce_length():
    d = 8.0
    env = {"walls": [{"position_m": [d, 0.0, 1.0], "size_m": [8.0, 3.0], "orientation_deg": [90, 0, 0],
                      "material": "concrete"}]}
    target = (4.0, 0.5, 1.0)
    scene = rt_scene([point(target, (1.0, 0.0, 0.0))], env)
    radar = scene.radar
    paths = backend_for(scene).paths(scene, 0.0).paths
    a, tau, fd = paths.amplitude[0, 0], paths.delay_s[0, 0], paths.doppler_hz[0, 0]
    live = np.abs(a) > 0
    half = tau[live] * constants.c / 2.0
    # static return of the wall (monostatic specular): range d, zero Doppler
    static = np.isclose(half, d, atol=1e-3)
    assert static.any() and np.all(fd[live][static] == 0.0)
    # ghost radar -> target -> wall -> radar: (|p| + |p'|) / 2 with p' the target mirrored in the wall
    p = np.asarray(target) - radar.position_m
    mirror = np.array([2 * d - target[0], target[1], target[2]]) - radar.position_m
    ghost = (np.linalg.norm(p) + np.linalg.norm(mirror)) / 2.0
    assert np.any(np.isclose(half, ghost, atol=1e-3))
    assert np.any(np.isclose(half, np.linalg.norm(mirror), atol=1e-3))  # both legs via the wall
    # and in the map: a peak at the wall's range bin on the zero-Doppler row, one near the ghost's range
    rd = clean_map_db(scene, 0, "chirp")
    rng = radar.range_axis_m
    zero = radar.chirps_per_frame // 2
    j_wall = int(np.argmin(np.abs(rng - d)))
    assert np.argmax(rd[zero, j_wall - 3:j_wall + 4]) in (2, 3, 4)
    j_ghost = int(np.argmin(np.abs(rng - ghost)))
    col = rd[:, j_ghost - 1:j_ghost + 2].max()
    floor = np.median(rd)
    assert col > floor + 40.0


# ------------------------------------------------------------------ shadowing
def test_target_behind_a_box_disappears():
    target = (6.0, 0.0, 1.0)
    box = {"boxes": [{"position_m": [3.0, 0.0, 1.0], "size_m": [0.5, 2.0, 2.0], "material": "metal"}]}
    side = {"boxes": [{"position_m": [3.0, 3.0, 1.0], "size_m": [0.5, 2.0, 2.0], "material": "metal"}]}
    cfg = {"clutter": False}
    hidden = clean_map_db(rt_scene([point(target, (-1.0, 0, 0))], box, raytrace=cfg), 0, "chirp")
    open_ = clean_map_db(rt_scene([point(target, (-1.0, 0, 0))], side, raytrace=cfg), 0, "chirp")
    i = np.unravel_index(np.argmax(open_), open_.shape)
    assert hidden[i] < open_[i] - 60.0
    # a fully shadowed target keeps its truth row but gets no box; a visible one keeps its box
    f_hidden = fs.render_frame(rt_scene([point(target, (-1.0, 0, 0))], box, raytrace=cfg), 0)
    f_open = fs.render_frame(rt_scene([point(target, (-1.0, 0, 0))], side, raytrace=cfg), 0)
    assert f_hidden.targets.shape[0] == 1 and f_hidden.boxes.shape[0] == 0
    assert f_open.boxes.shape[0] >= 1


# ------------------------------------------------------------------ materials and meshes
def test_material_table_matches_sionna_at_the_carrier():
    from fmcw_sim._src.raytrace.backend import import_sionna

    import_sionna()
    from sionna.rt.radio_materials.itu import ITU_MATERIALS_PROPERTIES

    for name, ranges in ITU_MATERIALS.items():
        for rng, coefs in ranges.items():
            assert ITU_MATERIALS_PROPERTIES[name][rng] == coefs


@pytest.mark.parametrize("value, expected", [("1", 1), (" 3 ", 3), ("0", None), ("", None), ("-2", None),
                                             ("two", None), ("1.5", None)])
def test_the_cpu_thread_budget_is_omp_num_threads_when_it_is_a_positive_integer(monkeypatch, value, expected):
    from fmcw_sim._src.raytrace.backend import cpu_thread_budget

    monkeypatch.setenv("OMP_NUM_THREADS", value)
    assert cpu_thread_budget() == expected
    monkeypatch.delenv("OMP_NUM_THREADS")
    assert cpu_thread_budget() is None


def test_dr_jits_cpu_pool_follows_omp_num_threads_as_dask_workers_set_it():
    """Dask starts its workers with OMP_NUM_THREADS = their thread count; Dr.Jit's pool
    takes every core otherwise, and two ray-tracing processes on two cores then ran 7x
    slower each (fmcw_sim._src.raytrace.backend.cpu_thread_budget). In a fresh
    interpreter, since the pool is set when Dr.Jit starts."""
    import subprocess
    import sys

    code = ("from fmcw_sim._src.raytrace.backend import import_sionna\n"
            "print(import_sionna('cpu')[3].thread_count())")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-1] == "1"


def test_mesh_units_are_applied(tmp_path):
    """A 0.5 x 2 x 2 m occluder given in mm hides the target exactly like the same box in m."""
    import trimesh

    trimesh.creation.box(extents=(500.0, 2000.0, 2000.0)).export(tmp_path / "wall_mm.ply")
    env = {"meshes": [{"file": str(tmp_path / "wall_mm.ply"), "units": "mm", "position_m": [3.0, 0.0, 1.0],
                       "material": "metal"}]}
    paths = backend_for(s := rt_scene([point((6.0, 0.0, 1.0))], env)).paths(s, 0.0).paths
    half = paths.delay_s[0, 0][np.abs(paths.amplitude[0, 0]) > 0] * constants.c / 2
    np.testing.assert_allclose(half, [2.75], atol=1e-3)  # only the box's front face, at 3 - 0.25 m


def test_pedestrian_over_ground_keeps_limb_micro_doppler():
    """Frozen geometry per trace, limbs still move: the traced map's Doppler spread is
    that of the analytic pedestrian (same torso bin, feet far from the torso)."""
    ped = {"type": "pedestrian", "position_m": [7.0, 0.0, 0.0], "heading_deg": 180.0, "speed_mps": 1.4,
           "height_m": 1.75}
    scene = rt_scene([ped], {"ground": {"height_m": 0.0, "material": "concrete"}}, raytrace={"clutter": False})
    free = rt_scene([ped])
    rd = clean_map_db(scene, 0, "chirp")
    an = clean_map_db(free.with_overrides(fidelity="chirp"), 0, "chirp")
    assert np.unravel_index(np.argmax(rd), rd.shape)[0] == np.unravel_index(np.argmax(an), an.shape)[0]
    spread = lambda m: np.ptp(np.flatnonzero(m.max(axis=1) > m.max() - 25.0))  # noqa: E731
    assert spread(rd) >= 0.8 * spread(an)


@pytest.fixture(scope="module")
def walker_over_ground():
    """A walker over concrete and its map traced at every chirp (the reference), computed once."""
    from fmcw_sim import frame_labels

    ped = {"type": "pedestrian", "position_m": [6.0, 0.3, 0.0], "heading_deg": 180.0, "speed_mps": 1.4,
           "height_m": 1.75}
    base = rt_scene([ped], {"ground": {"height_m": 0.0, "material": "concrete"}},
                    raytrace={"clutter": False, "samples_per_point": 1000})

    def variant(k, mode):
        return base.with_overrides(raytrace={**base.raytrace.model_dump(), "retrace_every_chirps": k,
                                             "extrapolation": mode})

    return variant, clean_map_db(variant(1, "kinematic"), 0, "chirp"), frame_labels(base, frame=0)[1]


def _retrace_error(walker, k, mode) -> float:
    from fmcw_sim import map_errors

    variant, ref, boxes = walker
    test = clean_map_db(variant(k, mode), 0, "chirp")
    return map_errors(ref, test, boxes, region_db=20.0, dynamic_range_db=60.0)["mean_db"]


@pytest.mark.parametrize("mode, k, bound_db", [("kinematic", 128, 0.05), ("kinematic", 16, 0.01),
                                               ("doppler", 16, 0.05)])
def test_retracing_interval_against_every_chirp(walker_over_ground, mode, k, bound_db):
    """Between traces, paths follow their scatterers: the map stays within a small mean
    error (target region) of tracing at every chirp; benchmarks/raytrace_retrace.py
    measures the whole trade-off (bounds here are 5-10x the measured errors)."""
    assert _retrace_error(walker_over_ground, k, mode) < bound_db


def test_constant_doppler_degrades_over_a_frame_but_kinematic_does_not(walker_over_ground):
    """Limbs accelerate: holding each path's traced Doppler for a whole frame costs far
    more than following the true displacement (measured 0.2-0.5 dB against 0.007 dB)."""
    doppler = _retrace_error(walker_over_ground, 128, "doppler")
    kinematic = _retrace_error(walker_over_ground, 128, "kinematic")
    assert doppler > 0.05 and doppler > 5 * kinematic


def test_diffuse_ground_clutter_is_static_and_spread_over_range():
    """With a scattering coefficient and clutter_diffuse, the ground returns clutter at
    zero Doppler at every range (falling with range), the same in every frame; the
    moving target's bins do not change."""
    def scene(s, diffuse):
        return rt_scene([point((6.0, 0.0, 1.0), (-1.0, 0.0, 0.0))],
                        {"ground": {"height_m": 0.0, "material": "concrete", "scattering_coefficient": s}},
                        raytrace={"clutter_diffuse": diffuse}, frames=2)

    specular, diffuse = scene(0.0, False), scene(0.3, True)
    b = backend_for(diffuse)
    m0 = clean_map_db(specular, 0, "chirp")
    m1 = clean_map_db(diffuse, 0, "chirp", backend=b)
    m1_next = clean_map_db(diffuse, 1, "chirp", backend=b)
    radar = diffuse.radar
    zero = radar.chirps_per_frame // 2
    cols = [int(np.argmin(np.abs(radar.range_axis_m - r))) for r in (2.0, 4.0, 6.0, 8.0)]
    assert np.all(m1[zero, cols] > m0[zero, cols] + 30.0)
    assert m1[zero, cols[0]] > m1[zero, cols[-1]]  # weaker with range
    # static (the target moves on; its own range bins, where its sidelobes cross the
    # zero-Doppler row and move with it, are left out)
    away = np.abs(radar.range_axis_m - 6.0) > 0.5
    np.testing.assert_allclose(m1[zero, away], m1_next[zero, away], atol=0.05)
    i = np.unravel_index(np.argmax(m0), m0.shape)
    assert abs(m1[i] - m0[i]) < 0.1  # the target's peak is untouched


def test_cli_renders_a_ray_traced_scene_to_a_dataset(tmp_path):
    """`fmcw-sim render` on an example environment scene: dataset attributes say which
    backend made it, labels are there, the preview is written."""
    from pathlib import Path

    from fmcw_sim.cli import main

    root = Path(__file__).resolve().parents[1]
    out, png = tmp_path / "c.h5", tmp_path / "c.png"
    assert main(["render", str(root / "scenes" / "corridor_pedestrian.yaml"), "-o", str(out), "--frames", "1",
                 "--preview", str(png), "--no-progress"]) == 0
    ds = fs.read_dataset(out)
    assert ds.attrs.backend == "raytrace" and ds.attrs.fidelity in fs.LEVELS
    res = fs.resolve(fs.load_scene(root / "scenes" / "corridor_pedestrian.yaml").with_overrides(frames=1))
    assert ds.attrs.fidelity == res.level and ds.attrs.fidelity_reason == res.why
    assert ds.attrs.extra["retrace_every_chirps"] == res.retrace_every_chirps
    assert len(ds.boxes) >= 1 and png.stat().st_size > 0


@pytest.mark.parametrize("where", ["at-radar", "near-max-range", "past-v-max"])
def test_extremes_stay_finite_and_agree_with_analytic(where):
    """Range 0 (finite map, no warnings), near the unambiguous range and 1.5 v_max
    (aliased to the same bin as the analytic backend)."""
    probe = rt_scene([point((5.0, 0.0, 1.0))])
    r = probe.radar
    pos, vel = {"at-radar": ((0.0, 0.0, 1.0), (0.5, 0.0, 0.0)),
                "near-max-range": ((0.98 * r.map_max_range_m, 0.0, 1.0), (-1.0, 0.0, 0.0)),
                "past-v-max": ((6.0, 0.0, 1.0), (-1.5 * r.max_velocity_mps, 0.0, 0.0))}[where]
    scene = rt_scene([point(pos, vel)])
    traced = clean_map_db(scene, 0, "chirp")
    assert np.all(np.isfinite(traced))
    if where != "at-radar":  # inside a wavelength the far-field amplitudes differ by model (both clamp)
        analytic = clean_map_db(scene.with_overrides(fidelity="chirp"), 0, "chirp")
        i = np.unravel_index(np.argmax(analytic), analytic.shape)
        assert np.unravel_index(np.argmax(traced), traced.shape) == i
        assert abs(traced[i] - analytic[i]) < 0.1


def test_environment_without_targets_renders_its_clutter_only():
    env = {"walls": [{"position_m": [4.0, 0.0, 1.0], "size_m": [6.0, 3.0], "orientation_deg": [90, 0, 0],
                      "material": "concrete"}]}
    scene = rt_scene([], env, radar={"preset": "openradar-xwr", "position_m": [0.0, 0.0, 1.0]})
    frame = fs.render_frame(scene, 0)
    assert frame.boxes.shape[0] == 0 and np.all(np.isfinite(frame.rd_clean_db))
    radar = scene.radar
    j = int(np.argmax(frame.rd_clean_db[radar.chirps_per_frame // 2]))
    assert abs(radar.range_axis_m[j] - 4.0) <= radar.range_resolution_m


def test_randomised_dataset_over_ground(tmp_path):
    """render-dataset with an environment: every sequence ray traced, recorded as such,
    one Sionna scene reused per number of scattering points."""
    from fmcw_sim import dataset_config_from_dict, render_dataset_to_file

    cfg = dataset_config_from_dict({
        "radar": RADAR, "frames": 1, "n_sequences": 3, "seed": 4, "objects": {"min": 1, "max": 1},
        "class_mix": {"pedestrian": 1.0}, "start_range_m": {"uniform": [3.0, 8.0]}, "fidelity": "auto",
        "backend": "raytrace", "environment": {"ground": {"material": "concrete"}},
        "raytrace": {"retrace_every_chirps": 128, "clutter": False, "samples_per_point": 1000}})
    out = render_dataset_to_file(cfg, tmp_path / "d.h5")
    ds = fs.read_dataset(out)
    assert ds.attrs.backend == "raytrace"
    import h5py

    with h5py.File(out) as f:
        levels = [x.decode() if isinstance(x, bytes) else x for x in f["sequence_fidelity"][:]]
        scenes = [fs.scene_from_dict(__import__("yaml").safe_load(x)) for x in f["sequence_scenes"][:]]
    assert levels == [fs.resolve(s).level for s in scenes] and ds.sequences["fidelity"] == levels
    assert all(fs.resolve(s).backend == "raytrace" for s in scenes)
    assert all(s.environment is not None and s.environment.ground.material == "concrete" for s in scenes)
    assert sorted(set(ds.boxes[:, 0])) == [0, 1, 2]


def test_chunked_tracing_finds_the_same_paths(monkeypatch):
    """Scattering points go to the solver in chunks (its leg pairing is quadratic in
    the points of one call); chunks of 5 give the paths of one call of 16."""
    from fmcw_sim._src.raytrace import backend as rb
    from fmcw_sim import chirp_offsets_s
    from fmcw_sim._src.backend import scene_scatterers

    ped = {"type": "pedestrian", "position_m": [6.0, 0.3, 0.0], "heading_deg": 180.0, "speed_mps": 1.4}
    env = {"ground": {"height_m": 0.0, "material": "concrete"}}
    scene = rt_scene([ped], env, raytrace={"clutter": False, "samples_per_point": 2000})
    groups, _, _ = scene_scatterers(scene, 0.0, chirp_offsets_s(scene.radar)[:, :1])
    pos = np.concatenate([g.positions_m for g in groups], axis=-2)[0, 0]

    def legs(chunk):
        monkeypatch.setattr(rb, "_CHUNK_POINTS", chunk)
        world = rb._World(scene, pos.shape[0])
        out = world.trace(pos, seed=1)
        order = np.lexsort((out.length_m, out.point))
        return out.point[order], out.length_m[order], out.coef[order]

    p1, l1, c1 = legs(16)
    p5, l5, c5 = legs(5)
    np.testing.assert_array_equal(p1, p5)
    np.testing.assert_allclose(l1, l5, atol=1e-9)
    np.testing.assert_allclose(c1, c5, rtol=1e-5)
    assert len(np.unique(p1)) == 16


def test_the_sequences_of_one_place_share_its_sionna_scene():
    """A drawn place's sequences differ in targets and front end, not in geometry: they
    share one Sionna scene (built, its clutter traced, once per place) and render as
    each would with a scene of its own; another place gets another scene."""
    from fmcw_sim._src.raytrace.backend import RaytraceBackend

    env = {"ground": {"height_m": 0.0, "material": "concrete", "scattering_coefficient": 0.1},
           "walls": [{"position_m": [6.0, 3.0, 1.5], "size_m": [10.0, 3.0], "material": "concrete"}]}
    pattern = {"antenna_pattern": "gaussian", "elevation_beamwidth_deg": 30.0}
    one = rt_scene([point((5.0, 0.5, 1.0), (-1.0, 0.0, 0.0))], env,
                   radar={**RADAR, **pattern, "azimuth_beamwidth_deg": 120.0, "noise_figure_db": 12.0},
                   raytrace={"clutter_diffuse": True, "samples_per_point": 500})
    two = one.with_overrides(targets=[point((4.0, -0.5, 1.0), (1.0, 0.0, 0.0)), point((8.0, 1.0, 1.0))],
                             radar={**RADAR, **pattern, "azimuth_beamwidth_deg": 70.0, "noise_figure_db": 25.0})
    shared = RaytraceBackend()
    a = fs.render_frame(one, 0, backend=shared, level="frame")
    b = fs.render_frame(two, 0, backend=shared, level="frame")
    assert len(shared._worlds) == 1
    for scene, got in ((one, a), (two, b)):
        alone = fs.render_frame(scene, 0, backend=RaytraceBackend(), level="frame")
        np.testing.assert_allclose(got.rd_clean_db, alone.rd_clean_db, atol=1e-3)
    moved = one.with_overrides(environment={**env, "walls": [{**env["walls"][0], "position_m": [6.0, -3.0, 1.5]}]})
    fs.render_frame(moved, 0, backend=shared, level="frame")
    assert len(shared._worlds) == 2


def test_raised_ground_and_rotated_wall_and_obj_mesh_geometry(tmp_path):
    """Transforms: a ground at z = 0.3 m still matches the image method; a wall turned
    by 30 degrees returns where the mirror geometry says; an OBJ mesh rotated by 90
    degrees shadows like the same box."""
    import trimesh

    # raised ground
    pos = (5.0, 0.0, 0.9)
    scene = rt_scene([point(pos)], {"ground": {"height_m": 0.3, "material": "concrete"}}, raytrace={"clutter": False})
    traced = backend_for(scene).paths(scene, 0.0).paths
    live = np.abs(traced.amplitude[0, 0]) > 0
    ref = two_ray_paths(scene, pos, 0.3, "concrete")
    np.testing.assert_allclose(np.sort(traced.delay_s[0, 0][live]), np.sort(ref.delay_s[0, 0]), atol=1e-6 / constants.c)
    assert np.max(np.abs(20 * np.log10(np.sort(np.abs(traced.amplitude[0, 0][live])) /
                                       np.sort(np.abs(ref.amplitude[0, 0]))))) < 0.1
    # a wall through (6, 0) turned 30 degrees about z (unrotated walls run along x): its
    # normal is (-sin 30, cos 30, 0); the monostatic specular point is the foot of the
    # perpendicular from the radar, at distance 6 sin 30 = 3 m
    wall = {"walls": [{"position_m": [6.0, 0.0, 1.0], "size_m": [12.0, 3.0], "orientation_deg": [30, 0, 0],
                       "material": "metal"}]}
    scene = rt_scene([point((3.0, -2.0, 1.0))], wall)
    paths = backend_for(scene).paths(scene, 0.0).paths
    half = paths.delay_s[0, 0][(np.abs(paths.amplitude[0, 0]) > 0) & (paths.doppler_hz[0, 0] == 0)] * constants.c / 2
    assert np.any(np.isclose(half, 3.0, atol=1e-3))
    # OBJ mesh of a 2 x 0.5 x 2 box (x, y, z) turned 90 degrees: the 0.5 m side faces the radar
    trimesh.creation.box(extents=(2.0, 0.5, 2.0)).export(tmp_path / "slab.obj")
    env = {"meshes": [{"file": str(tmp_path / "slab.obj"), "units": "m", "position_m": [3.0, 0.0, 1.0],
                       "orientation_deg": [90, 0, 0], "material": "metal"}]}
    scene = rt_scene([point((6.0, 0.0, 1.0))], env)
    paths = backend_for(scene).paths(scene, 0.0).paths
    half = paths.delay_s[0, 0][np.abs(paths.amplitude[0, 0]) > 0] * constants.c / 2
    np.testing.assert_allclose(half, [2.75], atol=1e-3)


def test_smaller_specular_chain_table_finds_the_same_paths(monkeypatch):
    """The solver's table of specular chains seen per source is cut from Sionna's 1e6
    counters to _SPEC_COUNT_SIZE (it was zeroed at every call: 70 % of a cyclist trace);
    with a wall and a ground (several bounce chains per point) the same paths come out."""
    from fmcw_sim import chirp_offsets_s
    from fmcw_sim._src.backend import scene_scatterers
    from fmcw_sim._src.raytrace import backend as rb

    ped = {"type": "pedestrian", "position_m": [6.0, 0.8, 0.0], "heading_deg": 180.0, "speed_mps": 1.4}
    env = {"ground": {"height_m": 0.0, "material": "concrete"},
           "walls": [{"position_m": [6.0, 2.0, 1.5], "size_m": [12.0, 3.0], "material": "concrete"}]}
    scene = rt_scene([ped], env, raytrace={"clutter": False, "samples_per_point": 2000})
    groups, _, _ = scene_scatterers(scene, 0.0, chirp_offsets_s(scene.radar)[:, :1])
    pos = np.concatenate([g.positions_m for g in groups], axis=-2)[0, 0]
    world = rb._World(scene, pos.shape[0])

    def legs(size):
        monkeypatch.setattr(rb, "_SPEC_COUNT_SIZE", size)
        out = world.trace(pos, seed=1)
        order = np.lexsort((np.round(out.length_m, 9), out.point))
        return out.point[order], out.length_m[order]

    p_small, l_small = legs(rb._SPEC_COUNT_SIZE)
    p_big, l_big = legs(int(1e6))  # Sionna's own SBCandidateGenerator.MIN_SPEC_COUNT_SIZE
    np.testing.assert_array_equal(p_small, p_big)
    np.testing.assert_allclose(l_small, l_big, atol=1e-9)
    assert len(p_small) > 3 * 16  # direct, ground and wall paths of the 16 points


def test_default_retrace_interval_comes_from_the_error_budget():
    """No retrace setting: the most chirps (halving from a frame) whose predicted
    kinematic extrapolation error is within a quarter of tolerance_db. The predicted
    error is linear in the second-order term of the path length, so it grows about as
    k^2, is near zero for radial motion and large for a fast target crossing close by."""
    from fmcw_sim._src.raytrace.backend import RETRACE_BUDGET_SHARE, extrapolation_error_db, retrace_choice

    radial = rt_scene([point((6.0, 0.0, 1.0), (-3.0, 0.0, 0.0))])
    crossing = rt_scene([point((1.0, -2.0, 1.0), (0.0, 30.0, 0.0))], frames=1)
    n = radial.radar.chirps_per_frame
    assert retrace_choice(radial)[0] == n and extrapolation_error_db(radial, n) < 1e-6
    e = [extrapolation_error_db(crossing, k) for k in (128, 64, 32)]
    assert e[0] > e[1] > e[2] > 0
    assert 3.0 < e[0] / e[1] < 6.0  # ~2^2: second order in the displacement
    k, why, err = retrace_choice(crossing)
    assert k < n and err <= RETRACE_BUDGET_SHARE * crossing.tolerance_db and "predicted" in why
    assert extrapolation_error_db(crossing, 2 * k) > RETRACE_BUDGET_SHARE * crossing.tolerance_db
    tight = crossing.with_overrides(tolerance_db=0.05)
    assert retrace_choice(tight)[0] < k
    # explicit settings win
    fixed = crossing.with_overrides(raytrace={"retrace_every_chirps": 7})
    assert retrace_choice(fixed)[:2] == (7, "set in the scene")
    by_distance = crossing.with_overrides(raytrace={"retrace_wavelengths": 4.0})
    assert "wavelengths" in retrace_choice(by_distance)[1]


@pytest.mark.parametrize("target", [
    point((1.0, -2.0, 1.0), (0.0, 30.0, 0.0)),
    {"type": "cyclist", "position_m": [4.0, -1.0, 0.0], "heading_deg": 90.0, "speed_mps": 5.0, "n_spokes": 8},
], ids=["point-crossing-30mps", "cyclist-crossing"])
def test_auto_error_budget_holds_for_a_crossing_target(target):
    """The interval auto picks keeps the traced map within its predicted share of the
    budget against tracing every chirp. Measured for these (predicted / measured mean
    dB at k = 16, 32, 64): point 0.55 / 0.28, 2.25 / 2.11, 10.0 / 7.2; cyclist
    0.06 / 0.04, 0.24 / 0.15, 0.98 / 0.65: the prediction is an upper bound."""
    from fmcw_sim import frame_labels, map_errors

    scene = rt_scene([target], fidelity="chirp", raytrace={"clutter": False, "samples_per_point": 300})
    res = fs.resolve(scene)
    every = scene.with_overrides(raytrace={**scene.raytrace.model_dump(), "retrace_every_chirps": 1})
    err = map_errors(clean_map_db(every, 0, "chirp"), clean_map_db(scene, 0, "chirp"),
                     frame_labels(scene, frame=0)[1], region_db=20.0, dynamic_range_db=60.0)["mean_db"]
    from fmcw_sim._src.raytrace.backend import retrace_choice

    k, _, predicted = retrace_choice(scene)
    assert k == res.retrace_every_chirps < scene.radar.chirps_per_frame
    assert err <= predicted <= scene.tolerance_db - fs.predict_errors(scene).errors_db["chirp"]


@pytest.mark.parametrize("level, bound_db", [("frame", 0.5), ("rd-direct", 1.5)])
def test_ray_traced_scene_renders_at_the_cheap_levels(walker_over_ground, level, bound_db):
    """Backend and level are two axes: a ray-traced walker over ground renders at
    ``frame`` and ``rd-direct`` too (static ground paths at zero Doppler included),
    within the errors these levels have for the analytic walker (the fidelity evidence
    page, 0.2.0: frame 0.21 dB, rd-direct 1.06 dB mean against sample)."""
    from fmcw_sim import map_errors

    variant, ref, boxes = walker_over_ground
    scene = variant(128, "kinematic")
    test = clean_map_db(scene, 0, level)
    e = map_errors(ref, test, boxes, region_db=20.0, dynamic_range_db=60.0)
    assert e["mean_db"] < bound_db and e["peak_bins"] <= 1.0
    frame = fs.render_frame(scene.with_overrides(noise={"thermal": True}), 0, level=level)
    assert frame.rd_db.shape == (scene.radar.n_doppler, scene.radar.range_bins) and len(frame.boxes)


def test_deprecated_raytrace_fidelity_still_renders_with_a_warning():
    """``fidelity: raytrace`` means backend raytrace at the chirp level; it warns with what to write."""
    d = rt_scene([point((6.0, 0.0, 1.0))]).to_dict()
    d.pop("backend")
    d["fidelity"] = "raytrace"
    with pytest.warns(FutureWarning, match="write backend: raytrace"):
        scene = fs.scene_from_dict(d)
    assert (scene.backend, scene.fidelity) == ("raytrace", "chirp")
    assert fs.resolve(scene).backend == "raytrace"


def test_cli_takes_the_same_backend_and_level_choices_everywhere(tmp_path, capsys):
    """render, render-dataset and spectrogram accept --backend and every --fidelity the
    files accept (render-dataset --fidelity raytrace was refused before the two axes);
    info says which backend and level a scene gets and why."""
    from pathlib import Path

    from fmcw_sim.cli import main

    root = Path(__file__).resolve().parents[1]
    scene = root / "scenes" / "pedestrian_over_ground.yaml"
    assert main(["render", str(scene), "-o", str(tmp_path / "a.h5"), "--frames", "1", "--fidelity", "rd-direct",
                 "--no-progress"]) == 0
    a = fs.read_dataset(tmp_path / "a.h5").attrs
    assert (a.backend, a.fidelity) == ("raytrace", "rd-direct")
    cfg = tmp_path / "d.yaml"
    cfg.write_text("radar: {preset: tef810x-paper, position_m: [0, 0, 1]}\nframes: 1\nn_sequences: 2\nseed: 1\n"
                   "objects: {min: 1, max: 1}\nclass_mix: {pedestrian: 1.0}\n"
                   "raytrace: {clutter: false, samples_per_point: 500}\n")
    assert main(["render-dataset", str(cfg), "-o", str(tmp_path / "d.h5"), "--fidelity", "raytrace",
                 "--no-progress"]) == 0
    assert "warning: fidelity: raytrace is deprecated; write backend: raytrace" in capsys.readouterr().err
    d = fs.read_dataset(tmp_path / "d.h5")
    assert (d.attrs.backend, d.attrs.fidelity) == ("raytrace", "chirp") and d.sequences["fidelity"] == ["chirp"] * 2
    assert main(["render-dataset", str(cfg), "-o", str(tmp_path / "e.h5"), "--backend", "raytrace", "--fidelity",
                 "frame", "--no-progress"]) == 0
    assert fs.read_dataset(tmp_path / "e.h5").attrs.backend == "raytrace"
    assert main(["spectrogram", str(scene), "-o", str(tmp_path / "s.png"), "--duration-s", "0.05", "--fidelity",
                 "frame", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["info", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "backend: raytrace -> raytrace (set in the scene)" in out
    assert "fidelity: auto -> frame (predicted error" in out and "re-trace every 128 of 128 chirps" in out


def test_a_pole_returns_from_the_face_toward_the_radar_and_pitch_keeps_the_paths():
    """A metal pole (a 16-faced prism turned with a face to the radar, as a round pole's
    specular point always is): a static path at the face's range, d - r cos(pi / 16), at
    zero Doppler, and its peak on the map's zero-Doppler row there. Pitching the radar
    changes the pattern's gains only, never the paths' delays."""
    d, r = 5.0, 0.1
    env = {"cylinders": [{"position_m": [d, 1.0, 0.0], "radius_m": r, "height_m": 3.0, "material": "metal"}]}
    radar = {**RADAR, "antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 120.0, "elevation_beamwidth_deg": 30.0}
    scene = rt_scene([], env, radar=radar, raytrace={"clutter": True})
    paths = backend_for(scene).paths(scene, 0.0).paths
    a, tau, fd = paths.amplitude[0, 0], paths.delay_s[0, 0], paths.doppler_hz[0, 0]
    live = np.abs(a) > 0
    face = np.hypot(d, 1.0) - r * np.cos(np.pi / 16)
    hit = np.isclose(tau[live] * constants.c / 2.0, face, atol=1e-3)
    assert hit.any() and np.all(fd[live][hit] == 0.0)
    rd = clean_map_db(scene, 0, "chirp")
    j = int(np.argmin(np.abs(scene.radar.range_axis_m - face)))
    zero = scene.radar.chirps_per_frame // 2
    assert abs(int(np.argmax(rd[zero])) - j) <= 1
    pitched = rt_scene([], env, radar={**radar, "pitch_deg": 8.0}, raytrace={"clutter": True})
    p2 = backend_for(pitched).paths(pitched, 0.0).paths
    live2 = np.abs(p2.amplitude[0, 0]) > 0
    np.testing.assert_allclose(np.sort(p2.delay_s[0, 0][live2]), np.sort(tau[live]), rtol=0, atol=1e-15)
    assert not np.allclose(np.abs(p2.amplitude[0, 0][live2]).max(), np.abs(a[live]).max())
