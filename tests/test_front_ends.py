"""Front ends drawn per sequence (dataset config ``front_end``, issue 31): reproducible
draws on a stream of their own, each impairment at its probability, bad ranges refused at
load naming the field, and rendered datasets whose noise floor follows each sequence's
drawn front end (the thermal floor dB for dB with the noise figure: k T0 F B)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import fmcw_sim as fs
from fmcw_sim import ConfigError
from fmcw_sim._src.core.impairments import quantization_error_power, quantize

SCENES = Path(__file__).resolve().parents[1] / "scenes"

TINY_RADAR = {"preset": "tef810x-paper", "samples_per_chirp": 64, "sample_rate_hz": 640000.0,
              "chirps_per_frame": 32, "range_bins": 32}


def config(front_end=None, **over) -> dict:
    c = {"radar": dict(TINY_RADAR), "frames": 2, "n_sequences": 6, "seed": 3, "fidelity": "frame",
         "start_range_m": {"uniform": [1.5, 2.8]}, "objects": {"min": 1, "max": 2}}
    if front_end is not None:
        c["front_end"] = front_end
    return c | over


FRONT_END = {"noise_figure_db": {"uniform": [8.0, 30.0]},
             "adc": {"probability": 0.5, "bits": {"choice": [8, 12, 16]}, "full_scale_dbm": {"uniform": [-35, -10]}},
             "leakage": {"power_dbm": {"uniform": [-70, -30]}, "range_m": {"uniform": [0.0, 0.15]}},
             "dc_offset": {"probability": 0.3, "level_dbm": {"uniform": [-90, -60]}},
             "phase_noise": {"probability": 0.2, "dbc_hz_at_100khz": {"uniform": [-100, -85]}}}


def test_draws_are_reproducible_per_sequence_and_leave_the_targets_alone():
    c = fs.dataset_config_from_dict(config(FRONT_END))
    again = fs.dataset_config_from_dict(config(FRONT_END, n_sequences=50))
    plain = fs.dataset_config_from_dict(config())
    for s in range(6):
        a, b = c.sequence_scene(s), again.sequence_scene(s)
        assert a.radar == b.radar and a.impairments == b.impairments
        # the front end draws on a stream of its own: the targets are those of the config without it
        assert a.targets == plain.sequence_scene(s).targets
        assert 8.0 <= a.radar.noise_figure_db <= 30.0 and a.impairments.leakage is not None
    nf = {c.sequence_scene(s).radar.noise_figure_db for s in range(6)}
    assert len(nf) == 6                          # drawn anew for every sequence
    other = fs.dataset_config_from_dict(config(FRONT_END, seed=4))
    assert other.sequence_scene(0).radar.noise_figure_db != c.sequence_scene(0).radar.noise_figure_db


def test_each_impairment_appears_at_its_probability():
    """Over 400 sequences: ADC at 0.5, DC offset at 0.3, phase noise at 0.2, leakage always
    (binomial sd at most 2.5 %: the bounds are 4 sd); bits only from the choice."""
    c = fs.dataset_config_from_dict(config(FRONT_END, n_sequences=400))
    scenes = [c.sequence_scene(s) for s in range(400)]
    share = {k: np.mean([getattr(sc.impairments, k) is not None for sc in scenes])
             for k in ("adc", "dc_offset_dbm", "phase_noise", "leakage")}
    assert abs(share["adc"] - 0.5) < 0.1 and abs(share["dc_offset_dbm"] - 0.3) < 0.1
    assert abs(share["phase_noise"] - 0.2) < 0.08 and share["leakage"] == 1.0
    bits = {sc.impairments.adc.bits for sc in scenes if sc.impairments.adc is not None}
    assert bits == {8, 12, 16}
    never = fs.dataset_config_from_dict(config({"adc": {"probability": 0.0, "bits": 8, "full_scale_dbm": -20}}))
    assert all(never.sequence_scene(s).impairments is None for s in range(6))
    # a drawn noise figure acts at every level, and rd-direct takes leakage, DC and an ADC it can model
    rd = fs.dataset_config_from_dict(config({"noise_figure_db": 12.5, "leakage": {"power_dbm": -60},
                                             "adc": {"bits": 14, "full_scale_dbm": -40}}, fidelity="rd-direct"))
    assert rd.sequence_scene(0).radar.noise_figure_db == 12.5 and rd.sequence_scene(0).impairments.adc.bits == 14
    assert fs.load_dataset_config(SCENES / "front_ends_fast_dataset.yaml").fidelity == "rd-direct"


@pytest.mark.parametrize("front_end, over, field, message", [
    ({"noise_figure_db": {"uniform": [-1, 3]}}, {}, "front_end.noise_figure_db", r"must lie in \[0, 60\]"),
    ({"noise_figure_db": {"normal": [10, 3]}}, {}, "front_end.noise_figure_db", "add clip"),
    ({"adc": {"bits": {"choice": [0, 8]}, "full_scale_dbm": -20}}, {}, "front_end.adc.bits", r"\[1, 32\]"),
    ({"adc": {"bits": 8}}, {}, "front_end.adc.full_scale_dbm", "required"),
    ({"adc": {"bits": {"choice": []}, "full_scale_dbm": -20}}, {}, "front_end.adc.bits", "at least 1"),
    ({"adc": {"bits": 8.5, "full_scale_dbm": -20}}, {}, "front_end.adc.bits", r"integer or \{choice"),
    ({"adc": {"probability": 1.5, "bits": 8, "full_scale_dbm": -20}}, {}, "front_end.adc.probability",
     "less than or equal to 1"),
    ({"leakage": {"power_dbm": -40, "range_m": {"uniform": [-1, 0.1]}}}, {}, "front_end.leakage.range_m",
     r"must lie in \[0, 100\]"),
    ({"dc_offset": {"level_dbm": {"uniform": [-400, -60]}}}, {}, "front_end.dc_offset.level_dbm", r"\[-300, 60\]"),
    ({"iq_imbalance": {"gain_db": 0.5}}, {}, "front_end.iq_imbalance", "complex"),
    ({"phase_noise": {"dbc_hz_at_100khz": {"uniform": [-100, -80]}, "floor_dbc_hz": -90}}, {},
     "front_end.phase_noise.floor_dbc_hz", "below the close-in"),
    ({"phase_noise": {"dbc_hz_at_100khz": -90}}, {"fidelity": "rd-direct"}, "front_end.phase_noise", "rd-direct"),
    ({"adc": {"bits": {"choice": [8, 12]}, "full_scale_dbm": -20}}, {"fidelity": "rd-direct"}, "front_end.adc",
     "does not dither"),
    ({"adc": {"bits": 14, "full_scale_dbm": -40}, "leakage": {"power_dbm": {"uniform": [-60, -30]}}},
     {"fidelity": "rd-direct"}, "front_end.adc", "clips"),
    ({"leakage": {"power_dbm": -40}}, {"impairments": {"dc_offset_dbm": -70}}, "front_end", "not in both"),
    ({"azimuth_beamwidth_deg": 60}, {"radar": {**TINY_RADAR, "antenna_pattern": "isotropic"}},
     "front_end.azimuth_beamwidth_deg", "antenna_pattern: gaussian"),
    ({"noise_figure": 10}, {}, "front_end.noise_figure", "unknown key"),
])
def test_bad_front_ends_are_refused_at_load_naming_the_field(front_end, over, field, message):
    with pytest.raises(ConfigError, match=message) as exc:
        fs.dataset_config_from_dict(config(front_end, **over))
    assert str(exc.value).startswith(field), str(exc.value)


def test_complex_sampling_takes_a_drawn_iq_imbalance():
    c = fs.dataset_config_from_dict(config({"iq_imbalance": {"gain_db": {"uniform": [-1, 1]},
                                                             "phase_deg": {"normal": [0, 2], "clip": [-5, 5]}}},
                                           radar={**TINY_RADAR, "sampling": "complex"}))
    iq = [c.sequence_scene(s).impairments.iq_imbalance for s in range(6)]
    assert all(-1 <= x.gain_db <= 1 and -5 <= x.phase_deg <= 5 for x in iq) and len({x.gain_db for x in iq}) == 6


def test_rendered_floors_follow_each_sequences_drawn_front_end(tmp_path):
    """Empty sequences at rd-direct with a noise figure drawn in [5, 25] dB: each sequence's
    median floor minus its drawn noise figure is one constant (thermal noise k T0 F B_n, so
    the floor moves dB for dB with F; IEEE Std 145), within 0.3 dB. At frame with an 8-bit
    or a 16-bit ADC of -20 dBm full scale drawn, the 8-bit sequences' floors lie higher
    (quantisation noise, 6 dB a bit). Each sequence's stored scene holds its front end."""
    c = fs.dataset_config_from_dict(config({"noise_figure_db": {"uniform": [5.0, 25.0]}}, fidelity="rd-direct",
                                           objects={"min": 0, "max": 0}, frames=3))
    path = fs.render_dataset_to_file(c, tmp_path / "nf.h5")
    with fs.open_dataset(path) as ds:
        d = ds.read()
        nf = [yaml.safe_load(ds.sequence_info(s)["scene"])["radar"]["noise_figure_db"] for s in range(6)]
    floors = np.median(d.rd_db.reshape(6, -1), axis=1)
    offset = floors - np.asarray(nf)
    assert np.ptp(np.asarray(nf)) > 5.0 and np.ptp(offset) < 0.3, (nf, floors)
    c = fs.dataset_config_from_dict(config({"noise_figure_db": 10.0,
                                            "adc": {"bits": {"choice": [8, 16]}, "full_scale_dbm": -20.0}},
                                           objects={"min": 0, "max": 0}, frames=2, n_sequences=8))
    path = fs.render_dataset_to_file(c, tmp_path / "adc.h5")
    with fs.open_dataset(path) as ds:
        d = ds.read()
        bits = [yaml.safe_load(ds.sequence_info(s)["scene"])["impairments"]["adc"]["bits"] for s in range(8)]
    floors = np.median(d.rd_db.reshape(8, -1), axis=1)
    bits = np.asarray(bits)
    assert set(bits) == {8, 16}
    assert floors[bits == 8].min() > floors[bits == 16].max() + 3.0, (bits, floors)


