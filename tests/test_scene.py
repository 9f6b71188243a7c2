"""Scene parsing details users rely on."""

from __future__ import annotations

from pathlib import Path

import pytest

import fmcw_sim as fs
from fmcw_sim._src.scene import parse_yaml


def test_exponent_without_a_dot_is_a_number():
    """YAML 1.1 (PyYAML) reads 77e9 as a string; scenes read it as 77 GHz."""
    data = parse_yaml("a: 77e9\nb: 1.5e9\nc: -3e-6\nd: 5\ne: '77e9'\n")
    assert data == {"a": 77e9, "b": 1.5e9, "c": -3e-6, "d": 5, "e": "77e9"}
    scene = fs.scene_from_dict({"radar": {"preset": "tef810x-paper", **parse_yaml("carrier_frequency_hz: 76.5e9")},
                                "frames": 1})
    assert scene.radar.carrier_frequency_hz == 76.5e9


def test_preset_overrides_and_derived_quantities():
    radar = fs.load_preset("tef810x-paper", range_bins=64, n_rx=2)
    assert radar.range_bins == 64 and radar.n_channels == 2
    assert radar.range_resolution_m == pytest.approx(0.0999, abs=1e-4)  # c / (2 * 1.5 GHz)
    assert radar.max_velocity_mps == pytest.approx(6.667, abs=1e-3)  # lambda / (4 * 146 us), NOTES §1
    assert radar.max_range_m == pytest.approx(25.58, abs=0.01)  # f_s c / (2 S) / 2 for a real ADC
    assert fs.load_preset("openradar-xwr").range_resolution_m == pytest.approx(0.0488, abs=1e-4)


def test_scene_round_trips_through_its_yaml():
    scene = fs.load_scene(Path(__file__).resolve().parents[1] / "scenes" / "pedestrian_and_cyclist.yaml")
    assert fs.scene_from_dict(parse_yaml(scene.to_yaml())) == scene


def test_inputs_are_not_mutated():
    data = {"radar": {"preset": "tef810x-paper"}, "frames": 2, "targets": [{"type": "point", "position_m": [5, 0, 1]}]}
    before = repr(data)
    fs.scene_from_dict(data)
    assert repr(data) == before
