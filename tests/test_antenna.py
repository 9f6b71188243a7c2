"""Antenna patterns: a Gaussian main lobe of stated -3 dB beamwidths, the same in the
analytic and the ray-traced backends (issue 11, part 3; presets stay isotropic until
their datasheet beamwidths are sourced)."""

from __future__ import annotations

import math
import os

import pytest

import fmcw_sim as fs

PATTERN = {"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 60.0, "elevation_beamwidth_deg": 20.0}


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
    assert peak_db(scene(PATTERN, (r, 0, 1))) == pytest.approx(peak_db(scene({}, (r, 0, 1))), abs=1e-9)
    for axis, half in (("az", 30.0), ("el", 10.0)):
        a = math.radians(half)
        pos = (r * math.cos(a), r * math.sin(a), 1.0) if axis == "az" else (r * math.cos(a), 0.0, 1 + r * math.sin(a))
        loss = peak_db(scene(PATTERN, pos)) - peak_db(scene({}, pos))
        assert loss == pytest.approx(20 * math.log10(0.5), abs=1e-6)


@pytest.mark.parametrize("pattern, field", [
    ({"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 0.0, "elevation_beamwidth_deg": 20.0},
     "radar.azimuth_beamwidth_deg"),
    ({"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 60.0, "elevation_beamwidth_deg": -5.0},
     "radar.elevation_beamwidth_deg"),
    ({"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 60.0}, "radar.elevation_beamwidth_deg"),
    ({"azimuth_beamwidth_deg": 60.0}, "radar.azimuth_beamwidth_deg"),
    ({"antenna_pattern": "horn"}, "radar.antenna_pattern"),
])
def test_bad_patterns_name_the_field(pattern, field):
    with pytest.raises(fs.ConfigError) as info:
        scene(pattern, (6.0, 0.0, 1.0))
    assert info.value.field == field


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
    iso = fs.clean_map_db(scene({}, (8.0, 0.0, 1.0), backend="raytrace", **ground), 0, "chirp")
    beam = fs.clean_map_db(scene(PATTERN, (8.0, 0.0, 1.0), backend="raytrace", **ground), 0, "chirp")
    n0 = radar.n_doppler // 2
    assert iso[n0, k] - beam[n0, k] > 60.0  # a 20 deg beam is 4 ln2 (90/20)^2 x 4.34 = 243 dB down two-way