# ---------------------------------------------------------------- rd-direct's map model of a front end
@pytest.mark.parametrize("bits, sigma, closed", [
    (10, 0.05, "bennett"),   # many steps: Delta^2 / 12 (Bennett 1948)
    (8, 1e-4, "sub-step"),   # far below a step: the mid-rise output is +-Delta/2
    (8, 0.003, None),        # about a step: neither limit
    (4, 0.6, None),          # past full scale: the clipped tails add
    (20, 3.0, None),         # a fine quantiser driven far past full scale (the few-cells branch)
])
def test_quantisation_error_power_is_the_gaussian_inputs(bits, sigma, closed):
    """quantization_error_power, summed in closed form cell by cell, against the quantiser
    itself on 2e6 Gaussian samples (1 % at this sample size), and against Bennett's
    Delta^2/12 and the sub-step Delta^2/4 - Delta sigma sqrt(2/pi) + sigma^2 in their limits."""
    rng = np.random.default_rng(5)
    x = rng.normal(0.0, sigma, 2_000_000)
    mc = np.mean((quantize(x, bits=bits, full_scale=1.0) - x) ** 2)
    got = quantization_error_power(sigma, bits=bits, full_scale=1.0)
    assert got == pytest.approx(mc, rel=0.01)
    step = 2.0 / 2**bits
    if closed == "bennett":
        assert got == pytest.approx(step**2 / 12, rel=1e-9)
    elif closed == "sub-step":
        assert got == pytest.approx(step**2 / 4 - step * sigma * np.sqrt(2 / np.pi) + sigma**2, rel=1e-6)
    assert quantization_error_power(0.0, bits=bits, full_scale=1.0) == pytest.approx(step**2 / 4)


