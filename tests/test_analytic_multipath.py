"""Multipath at the analytic levels (``backend: analytic`` with an environment, issue 31
item 4): the image method against closed forms. Two-ray over the ground (Rappaport,
*Wireless Communications*, 2nd ed., sec. 4.6; Skolnik, *Radar Handbook*, 3rd ed., ch. 26),
a corner of two walls (second order: the radar's image in both), Brewster's angle on a
lossless dielectric (tan theta_B = sqrt(eps_r), Balanis, *Advanced Engineering
Electromagnetics*, 2nd ed., sec. 5.3.4), total reflection on metal, static specular
returns (Friis over the unfolded length), shadowing by boxes, and the diffuse clutter
of rough surfaces. The ray tracer's agreement is in tests/test_raytrace.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import constants

import fmcw_sim as fs
from fmcw_sim import ConfigError, backend_for
from fmcw_sim._src.core.multipath import fresnel_half_space, mirror, slab_reflection
from fmcw_sim._src.materials import material_properties

#: isotropic, so that the closed forms carry no antenna pattern (the preset's is Gaussian;
#: the pattern's part is the free-space backend's, tested in tests/test_antenna_patterns.py)
RADAR = {"preset": "tef810x-paper", "position_m": [0.0, 0.0, 1.0], "antenna_pattern": "isotropic",
         "azimuth_beamwidth_deg": None, "elevation_beamwidth_deg": None}


def scene(targets, environment, **kw):
    return fs.scene_from_dict({"radar": RADAR, "frames": 1, "backend": "analytic", "targets": targets,
                               "noise": {"thermal": False}, "environment": environment, **kw})


def point(pos, vel=(0.0, 0.0, 0.0), rcs_dbsm=0.0):
    return {"type": "point", "position_m": list(pos), "velocity_mps": list(vel), "rcs_dbsm": rcs_dbsm}


def live_paths(sc, include_static=False):
    p = backend_for(sc).paths(sc, 0.0, np.zeros((1, 1)), include_static=include_static).paths
    a, tau, fd = p.amplitude[0, 0], p.delay_s[0, 0], p.doppler_hz[0, 0]
    k = np.abs(a) > 0
    return a[k], tau[k] * constants.c, fd[k]


def radar_scale(sc):
    r = sc.radar
    return math.sqrt(r.tx_power_w) * r.antenna_gain_linear * r.wavelength_m / (4 * math.pi) ** 1.5


@pytest.mark.parametrize("material", ["concrete", "metal", "asphalt"])
@pytest.mark.parametrize("x", [2.0, 6.0, 11.0])
def test_two_ray_over_the_ground(material, x):
    """Four paths (direct and ground on each leg), each with the length to the radar's
    image and the half-space coefficient at its grazing angle (V polarisation: TM on the
    ground), complex amplitudes to 1e-12; a single-channel radar gets the two cross paths
    (direct out, ground back, and the reverse: one delay, one Doppler) as one of twice the
    amplitude."""
    pos, v = np.array([x, 0.3, 0.6]), np.array([-2.0, 0.0, 0.0])
    sc = scene([point(pos, v)], {"ground": {"height_m": 0.0, "material": material}})
    a, length, fd = live_paths(sc)
    radar = np.array(RADAR["position_m"])
    image = radar * [1, 1, -1]
    d_dir, d_gnd = np.linalg.norm(pos - radar), np.linalg.norm(pos - image)
    cos_i = (radar[2] + pos[2]) / d_gnd  # from the normal
    f = sc.radar.carrier_frequency_hz
    gamma = fresnel_half_space(material_properties(material, f).complex_permittivity(f), cos_i, "TM")
    s = radar_scale(sc)
    expect = {(d_dir, d_dir): s / d_dir**2, (d_dir, d_gnd): s * gamma / (d_dir * d_gnd),
              (d_gnd, d_gnd): s * gamma**2 / d_gnd**2}
    got = sorted(zip(length, a), key=lambda t: t[0])
    assert sc.radar.n_channels == 1
    want = sorted([(2 * d_dir, expect[(d_dir, d_dir)]), (d_dir + d_gnd, 2 * expect[(d_dir, d_gnd)]),
                   (2 * d_gnd, expect[(d_gnd, d_gnd)])], key=lambda t: t[0])
    assert len(got) == 3
    for (lg, ag), (lw, aw) in zip(got, want):
        assert lg == pytest.approx(lw, abs=1e-9)
        assert abs(ag - aw) <= 1e-12 * abs(aw) + 1e-300
    rate = {2 * d_dir: 2 * v @ (pos - radar) / d_dir, 2 * d_gnd: 2 * v @ (pos - image) / d_gnd}
    for lg, f_g in zip(length, fd):
        if round(lg, 6) in {round(k, 6) for k in rate}:
            r = [val for k, val in rate.items() if abs(k - lg) < 1e-6][0]
            assert f_g == pytest.approx(-r / sc.radar.wavelength_m, rel=1e-12)


def test_a_corner_of_two_walls_gives_the_second_order_path():
    """Two metal walls meeting at a right angle ahead: the leg radar -> wall A -> wall B ->
    target has the length to the radar's image in A then B, and the coefficient of each
    bounce (metal: -1 for the TE field a vertical wall sees); with the other leg direct it
    is one path, and its reverse another of the same length and amplitude (for one channel,
    one path of twice the amplitude)."""
    env = {"walls": [{"position_m": [6.0, 2.0, 1.5], "size_m": [12.0, 3.0], "material": "metal"},
                     {"position_m": [12.0, -2.0, 1.5], "size_m": [8.0, 3.0], "orientation_deg": [90, 0, 0],
                      "material": "metal"}]}
    pos = np.array([7.0, -0.5, 1.0])
    sc = scene([point(pos)], env, raytrace={"clutter": False})
    a, length, _ = live_paths(sc)
    radar = np.array(RADAR["position_m"])
    img = mirror(mirror(radar, np.array([6.0, 2.0, 1.5]), np.array([0.0, 1.0, 0.0])),
                 np.array([12.0, -2.0, 1.5]), np.array([1.0, 0.0, 0.0]))
    d_dir, d_2 = np.linalg.norm(pos - radar), np.linalg.norm(pos - img)
    hits = np.isclose(length, d_dir + d_2, atol=1e-9)
    assert hits.sum() == 1  # transmit via the corner, receive direct, and the reverse: one path of twice it
    # the reflection points by unfolding: on B where the line target -> image crosses x = 12,
    # on A where the line from there to the radar's image in A crosses y = 2
    img_a = radar * [1, 1, 1] + [0, 2 * (2.0 - radar[1]), 0]
    t = (12.0 - pos[0]) / (img[0] - pos[0])
    q2 = pos + t * (img - pos)
    t = (2.0 - q2[1]) / (img_a[1] - q2[1])
    q1 = q2 + t * (img_a - q2)
    f = sc.radar.carrier_frequency_hz
    eps = material_properties("metal", f).complex_permittivity(f)
    cos_a = abs(q1[1] - radar[1]) / np.linalg.norm(q1 - radar)  # incidence on A, from its normal (y)
    cos_b = abs(q2[0] - q1[0]) / np.linalg.norm(q2 - q1)  # on B (normal x)
    # both TE: the field is vertical, the walls vertical, the plane of incidence horizontal
    gamma = fresnel_half_space(eps, cos_a, "TE") * fresnel_half_space(eps, cos_b, "TE")
    np.testing.assert_allclose(a[hits], 2 * radar_scale(sc) * gamma / (d_dir * d_2), rtol=1e-9)


def test_brewster_angle_on_a_lossless_dielectric_ground():
    """A lossless ground of eps_r 6.31 (glass without its loss): the TM coefficient vanishes
    at Brewster's angle tan(theta_B) = sqrt(eps_r) from the normal, so a target placed where
    the ground bounce arrives at theta_B loses its bounce paths (V polarisation is TM on the
    ground); glass itself (lossy at 77 GHz) has its minimum within 1 deg of theta_B."""
    eps = 6.31
    theta_b = math.atan(math.sqrt(eps))
    assert abs(fresnel_half_space(eps, math.cos(theta_b), "TM")) < 1e-12
    f = 77e9
    glass = material_properties("glass", f).complex_permittivity(f)
    th = np.radians(np.linspace(40, 85, 9001))
    assert math.degrees(th[np.argmin(np.abs(fresnel_half_space(glass, np.cos(th), "TM")))]) == pytest.approx(
        math.degrees(math.atan(math.sqrt(glass.real))), abs=1.0)
    # geometry: radar at 1 m, target at height h, the bounce's grazing angle 90 - theta_B
    h = 0.5
    x = (1.0 + h) * math.tan(theta_b)
    env = {"ground": {"height_m": 0.0, "material": "lossless_glass"},
           "materials": {"lossless_glass": {"relative_permittivity": eps, "conductivity_s_per_m": 0.0}}}
    sc = scene([point((x, 0.0, h))], env, raytrace={"clutter": False})
    a, length, _ = live_paths(sc)
    direct = np.abs(a[np.argmin(length)])
    assert np.all((np.abs(a) < 1e-9 * direct) | np.isclose(np.abs(a), direct))


@pytest.mark.parametrize("polarization", ["TE", "TM"])
def test_metal_reflects_totally_at_every_angle(polarization):
    """A conductor of 1e7 S/m: |Gamma| = 1 within 0.05 dB down to 12 deg grazing, either
    polarisation (its surface resistance takes the rest), and a thin metal slab reflects
    as a thick one; TM has the pseudo-Brewster dip at grazing (|Gamma| < 0.5)."""
    f = 77e9
    eps = material_properties("metal", f).complex_permittivity(f)
    for c in (1.0, 0.7, 0.2):
        g = fresnel_half_space(eps, c, polarization)
        assert -20 * np.log10(abs(g)) < 0.05
        assert slab_reflection(eps, c, thickness_m=0.001, wavelength_m=constants.c / f,
                               polarization=polarization) == pytest.approx(g, abs=1e-6)
    if polarization == "TM":  # the pseudo-Brewster dip of a conductor, at cos(theta) ~ 1 / sqrt|eps|
        assert abs(fresnel_half_space(eps, 1.0 / math.sqrt(abs(eps)), "TM")) < 0.5


def test_a_walls_static_return_is_friis_over_twice_its_distance():
    """Radar -> wall -> radar at normal incidence: delay 2d / c, zero Doppler, amplitude
    sqrt(P_t) G lambda / (4 pi 2d) |Gamma(0)| (a mirror: the radar's image at 2d)."""
    d = 6.0
    env = {"walls": [{"position_m": [d, 0.0, 1.0], "size_m": [4.0, 3.0], "orientation_deg": [90, 0, 0],
                      "material": "metal"}]}
    sc = scene([], env)
    a, length, fd = live_paths(sc, include_static=True)
    r = sc.radar
    k = np.isclose(length, 2 * d, atol=1e-9)
    assert k.sum() == 1 and fd[k][0] == 0.0
    eps = material_properties("metal", r.carrier_frequency_hz).complex_permittivity(r.carrier_frequency_hz)
    expect = (math.sqrt(r.tx_power_w) * r.antenna_gain_linear * r.wavelength_m / (4 * math.pi * 2 * d)
              * abs(fresnel_half_space(eps, 1.0, "TE")))
    assert abs(a[k][0]) == pytest.approx(expect, rel=1e-9)
    cube = backend_for(sc).static_cube(sc)
    assert cube.shape == (r.n_channels, 1, r.samples_per_chirp) and np.abs(cube).max() > 0


def test_a_target_behind_a_box_loses_its_direct_path_and_its_label():
    target = (6.0, 0.0, 1.0)
    box = {"boxes": [{"position_m": [3.0, 0.0, 1.0], "size_m": [0.5, 2.0, 2.0], "material": "metal"}]}
    side = {"boxes": [{"position_m": [3.0, 3.0, 1.0], "size_m": [0.5, 2.0, 2.0], "material": "metal"}]}
    hidden = fs.render_frame(scene([point(target, (-1.0, 0, 0))], box, raytrace={"clutter": False}), 0)
    open_ = fs.render_frame(scene([point(target, (-1.0, 0, 0))], side, raytrace={"clutter": False}), 0)
    assert hidden.targets.shape[0] == 1 and hidden.boxes.shape[0] == 0
    assert open_.boxes.shape[0] >= 1
    assert hidden.rd_clean_db.max() < open_.rd_clean_db.max() - 60.0


def test_rough_ground_clutter_is_reproducible_and_grows_as_s_squared():
    """Diffuse clutter (raytrace.clutter_diffuse) of a rough ground: the same seed the same
    cube; its power 4 S^2 |Gamma|^2 cos^2 dA, so S = 0.2 against S = 0.1 gives +6 dB (the
    specular returns are scaled by sqrt(1 - S^2), the clutter by the smooth surface's Gamma)."""
    def cube(s, seed=1):
        sc = scene([], {"ground": {"height_m": 0.0, "material": "concrete", "scattering_coefficient": s}},
                   raytrace={"clutter_diffuse": True}, seed=seed)
        from fmcw_sim._src.images import diffuse_points, scene_geometry

        refl, occ, _ = scene_geometry(sc)
        return diffuse_points(sc, refl, occ)
    p1, s1 = cube(0.1)
    p2, s2 = cube(0.2)
    again, s_again = cube(0.1)
    np.testing.assert_array_equal(p1, again)
    np.testing.assert_array_equal(s1, s_again)
    assert 10 * np.log10(s2.sum() / s1.sum()) == pytest.approx(10 * np.log10(4.0),
                                                               abs=0.05)
    assert not np.array_equal(cube(0.1, seed=2)[0], p1)


def test_analytic_refuses_meshes_naming_the_backend():
    with pytest.raises(ConfigError, match="image method") as exc:
        fs.scene_from_dict({"radar": RADAR, "frames": 1, "backend": "analytic",
                            "environment": {"meshes": [{"file": "car.ply", "units": "m", "material": "metal"}]}})
    assert str(exc.value).startswith("backend")


def test_a_multichannel_radar_keeps_the_reverse_paths_apart():
    """With several virtual channels the two cross paths reach the array along different
    directions, so they stay two paths (the same delay at the array's centre)."""
    radar = {"preset": "openradar-xwr", "position_m": [0.0, 0.0, 1.0]}
    sc = fs.scene_from_dict({"radar": radar, "frames": 1, "backend": "analytic", "targets": [point((5.0, 0.5, 0.6))],
                             "noise": {"thermal": False}, "environment": {"ground": {"material": "concrete"}}})
    assert sc.radar.n_channels > 1
    p = backend_for(sc).paths(sc, 0.0, np.zeros((sc.radar.n_tx, 1)), include_static=False).paths
    assert np.count_nonzero(np.abs(p.amplitude[0, 0]) > 0) == 4


def test_extremes_stay_finite_and_labelled():
    """The radar inside a box (every path blocked: a clean map of nothing, the target
    unlabelled), a wall through the radar, a target behind a wall (its truth row kept, no
    box): finite maps, no warning; more reflectors than the image method takes is an error
    naming the environment, and auto takes the ray tracer for them."""
    import warnings

    from fmcw_sim._src.resolution import resolve_backend

    tgt = [point((5.0, 0.0, 1.0), (-1.0, 0.0, 0.0))]
    cases = {"inside a box": {"boxes": [{"position_m": [0, 0, 1], "size_m": [2, 2, 2], "material": "metal"}]},
             "wall through the radar": {"walls": [{"position_m": [0, 0, 1], "size_m": [4, 3],
                                                   "orientation_deg": [90, 0, 0], "material": "concrete"}]},
             "behind a wall": {"walls": [{"position_m": [3, 0, 1], "size_m": [4, 3], "orientation_deg": [90, 0, 0],
                                          "material": "concrete"}]}}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, env in cases.items():
            f = fs.render_frame(scene(tgt, env, noise={"thermal": True}), 0)
            assert np.isfinite(f.rd_db).all() and np.isfinite(f.rd_clean_db).all(), name
            assert f.targets.shape[0] == 1
            if name != "wall through the radar":
                assert f.boxes.shape[0] == 0, name
    many = {"boxes": [{"position_m": [5, 2 + 3 * i, 1], "size_m": [1, 1, 1], "material": "metal"} for i in range(22)]}
    with pytest.raises(ConfigError, match="at most 128") as exc:
        scene(tgt, many)
    assert str(exc.value).startswith("environment")
    auto = fs.scene_from_dict({"radar": RADAR, "frames": 1, "environment": many})
    assert resolve_backend(auto)[0] == "raytrace"


def test_the_batched_leg_test_misses_no_leg_that_exists():
    """`legs_may_exist` screens every leg type at once before the exact per-leg geometry:
    it must hold wherever `leg_vertices` does (a necessary condition), over drawn streets of
    building fronts, cars and posts and points anywhere in front of the radar, the radar
    height and pitch drawn too."""
    from fmcw_sim._src import images

    cfg = fs.dataset_config_from_dict({**_streets(), "backend": "analytic", "fidelity": "rd-direct"})
    rng = np.random.default_rng(5)
    existing = screened = total = 0
    for s in range(0, 60, 5):
        sc = cfg.sequence_scene(s)
        refl, _, legs = images.scene_geometry(sc)
        radar_pos = np.asarray(sc.radar.position_m, float)
        p = np.column_stack([rng.uniform(0.3, 14.0, 300), rng.uniform(-7.0, 7.0, 300), rng.uniform(0.0, 2.5, 300)])
        may = images.legs_may_exist(refl, legs, radar_pos, p)
        for k, leg in enumerate(legs):
            ok, _ = images.leg_vertices(refl, leg, radar_pos, p)
            assert not (ok & ~may[k]).any(), (s, leg.order)
            existing += int(ok.sum())
        # a person's scatterers (a cluster half a metre across): most leg types reach none
        body = np.array([rng.uniform(2.0, 11.0), rng.uniform(-3.0, 3.0), 1.0]) + rng.uniform(-0.3, 0.3, (20, 3))
        screened += int((~images.legs_may_exist(refl, legs, radar_pos, body).any(axis=1)).sum())
        total += len(legs)
    assert existing > 1000 and screened > 0.5 * total


def _streets() -> dict:
    from pathlib import Path

    import yaml

    return yaml.safe_load((Path(__file__).parents[1] / "scenes" / "streets_dataset.yaml").read_text())


@pytest.mark.parametrize("offset_m", [0.5, 0.05, 0.005])
def test_grazing_incidence_on_a_metal_wall_along_the_line_of_sight(offset_m):
    """A radar and a target ``offset_m`` off a metal wall that runs along the line of sight,
    10 m apart: the wall's legs meet it at grazing incidence (cos theta_i = 2 offset /
    length, down to 0.001). Metal reflects totally at every angle (Balanis sec. 5.3), and
    a vertical field on a vertical wall is TE, Gamma = -1: each once-reflected leg carries
    -1 times the direct leg's field scaled by the lengths (the reciprocal pair one path of
    twice it), the twice-reflected path +1; the paths merge with the direct one as the
    offset goes to 0, and the map stays finite."""
    wall = {"walls": [{"position_m": [5.0, offset_m, 1.0], "size_m": [30.0, 3.0], "orientation_deg": [0, 0, 0],
                       "material": "metal"}]}
    sc = scene([point((10.0, 0.0, 1.0), (-1.0, 0.0, 0.0))], wall)
    a, length, _ = live_paths(sc)
    d0, d1 = 10.0, float(np.hypot(10.0, 2 * offset_m))  # the direct leg and the wall's (unfolded)
    assert np.sort(length) == pytest.approx([2 * d0, d0 + d1, 2 * d1], abs=1e-9)
    by = {round(float(x), 6): v for x, v in zip(length, a)}
    direct, once, twice = by[round(2 * d0, 6)], by[round(d0 + d1, 6)], by[round(2 * d1, 6)]
    gamma = fresnel_half_space(material_properties("metal", sc.radar.carrier_frequency_hz).complex_permittivity(
        sc.radar.carrier_frequency_hz), 2 * offset_m / d1, "TE")
    assert once / direct == pytest.approx(2.0 * gamma * d0 / d1, rel=1e-6)
    assert twice / direct == pytest.approx(gamma ** 2 * (d0 / d1) ** 2, rel=1e-6)
    assert abs(gamma + 1.0) < 1e-3
    f = fs.render_frame(sc, 0)
    assert np.isfinite(f.rd_clean_db).all() and f.boxes.shape[0] == 1
