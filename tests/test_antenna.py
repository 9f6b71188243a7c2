"""Antenna patterns: a Gaussian main lobe of stated -3 dB beamwidths, the same in the
analytic and the ray-traced backends, and the presets' patterns, whose directivity is
their stated gain (issue 11, part 3)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import fmcw_sim as fs

PATTERN = {"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 60.0, "elevation_beamwidth_deg": 20.0}
ISOTROPIC = {"antenna_pattern": "isotropic"}


def scene(pattern: dict, pos, backend="analytic", **kw):
    return fs.scene_from_dict({"radar": {"preset": "tef810x-paper", "position_m": [0, 0, 1], **pattern},
                               "frames": 1, "backend": backend, "fidelity": "chirp", "noise": {"thermal": False},
                               "targets": [{"type": "point", "position_m": list(pos)}], **kw})


def peak_db(sc) -> float:
    return float(fs.clean_map_db(sc, 0, "chirp").max())


def test_boresight_is_unchanged_and_the_half_power_angle_costs_6_db():
    """On boresight g = 1; at half the -3 dB beamwidth off boresight (the half-power
    point) one way is -3.01 dB, so the two-way return is -6.02 dB (10 log10 0.25)."""
    r = 6.0
    assert peak_db(scene(PATTERN, (r, 0, 1))) == pytest.approx(peak_db(scene(ISOTROPIC, (r, 0, 1))), abs=1e-9)
    for axis, half in (("az", 30.0), ("el", 10.0)):
        a = math.radians(half)
        pos = (r * math.cos(a), r * math.sin(a), 1.0) if axis == "az" else (r * math.cos(a), 0.0, 1 + r * math.sin(a))
        loss = peak_db(scene(PATTERN, pos)) - peak_db(scene(ISOTROPIC, pos))
        assert loss == pytest.approx(20 * math.log10(0.5), abs=1e-6)


@pytest.mark.parametrize("pattern, field", [
    ({"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 0.0, "elevation_beamwidth_deg": 20.0},
     "radar.azimuth_beamwidth_deg"),
    ({"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 60.0, "elevation_beamwidth_deg": -5.0},
     "radar.elevation_beamwidth_deg"),
    ({"antenna_pattern": "isotropic", "azimuth_beamwidth_deg": 60.0}, "radar.azimuth_beamwidth_deg"),
    ({"antenna_pattern": "horn"}, "radar.antenna_pattern"),
])
def test_bad_patterns_name_the_field(pattern, field):
    with pytest.raises(fs.ConfigError) as info:
        scene(pattern, (6.0, 0.0, 1.0))
    assert info.value.field == field


def test_a_gaussian_pattern_without_a_preset_needs_both_widths():
    from fmcw_sim._src.radar import PRESETS, radar_from_dict

    fields = {k: v for k, v in PRESETS["tef810x-paper"].items() if not k.endswith("beamwidth_deg")}
    with pytest.raises(fs.ConfigError) as info:
        radar_from_dict({**fields, "azimuth_beamwidth_deg": 60.0})
    assert info.value.field == "radar.elevation_beamwidth_deg"


@pytest.mark.parametrize("preset, gain_dbi, width_deg", [("tef810x-paper", 10.0, 63.8), ("openradar-xwr", 9.0, 72.8)])
def test_preset_patterns_are_lossless_antennas_of_their_stated_gain(preset, gain_dbi, width_deg):
    """No datasheet gives either preset's pattern: each takes a Gaussian lobe of equal
    widths whose directivity is the preset's (assumed) peak gain, i.e. a lossless
    antenna (an isotropic pattern at 10 dBi would radiate 10 times the power it is fed).
    The 0.1-deg rounding of the widths moves the directivity by < 0.02 dB; toward the
    nadir (90 deg down) one way is exp(-4 ln2 (90 / width)^2)."""
    r = fs.load_preset(preset)
    assert (r.antenna_pattern, r.azimuth_beamwidth_deg, r.elevation_beamwidth_deg) == ("gaussian", width_deg, width_deg)
    assert r.antenna_gain_dbi == gain_dbi
    assert r.derived()["antenna_directivity_dbi"] == pytest.approx(gain_dbi, abs=0.02)
    nadir = float(r.pattern_gain(np.array([0.0, 0.0, -1.0])))
    assert 10 * math.log10(nadir) == pytest.approx(-4 * math.log(2) * (90 / width_deg) ** 2 * 10 / math.log(10),
                                                   abs=1e-9)
    assert 10 * math.log10(nadir) < -18.0  # two way < -36 dB
    iso = fs.load_preset(preset, antenna_pattern="isotropic")  # the preset's widths go with its pattern
    assert iso.pattern_gain(np.array([0.0, 0.0, -1.0])) is None and iso.azimuth_beamwidth_deg is None
    assert iso.derived()["antenna_directivity_dbi"] == 0.0


@pytest.mark.parametrize("az, el", [(4.0, 2.5), (60.0, 20.0), (170.0, 150.0)])
def test_gaussian_directivity_against_quadrature_and_the_narrow_beam_limit(az, el):
    """4 pi / integral of g over the sphere, by 2-D quadrature; narrow beams tend to
    16 ln 2 / (theta_az theta_el) (Balanis, Antenna Theory, 4th ed., sec. 2.7), within
    0.1 % at 4 x 2.5 deg."""
    from scipy import integrate

    from fmcw_sim._src.core.antenna import gaussian_directivity

    d = gaussian_directivity(azimuth_beamwidth_deg=az, elevation_beamwidth_deg=el)
    a, e = math.radians(az), math.radians(el)
    integral = integrate.dblquad(lambda y, x: math.exp(-4 * math.log(2) * ((x / a) ** 2 + (y / e) ** 2)) * math.cos(y),
                                 -math.pi, math.pi, -math.pi / 2, math.pi / 2, epsabs=1e-13, epsrel=1e-12)[0]
    assert d == pytest.approx(4 * math.pi / integral, rel=1e-8)
    if az < 10:
        assert d == pytest.approx(16 * math.log(2) / (a * e), rel=1e-3)
    with pytest.raises(ValueError):
        gaussian_directivity(azimuth_beamwidth_deg=0.0, elevation_beamwidth_deg=el)


def _ray_tracer() -> bool:
    try:
        from fmcw_sim._src.raytrace.llvm import find_libllvm

        find_libllvm()
        import sionna.rt  # noqa: F401
        return True
    except Exception:
        return os.environ.get("CI") == "true"  # CI installs it: there a missing one fails


@pytest.mark.skipif(not _ray_tracer(), reason="Sionna RT or libLLVM >= 19 missing")
def test_ray_traced_pattern_matches_the_analytic_one_and_quiets_the_nadir_ground_return():
    pos = (5.0, 2.0, 1.8)  # 22 deg off in azimuth, 9 deg up
    rt = {"raytrace": {"clutter": False, "samples_per_point": 1000}}
    a, t = peak_db(scene(PATTERN, pos)), peak_db(scene(PATTERN, pos, backend="raytrace", **rt))
    assert t == pytest.approx(a, abs=0.05)
    # the ground's specular return straight below the radar (1 m: elevation -90 deg)
    ground = {"environment": {"ground": {"height_m": 0.0, "material": "concrete"}},
              "raytrace": {"samples_per_point": 1000, "clutter_samples": 20000}}
    radar = fs.load_preset("tef810x-paper")
    k = int(round(1.0 / radar.range_resolution_m))
    # isotropic, not the preset's own lobe: since 0.7.1 presets have one, which leaves the
    # nadir return at the float32 floor too, where the difference is rounding (it passed
    # or failed with the CPU's vector unit)
    iso = fs.clean_map_db(scene(ISOTROPIC, (8.0, 0.0, 1.0), backend="raytrace", **ground), 0, "chirp")
    beam = fs.clean_map_db(scene(PATTERN, (8.0, 0.0, 1.0), backend="raytrace", **ground), 0, "chirp")
    n0 = radar.n_doppler // 2
    assert iso[n0, k] - beam[n0, k] > 60.0  # a 20 deg beam is 4 ln2 (90/20)^2 x 4.34 = 243 dB down two-way


def test_gaussian_directivity_takes_any_positive_width_and_refuses_zero():
    """Sub-degree beams are valid (a 0.5 x 0.5 deg lobe: 16 ln 2 / theta^2, the narrow-beam
    limit, 51.6 dBi); a zero width on either axis is refused, naming what is allowed."""
    from fmcw_sim._src.core.antenna import gaussian_directivity

    d = gaussian_directivity(azimuth_beamwidth_deg=0.5, elevation_beamwidth_deg=0.5)
    assert d == pytest.approx(16 * math.log(2) / math.radians(0.5) ** 2, rel=2e-5)  # next term ~1 of 1.5e5
    for az, el in ((0.0, 10.0), (10.0, 0.0), (-1.0, 10.0)):
        with pytest.raises(ValueError, match=r"^beamwidths must be > 0 deg$"):
            gaussian_directivity(azimuth_beamwidth_deg=az, elevation_beamwidth_deg=el)