def _scene(preset, level, targets=(), thermal=False, seed=0, **imp):
    return fs.scene_from_dict({"radar": {"preset": preset}, "frames": 1, "fidelity": level, "seed": seed,
                               "noise": {"thermal": thermal}, "targets": list(targets), "impairments": imp})


TARGET = [{"type": "point", "position_m": [4.0, 0.5, 1.0], "velocity_mps": [-2.0, 0.0, 0.0], "rcs_dbsm": 10.0}]


@pytest.mark.parametrize("preset, imp", [
    ("tef810x-paper", {"dc_offset_dbm": -60.0}),
    ("tef810x-paper", {"leakage": {"power_dbm": -50.0, "range_m": 0.05}, "dc_offset_dbm": -70.0}),
    ("openradar-xwr", {"leakage": {"power_dbm": -50.0, "range_m": 0.07}, "dc_offset_dbm": -70.0}),
    ("openradar-xwr", {"iq_imbalance": {"gain_db": 1.0, "phase_deg": 5.0}, "leakage": {"power_dbm": -50.0},
                       "dc_offset_dbm": -70.0}),
])
def test_rd_direct_writes_the_front_ends_tones_as_frame_does(preset, imp):
    """Leakage, DC offset and IQ imbalance are linear in the IF signal: rd-direct writes them
    as tones (and, with IQ imbalance, every tone's image at K2/K1), so its noisy map is
    frame's to within the target's own rd-direct error (0.05 dB over the map's top 60 dB)."""
    a = fs.render_frame(_scene(preset, "rd-direct", TARGET, **imp), 0)
    b = fs.render_frame(_scene(preset, "frame", TARGET, **imp), 0)
    top = b.rd_db > b.rd_db.max() - 60.0
    assert np.abs(a.rd_db - b.rd_db)[top].max() < 0.05
    plain = fs.render_frame(_scene(preset, "rd-direct", TARGET), 0)
    assert np.abs(a.rd_db - plain.rd_db)[top].max() > 20.0  # the impairments are there
    np.testing.assert_array_equal(a.rd_clean_db, plain.rd_clean_db)  # and the clean map stays the targets'


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
@pytest.mark.parametrize("steps_per_sigma", [2.0, 8.0])
def test_rd_direct_adc_floor_is_frames_where_the_noise_dithers_it(preset, steps_per_sigma):
    """An ADC whose step is at most 2 sigma of the thermal noise: its error is white of
    Delta^2/12 (plus the thermal noise's own), which rd-direct adds as noise: the floor of
    an empty and of a target's map (4 seeds) within 0.25 dB of frame's, and the ADC's own
    share visible (the floor 1.2 dB up at a step of 2 sigma)."""
    radar = fs.load_preset(preset)
    sigma = np.sqrt(radar.noise_power_w if radar.sampling == "real" else radar.noise_power_w / 2.0)
    bits = 14
    # the full scale whose step is 1/steps_per_sigma of the noise's sigma: A = step 2^bits / 2
    amp = sigma / steps_per_sigma * 2**bits / 2.0
    adc = {"bits": bits, "full_scale_dbm": float(10 * np.log10(amp**2 / 2.0) + 30.0)}
    for targets in ((), TARGET):
        floors = {lv: np.mean([np.median(fs.render_frame(_scene(preset, lv, targets, True, seed, adc=adc), 0).rd_db)
                               for seed in range(4)]) for lv in ("rd-direct", "frame")}
        assert floors["rd-direct"] == pytest.approx(floors["frame"], abs=0.25), floors
    plain = np.mean([np.median(fs.render_frame(_scene(preset, "rd-direct", (), True, seed), 0).rd_db)
                     for seed in range(4)])
    rise = 10 * np.log10(1 + (1 / steps_per_sigma) ** 2 / 12)  # Delta^2/12 over sigma^2
    assert floors["rd-direct"] - plain == pytest.approx(rise, abs=0.15)


def test_rd_direct_warns_where_a_target_would_clip_its_adc():
    """A return above full scale clips the ADC: frame makes its harmonics, rd-direct cannot and says so."""
    adc = {"bits": 14, "full_scale_dbm": -70.0}  # the target reads -64 dBm per sample
    with pytest.warns(RuntimeWarning, match="clips"):
        fs.render_frame(_scene("tef810x-paper", "rd-direct", TARGET, True, adc=adc), 0)
