"""Fidelity levels: each against closed forms, against each other, and ``auto``.

Closed forms as in test_closed_forms.py (NOTES.md §2). The error figures are those of
benchmarks/fidelity_tradeoff.py: mean |dB error| over the target region (bins of the
label boxes within 20 dB of their box's peak) against the float64 ``sample`` level.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import constants

import fmcw_sim as fs
from fmcw_sim import map_errors
from fmcw_sim import noise_gain
from fmcw_sim import LEVELS, clean_map_db, predict_errors
from fmcw_sim import AnalyticBackend, frame_labels

from conftest import on_boresight, peak, point_scene
from test_closed_forms import expected_bins

REGION_DB = 20.0


def errors(scene, level, frame=0, precision="float64", ref=None):
    b = AnalyticBackend()
    ref = clean_map_db(scene, frame, "sample", b) if ref is None else ref
    test = clean_map_db(scene.with_overrides(precision=precision), frame, level, b)
    return map_errors(ref, test, frame_labels(scene, frame=frame)[1], region_db=REGION_DB,
                      dynamic_range_db=60.0)


@pytest.mark.parametrize("n_chirps", [15, 16])
def test_rd_direct_phases_match_the_chirp_level_for_odd_and_even_chirp_counts(n_chirps):
    """rd-direct writes each path's spectrum in closed form with its phase referred to
    the middle chirp, n_c // 2 (where its paths are evaluated); the chirp level sums the
    chirps themselves. At each target's peak cell the two complex values must agree:
    magnitude to 0.5 %, phase to 0.02 rad (measured: <= 0.005 rad). Referring the phase
    to n_c / 2 instead would, for an odd count, turn a 2.3 m/s target by half a chirp's
    Doppler phase, pi f_D T_c = 0.54 rad (f_D = 2 v / lambda, T_c = 146 us)."""
    from fmcw_sim._src.fidelity import frame_signals

    radar = fs.load_preset("tef810x-paper", chirps_per_frame=n_chirps)
    scene = point_scene("tef810x-paper", [on_boresight(radar, 5.03, 2.3), on_boresight(radar, 8.6, -1.1)],
                        chirps_per_frame=n_chirps)
    a = frame_signals(scene, 0, "rd-direct", backend=AnalyticBackend()).spec_clean[0]
    b = frame_signals(scene, 0, "chirp", backend=AnalyticBackend()).spec_clean[0].copy()
    for _ in range(2):  # the stronger target, then the other
        k = np.unravel_index(np.argmax(np.abs(b)), b.shape)
        ratio = a[k] / b[k]
        assert abs(ratio) == pytest.approx(1.0, rel=5e-3)
        assert abs(np.angle(ratio)) < 0.02
        b[max(0, k[0] - 3):k[0] + 4, max(0, k[1] - 3):k[1] + 4] = 0


@pytest.mark.parametrize("level", ["rd-direct", "frame", "chirp"])
def test_single_precision_scenes_keep_complex64_spectra(level):
    """``precision: float32`` halves the memory of every level's spectra: complex64
    (8 bytes a bin, against complex128's 16), clean and noisy."""
    from fmcw_sim._src.fidelity import frame_signals

    radar = fs.load_preset("tef810x-paper", chirps_per_frame=16)
    scene = point_scene("tef810x-paper", [on_boresight(radar, 5.0, 1.0)], chirps_per_frame=16, thermal=True)
    sig = frame_signals(scene.with_overrides(precision="float32"), 0, level, backend=AnalyticBackend())
    assert sig.spec_clean.dtype == np.complex64 and sig.spec_noisy.dtype == np.complex64


@pytest.mark.parametrize("preset", ["tef810x-paper", "openradar-xwr"])
@pytest.mark.parametrize("level", ["frame", "chirp", "sample"])
def test_single_precision_cubes_keep_the_adcs_type_and_the_double_precision_values(preset, level):
    """A float32 scene's IF cube is float32 for a real ADC and complex64 for a complex
    (I/Q) one (casting I/Q to float32 would drop Q: half the signal), and equals the
    float64 scene's cube to single-precision rounding (2^-24 relative per operation,
    IEEE 754; 1e-5 of the peak here over a few thousand terms)."""
    from fmcw_sim._src.fidelity import frame_cube

    radar = fs.load_preset(preset, chirps_per_frame=8)
    scene = point_scene(preset, [on_boresight(radar, 3.0, 1.0), on_boresight(radar, 1.5, -2.0)],
                        chirps_per_frame=8)
    x64, _ = frame_cube(scene, 0, level, AnalyticBackend())
    x32, _ = frame_cube(scene.with_overrides(precision="float32"), 0, level, AnalyticBackend())
    assert x32.dtype == (np.float32 if radar.sampling == "real" else np.complex64)
    assert x64.dtype == (np.float64 if radar.sampling == "real" else np.complex128)
    np.testing.assert_allclose(x32, x64, rtol=0, atol=1e-5 * np.abs(x64).max())


def test_rd_direct_from_the_label_paths_is_rd_direct_from_its_own_paths():
    """render_frame hands rd-direct the analytic paths it computed for the labels (they
    include the middle chirp n // 2), which saves evaluating the kinematics twice: the
    spectrum is the one rd-direct computes from its own paths at the middle chirp, bit
    for bit, for odd and even chirp counts and a walker's many scatterers."""
    from fmcw_sim._src.fidelity import frame_signals
    from fmcw_sim._src.labelling import label_paths

    for n_chirps in (15, 16):
        scene = fs.scene_from_dict({"radar": {"preset": "tef810x-paper", "chirps_per_frame": n_chirps}, "frames": 2,
                                    "targets": [{"type": "pedestrian", "position_m": [5.0, 0.5, 0.0],
                                                 "heading_deg": 200.0, "speed_mps": 1.3},
                                                {"type": "point", "position_m": [8.0, -1.0, 1.0],
                                                 "velocity_mps": [-2.0, 0.0, 0.0]}]})
        given = frame_signals(scene, 1, "rd-direct", backend=AnalyticBackend(), label_paths=label_paths(scene, 1))
        own = frame_signals(scene, 1, "rd-direct", backend=AnalyticBackend())
        np.testing.assert_array_equal(given.spec_clean, own.spec_clean)
        assert given.visible == own.visible


def test_the_sample_level_bounds_its_working_memory(monkeypatch):
    """The sample level evaluates the paths at every sample, chirps in blocks of at most
    _SAMPLE_BLOCK (channel x sample x path) elements, the first block one chirp (it
    tells how many paths there are). With the bound set to one chirp's worth, every
    call covers one chirp, and the cube is the one computed in a single block."""
    from fmcw_sim._src import fidelity

    radar = fs.load_preset("tef810x-paper", chirps_per_frame=6)
    scene = point_scene("tef810x-paper", [on_boresight(radar, 3.0, 1.0), on_boresight(radar, 5.0, -1.0),
                                          on_boresight(radar, 7.0, 0.5)], chirps_per_frame=6)
    whole, _ = fidelity.frame_cube(scene, 0, "sample", AnalyticBackend())
    n_ch, n_s, n_paths = radar.n_channels, radar.samples_per_chirp, 3
    sizes = []

    class Recording(AnalyticBackend):
        def paths(self, scene, t0_s, dt_s=None, **kw):
            sizes.append(n_ch * np.asarray(dt_s).shape[-1] * n_paths)  # elements of this block
            return super().paths(scene, t0_s, dt_s, **kw)

    monkeypatch.setattr(fidelity, "_SAMPLE_BLOCK", n_ch * n_s * n_paths)
    blocked, _ = fidelity.frame_cube(scene, 0, "sample", Recording())
    assert sizes == [n_ch * n_s * n_paths] * radar.chirps_per_frame
    np.testing.assert_array_equal(blocked, whole)


def test_backend_auto_takes_the_ray_tracer_where_the_image_method_cannot_serve(monkeypatch):
    """``backend: auto`` resolves to the analytic backend in free space (an empty
    environment is free space) and for an environment of planes, boxes and cylinders when
    the image method's measured error meets the scene's tolerance; to the ray tracer for a
    tighter tolerance (or meshes); a backend set in the scene is kept, and the reasons say
    which rule chose.
    The ray tracer is built on the scene's ``raytrace.device``; its import is replaced
    here by a recorder, so that the test needs no Sionna."""
    from fmcw_sim._src import resolution
    from fmcw_sim._src.raytrace import backend as rt

    base = {"radar": {"preset": "tef810x-paper"}, "frames": 1}
    ground = {"ground": {"material": "concrete"}}
    free = fs.scene_from_dict(base)
    env = fs.scene_from_dict({**base, "environment": ground, "raytrace": {"device": "cpu"}, "tolerance_db": 0.1})
    empty = fs.scene_from_dict({**base, "environment": {}})
    assert resolution.resolve_backend(free) == ("analytic", "auto: free space")
    assert resolution.resolve_backend(empty) == ("analytic", "auto: free space")
    tight = resolution.resolve_backend(env)
    assert tight[0] == "raytrace" and "below the image method's measured" in tight[1]
    loose = resolution.resolve_backend(env.with_overrides(tolerance_db=resolution.IMAGE_METHOD_ERROR_DB))
    assert loose[0] == "analytic" and "the image method renders this environment" in loose[1]
    set_ = fs.scene_from_dict({**base, "backend": "raytrace"})
    assert resolution.resolve_backend(set_) == ("raytrace", "set in the scene")
    res = fs.resolve(env.with_overrides(fidelity="auto"))
    assert res.backend == "raytrace" and res.backend_reason == tight[1]
    assert res.retrace_every_chirps >= 1
    devices = []
    monkeypatch.setattr(rt, "import_sionna", devices.append)
    assert isinstance(resolution.backend_for(env), rt.RaytraceBackend) and devices == ["cpu"]
    assert isinstance(resolution.backend_for(free), AnalyticBackend)


def test_auto_with_phase_noise_skips_rd_direct_and_says_why():
    """rd-direct writes spectra without IF samples, so a scene with phase noise cannot
    take it: ``fidelity: auto`` picks among the other levels and its reason says so,
    after the pick's own reason."""
    from fmcw_sim._src.prediction import predict_errors

    radar = fs.load_preset("tef810x-paper")
    scene = point_scene("tef810x-paper", [on_boresight(radar, 5.0, 0.0)]).with_overrides(
        fidelity="auto", tolerance_db=3.0, impairments={"phase_noise": {"dbc_hz_at_100khz": -90.0}})
    res = fs.resolve(scene)
    level, why = predict_errors(scene).pick(3.0, levels=LEVELS[1:])
    assert res.level == level != "rd-direct"
    assert res.level_reason == why + " (rd-direct skipped: phase noise acts on IF samples)"


def test_a_scene_without_targets_has_no_paths():
    """An empty scene (the noise step's empty maps are rendered from one) gives zero
    paths, not a placeholder: shapes (n_channels, n_chirps, 0), no owners, and the
    same empty set for any number of chirp instants asked for."""
    scene = fs.scene_from_dict({"radar": {"preset": "tef810x-paper", "chirps_per_frame": 16}, "frames": 1})
    radar = scene.radar
    for dt in (None, np.zeros((radar.n_tx, 3))):
        ps = AnalyticBackend().paths(scene, 0.0, dt)
        n_t = radar.chirps_per_frame if dt is None else 3
        for a in (ps.paths.amplitude, ps.paths.delay_s, ps.paths.doppler_hz):
            assert a.shape == (radar.n_channels, n_t, 0)
        assert ps.owners == []


@pytest.mark.parametrize("level", LEVELS)
def test_every_level_puts_a_point_target_at_its_closed_form_bins(preset, level):
    radar = fs.load_preset(preset)
    r = (round(0.37 * radar.range_bins) + 0.3) * radar.range_resolution_m
    v = (round(-0.2 * radar.n_doppler) + 0.4) * radar.velocity_resolution_mps
    scene = point_scene(preset, [on_boresight(radar, r, v)])
    got_d, got_r = peak(fs.render_frame(scene, 0, level=level).rd_clean_db)
    exp_d, exp_r = expected_bins(radar, r, v)
    assert got_r == pytest.approx(exp_r, abs=0.1) and got_d == pytest.approx(exp_d, abs=0.1)


@pytest.mark.parametrize("level", LEVELS)
def test_every_level_aliases_past_vmax(level):
    radar = fs.load_preset("tef810x-paper")
    v = 1.2 * radar.max_velocity_mps
    scene = point_scene("tef810x-paper", [on_boresight(radar, 5.0, v)])
    got_d, _ = peak(fs.render_frame(scene, 0, level=level).rd_clean_db)
    assert got_d == pytest.approx(expected_bins(radar, 5.0, v)[0] - radar.n_doppler, abs=0.1)


@pytest.mark.parametrize("level", LEVELS)
def test_every_level_has_the_closed_form_noise_floor_and_snr(preset, level):
    """Noise: k T0 F B_n per sample, through the windows' ENBW (Harris 1978); rd-direct
    draws it in the RD domain, with the window's correlation between neighbouring bins.
    SNR: a bin-centred point target's peak reads the radar equation's received power
    (Skolnik, Radar Handbook, eq. 1.1), and its ratio to the measured floor is the
    closed-form SNR P_r / (k T0 F f_s) * N_samples N_chirps / (ENBW_range ENBW_doppler)
    of test_closed_forms.test_snr_matches_radar_equation, to the floor's 0.15 dB and the
    peak's 0.05 dB."""
    radar = fs.load_preset(preset)
    scene = point_scene(preset, [], thermal=True, frames=3)
    m, n = radar.samples_per_chirp, radar.chirps_per_frame
    expect = radar.noise_power_w * noise_gain(radar.window, m) * noise_gain(radar.window, n) / (m * n)
    if radar.sampling == "real":
        expect *= 2
    maps = [10 ** ((fs.render_frame(scene, f, level=level).rd_db.astype(float) - 30) / 10) for f in range(3)]
    assert 10 * np.log10(np.mean(maps)) == pytest.approx(10 * np.log10(expect), abs=0.15)
    # SNR: a target on bin (k_r = 40, k_d = 3), its IF frequency (beat + Doppler term) on the bin
    k_r, v = 40, 3 * radar.velocity_resolution_mps
    f0 = radar.carrier_frequency_hz - radar.bandwidth_hz / 2
    r = (k_r * radar.sample_rate_hz / m - 2 * v * f0 / constants.c) * constants.c / (2 * radar.slope_hz_per_s)
    rcs_dbsm = -10.0
    p_r = (radar.tx_power_w * radar.antenna_gain_linear**2 * radar.wavelength_m**2 * 10 ** (rcs_dbsm / 10)
           / ((4 * np.pi) ** 3 * r**4))
    target = point_scene(preset, [on_boresight(radar, r, v, rcs_dbsm=rcs_dbsm)])
    signal_dbw = fs.render_frame(target, 0, level=level).rd_clean_db.max() - 30
    assert signal_dbw == pytest.approx(10 * np.log10(p_r), abs=0.05)
    k_t0_f = constants.k * 290.0 * 10 ** (radar.noise_figure_db / 10)
    snr_closed_form = p_r / (k_t0_f * radar.sample_rate_hz) * m * n / (noise_gain(radar.window, m)
                                                                       * noise_gain(radar.window, n))
    assert signal_dbw - 10 * np.log10(np.mean(maps)) == pytest.approx(10 * np.log10(snr_closed_form), abs=0.2)
    # neighbouring Doppler bins of windowed noise are correlated; the power (|X|^2)
    # correlation is |rho|^2 with rho = -2/3 for Hann (sum c_k c_{k+1} / sum c_k^2)
    x = np.concatenate([mp[:, 5:-5] for mp in maps], axis=1)
    rho = np.corrcoef(x[:-1].ravel(), x[1:].ravel())[0, 1]
    assert rho == pytest.approx((2 / 3) ** 2 if radar.window == "hann" else 0.0, abs=0.05)


@pytest.mark.parametrize("level", LEVELS[:-1])
def test_levels_agree_exactly_for_static_targets(preset, level):
    """Nothing moves, so nothing is approximated: every level equals ``sample``."""
    radar = fs.load_preset(preset)
    scene = point_scene(preset, [on_boresight(radar, r, 0.0, rcs_dbsm=-3.0 * i) for i, r in
                                 enumerate((1.3, 2.05, 3.7))])
    assert errors(scene, level)["max_db"] < 1e-3


def pedestrian_scene(**kw):
    return fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": 20, "seed": 1, "fidelity": "auto",
                               "targets": [{"type": "pedestrian", "position_m": [9.0, 0.4, 0.0], "heading_deg": 180.0,
                                            "speed_mps": 1.4, "height_m": 1.75}], "noise": {"thermal": True}, **kw})


def test_frame_and_rd_direct_on_the_pedestrian_are_within_half_a_db():
    """The issue's bar: a cheap level within 0.5 dB on the pedestrian (its speed is
    measured by benchmarks/fidelity_tradeoff.py: 100-200x faster than sample)."""
    scene = pedestrian_scene()
    for f in (0, 7):
        assert errors(scene, "frame", f)["mean_db"] <= 0.5
        assert errors(scene, "rd-direct", f)["mean_db"] <= 0.5
        assert errors(scene, "chirp", f)["mean_db"] <= 0.05


AUTO_SCENES = {
    "static points": point_scene("tef810x-paper", [{"position_m": [4.0, 0.0, 1.0]}, {"position_m": [7.2, 1.0, 1.0]}]),
    "moving points": point_scene("tef810x-paper", [
        {"position_m": [3.0, 0.0, 1.0], "velocity_mps": [-1.5, 0.0, 0.0]},
        {"position_m": [8.0, 0.5, 1.0], "velocity_mps": [2.5, 0.0, 0.0]}]),
    "fast point": point_scene("tef810x-paper", [{"position_m": [3.0, 0.0, 1.0], "velocity_mps": [6.0, 0.0, 0.0]}]),
    "accelerating point": point_scene("tef810x-paper", [
        {"position_m": [5.0, 0.0, 1.0], "velocity_mps": [0.5, 0.0, 0.0], "acceleration_mps2": [30.0, 0.0, 0.0]}]),
    "pedestrian": pedestrian_scene(),
}


def check_auto(scene, tolerance_db=0.5, margin_db=0.125, frames=(0,)):
    """auto's level meets the tolerance (measured); no cheaper level meets it with more
    than ``margin_db`` to spare (a quarter of the tolerance)."""
    scene = scene.with_overrides(fidelity="auto", tolerance_db=tolerance_db)
    res = fs.resolve(scene)
    level, why = res.level, res.level_reason
    refs = {f: clean_map_db(scene, f, "sample", AnalyticBackend()) for f in frames}
    measured = {lv: max(errors(scene, lv, f, ref=refs[f])["mean_db"] for f in frames) for lv in LEVELS}
    assert measured[level] <= tolerance_db, (level, measured, why)
    for cheaper in LEVELS[:LEVELS.index(level)]:
        assert measured[cheaper] > tolerance_db - margin_db, (cheaper, measured, why)
    return level


@pytest.mark.parametrize("name", list(AUTO_SCENES))
def test_auto_picks_the_cheapest_level_that_meets_the_tolerance(name):
    check_auto(AUTO_SCENES[name])


def test_auto_follows_the_tolerance():
    scene = AUTO_SCENES["fast point"]
    assert check_auto(scene, tolerance_db=2.0) in ("rd-direct", "frame")
    assert check_auto(scene, tolerance_db=0.2, margin_db=0.05) == "chirp"


@pytest.mark.slow
def test_auto_on_every_benchmark_scene():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import fidelity_tradeoff

    for name, scene in fidelity_tradeoff.scenes().items():
        check_auto(scene, frames=fidelity_tradeoff.error_frames(scene, 5))


def _python_files_called(fn) -> set[str]:
    """The fmcw_sim source files (relative to fmcw_sim/_src) of every Python function that
    ``fn()`` calls, traced with sys.setprofile."""
    seen: set[str] = set()

    def profile(frame, event, arg):
        if event == "call":
            seen.add(frame.f_code.co_filename)

    sys.setprofile(profile)
    try:
        fn()
    finally:
        sys.setprofile(None)
    src = Path(fs.__file__).resolve().parent / "_src"
    return {Path(f).resolve().relative_to(src).as_posix() for f in seen if Path(f).resolve().is_relative_to(src)}


#: where the signal synthesis and its processing live: a prediction must enter none of them
_SYNTHESIS_FILES = {"core/synthesis.py", "core/rd_direct.py", "core/processing.py", "core/impairments.py",
                    "core/stft.py", "noise.py"}


def test_prediction_uses_kinematics_only_and_names_its_reasons(capsys):
    """``predict_errors`` evaluates the scene's motion and never a synthesis: it calls no
    function of the synthesis, RD-direct, processing, impairment or noise modules (rendering
    the same scene calls them: the trace's positive control); it is the same whatever the
    non-kinematic settings (seed, thermal noise) and grows with the speed."""
    scene = pedestrian_scene()
    pred = predict_errors(scene)
    assert pred.errors_db["sample"] == 0.0
    assert pred.errors_db["rd-direct"] >= pred.errors_db["frame"] >= 0.0
    assert not _python_files_called(lambda: predict_errors(scene)) & _SYNTHESIS_FILES
    for level in LEVELS:  # the trace sees a synthesis where there is one
        called = _python_files_called(lambda level=level: fs.render_frame(scene, 0, level=level))
        assert {"core/processing.py"} <= called and called & {"core/synthesis.py", "core/rd_direct.py"}, level
    other = predict_errors(pedestrian_scene(seed=7, noise={"thermal": False}))
    assert other.errors_db == pred.errors_db and other.migration_bins == pred.migration_bins
    faster = predict_errors(pedestrian_scene(targets=[{"type": "pedestrian", "position_m": [9.0, 0.4, 0.0],
                                                       "heading_deg": 180.0, "speed_mps": 2.5, "height_m": 1.75}]))
    assert faster.migration_bins > pred.migration_bins and faster.errors_db["frame"] > pred.errors_db["frame"]
    from fmcw_sim.cli import main

    path = Path(__file__).resolve().parents[1] / "scenes" / "pedestrian_towards.yaml"
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "fidelity: chirp -> chirp" in out and "predicted error" in out


@pytest.mark.parametrize("level", ["rd-direct", "frame", "chirp"])
def test_float32_matches_float64(level):
    scene = pedestrian_scene()
    b = AnalyticBackend()
    ref = clean_map_db(scene, 3, level, b)
    f32 = clean_map_db(scene.with_overrides(precision="float32"), 3, level, b)
    e = map_errors(ref, f32, frame_labels(scene, frame=3)[1], region_db=REGION_DB, dynamic_range_db=60.0)
    assert e["max_db"] < 0.01


def test_rd_direct_has_no_adc_cube(tmp_path):
    scene = AUTO_SCENES["static points"].with_overrides(fidelity="rd-direct")
    with pytest.raises(fs.ConfigError, match="fidelity"):
        fs.render_frame(scene, 0, with_adc=True)


@pytest.mark.parametrize("name, picked", [("pedestrian", "rd-direct"), ("accelerating point", "frame"),
                                          ("fast point", "chirp")])
def test_render_records_the_level_auto_picked(tmp_path, name, picked):
    """The file records ``auto`` as asked and the level the prediction picked, with its
    reason: three scenes on which auto picks three different levels."""
    scene = AUTO_SCENES[name].with_overrides(fidelity="auto", frames=2)
    level, why = predict_errors(scene).pick(scene.tolerance_db)
    assert level == picked
    ds = fs.read_dataset(fs.render_to_file(scene, tmp_path / "a.h5"))
    assert ds.attrs.fidelity_requested == "auto" and ds.attrs.fidelity == picked
    assert f"level {picked}: {why}" in ds.attrs.fidelity_reason and why.startswith("predicted error")


class _Hiding:
    """The analytic backend, except that it reports target ``hidden`` as reached by no path
    (as the ray tracer does for a target behind a wall)."""

    name = "analytic"

    def __init__(self, hidden: int):
        self.inner, self.hidden = AnalyticBackend(), hidden

    def paths(self, scene, t0_s, dt_s=None, **kw):
        ps = self.inner.paths(scene, t0_s, dt_s, **kw)
        seen = frozenset(i for i in range(len(scene.targets)) if i != self.hidden)
        return fs.PathSet(ps.paths, ps.owners, seen, ps.states)

    def static_cube(self, scene):
        return self.inner.static_cube(scene)


@pytest.mark.parametrize("level, noise", [(lv, n) for lv in LEVELS for n in ("none", "thermal", "impairments")])
def test_a_target_no_path_reaches_keeps_its_truth_row_but_gets_no_box(level, noise):
    """The backend's visible set reaches the labels at every level, whatever the noise
    (none, thermal, or front-end impairments, each a branch of its own): a shadowed
    target has its truth (range, velocity) but no box, and the visible one keeps its box."""
    radar = fs.load_preset("tef810x-paper")
    scene = point_scene("tef810x-paper", [on_boresight(radar, 4.0, 1.0), on_boresight(radar, 7.0, -2.0)],
                        thermal=noise != "none")
    if noise == "impairments":
        scene = scene.with_overrides(impairments={"dc_offset_dbm": -60.0})
    frame = fs.render_frame(scene, 0, backend=_Hiding(hidden=1), level=level)
    assert sorted(frame.targets[:, 2].astype(int)) == [0, 1]
    assert set(frame.boxes[:, 2].tolist()) == {0}


@pytest.mark.parametrize("impaired", [False, True])
@pytest.mark.parametrize("level", ["frame", "chirp", "sample"])
def test_the_stored_if_cube_is_the_one_the_noisy_map_was_made_from(level, impaired):
    """with_adc: the IF cube returned is the noisy (and, with front-end impairments, the
    impaired) cube; its RD spectrum through the processing chain is the noisy map, to the
    cube's complex64 rounding (1e-3 dB wherever the map is within 60 dB of its peak)."""
    from fmcw_sim._src.core.processing import power_db, range_doppler_spectrum

    radar = fs.load_preset("tef810x-paper")
    d = {"radar": {"preset": "tef810x-paper"}, "frames": 1, "fidelity": level, "noise": {"thermal": True},
         "targets": [{"type": "point", **on_boresight(radar, 5.0, 1.5)}]}
    if impaired:
        d["impairments"] = {"dc_offset_dbm": -60.0, "adc": {"bits": 10, "full_scale_dbm": -20.0}}
    frame = fs.render_frame(fs.scene_from_dict(d), 0, with_adc=True)
    cube = frame.adc.real.astype(np.float64) if radar.sampling == "real" else frame.adc.astype(np.complex128)
    rd = power_db(range_doppler_spectrum(cube, window_name=radar.window, sampling=radar.sampling,
                                         range_bins=radar.range_bins))
    strong = frame.rd_db > frame.rd_db.max() - 60.0
    np.testing.assert_allclose(rd[strong], frame.rd_db[strong], atol=1e-3)


def test_every_resolution_says_why():
    """Backend, level and (ray tracing) re-trace interval each come with a reason: what the
    scene set, or what the prediction chose; why joins the three."""
    root = Path(__file__).resolve().parents[1]
    corridor = fs.load_scene(root / "scenes" / "corridor_pedestrian.yaml").with_overrides(frames=1)
    free = point_scene("tef810x-paper", [on_boresight(fs.load_preset("tef810x-paper"), 5.0)])
    for scene, ray in [(free.with_overrides(fidelity="chirp"), False), (free.with_overrides(fidelity="auto"), False),
                       (corridor, True), (corridor.with_overrides(fidelity="chirp"), True)]:
        r = fs.resolve(scene)
        reasons = [r.backend_reason, r.level_reason] + ([r.retrace_reason] if ray else [])
        assert all(isinstance(x, str) and x for x in reasons), r
        assert (r.retrace_every_chirps is not None) == ray
        assert all(x in r.why for x in reasons)
        if scene.fidelity != "auto":
            assert r.level_reason == "set in the scene"
        if ray:  # the interval takes what the level leaves of the tolerance
            assert f"predicted for {r.level}" in r.retrace_reason


class _HidingLater(_Hiding):
    """Target ``hidden`` is reached by no path at instants past the middle of the frame."""

    def paths(self, scene, t0_s, dt_s=None, **kw):
        ps = self.inner.paths(scene, t0_s, dt_s, **kw)
        late = dt_s is not None and float(np.min(dt_s)) > 0.5 * scene.radar.active_frame_duration_s
        self.hid = getattr(self, "hid", False) or late
        seen = frozenset(i for i in range(len(scene.targets)) if not (late and i == self.hidden))
        return fs.PathSet(ps.paths, ps.owners, seen, ps.states)


def test_a_target_seen_during_part_of_the_frame_is_labelled(monkeypatch):
    """The visible set of a frame is every target some path reaches at some instant (the
    union over the sample level's blocks of chirps, here one chirp each): one shadowed
    for the second half of the frame keeps its box."""
    from fmcw_sim._src import fidelity

    monkeypatch.setattr(fidelity, "_SAMPLE_BLOCK", 1)  # a memory knob: the labels must not depend on it
    radar = fs.load_preset("tef810x-paper")
    scene = point_scene("tef810x-paper", [on_boresight(radar, 4.0, 1.0), on_boresight(radar, 7.0, -2.0)])
    backend = _HidingLater(hidden=1)
    frame = fs.render_frame(scene, 0, backend=backend, level="sample")
    assert backend.hid  # the second half was asked in blocks of its own
    assert set(frame.boxes[:, 2].tolist()) == {0, 1}


def test_a_cube_level_is_asked_of_frame_cube():
    from fmcw_sim._src.fidelity import frame_cube

    scene = point_scene("tef810x-paper", [on_boresight(fs.load_preset("tef810x-paper"), 4.0)])
    with pytest.raises(ValueError, match="not a cube level"):
        frame_cube(scene, 0, "rd-direct", AnalyticBackend())


def test_a_complex_receivers_phase_noise_reaches_the_cube_whole():
    """Complex sampling (openradar-xwr): the IF cube with phase noise is the clean cube plus
    the complex phase-noise term of every path (its imaginary part too), from the
    frame's own phase-noise stream."""
    from fmcw_sim._src.fidelity import phase_noise_delta
    from fmcw_sim._src.timing import phase_noise_rng

    radar = fs.load_preset("openradar-xwr")
    pn = {"dbc_hz_at_100khz": -70.0, "slope_db_per_decade": -20.0, "floor_dbc_hz": -130.0}
    d = {"radar": {"preset": "openradar-xwr", "chirps_per_frame": 16}, "frames": 1, "fidelity": "chirp",
         "noise": {"thermal": False}, "targets": [{"type": "point", **on_boresight(radar, 3.0, 1.0)}]}
    clean = fs.render_frame(fs.scene_from_dict(d), 0, with_adc=True).adc.astype(np.complex128)
    scene = fs.scene_from_dict({**d, "impairments": {"phase_noise": pn}})
    noisy = fs.render_frame(scene, 0, with_adc=True).adc.astype(np.complex128)
    b = AnalyticBackend()
    want = phase_noise_delta(scene, b.paths(scene, 0.0).paths, phase_noise_rng(scene.seed, 0, 0))
    assert np.abs(want.imag).max() > 0
    np.testing.assert_allclose(noisy - clean, want, rtol=0, atol=1e-6 * np.abs(clean).max())


class _WithReflector:
    """The analytic backend plus a static return (a fixed reflector, as an environment's
    wall): in ``paths`` when asked with include_static, and as ``static_cube``."""

    name = "analytic"

    def __init__(self, reflector_scene):
        self.inner, self.reflector = AnalyticBackend(), reflector_scene

    def paths(self, scene, t0_s, dt_s=None, *, include_static=True, **kw):
        ps = self.inner.paths(scene, t0_s, dt_s, **kw)
        if not include_static:
            return ps
        extra = self.inner.paths(self.reflector, t0_s, dt_s, **kw).paths
        n_ch, n_t = ps.paths.amplitude.shape[:2]
        return fs.PathSet(fs.Paths.concatenate([ps.paths, extra], n_ch, n_t), ps.owners, ps.visible, ps.states)

    def static_cube(self, scene):
        from fmcw_sim._src.fidelity import frame_cube

        return frame_cube(self.reflector, 0, "chirp", self.inner)[0][:, :1, :]  # the same at every chirp


@pytest.mark.parametrize("level", ["frame", "chirp", "sample"])
def test_static_returns_are_added_once(level):
    """Every cube level adds the backend's static paths once, through static_cube: a
    moving target with a fixed reflector renders as the same two as targets of the
    analytic backend (to float rounding)."""
    from fmcw_sim._src.fidelity import frame_cube

    radar = fs.load_preset("tef810x-paper")
    mover, still = on_boresight(radar, 4.0, 1.5), on_boresight(radar, 9.0, 0.0)
    both = point_scene("tef810x-paper", [mover, still])
    got = frame_cube(point_scene("tef810x-paper", [mover]), 0, level,
                     _WithReflector(point_scene("tef810x-paper", [still])))[0]
    want = frame_cube(both, 0, level, AnalyticBackend())[0]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_error_region_leaves_out_targets_below_the_dynamic_range():
    """map_errors scores the targets a map shows: a box whose peak is more than the
    dynamic range under the map's peak (a target behind the antenna lobe, 170 dB
    down two-way) holds other targets' skirts and rounding, and is not scored; within
    the range it is, bins within region_db of its own peak."""
    ref = np.full((16, 16), -150.0)
    ref[4, 4], ref[4, 5] = -60.0, -75.0  # target 0: peak and a bin 15 dB down
    ref[10, 10] = -200.0  # target 1: nothing over the -150 dB background, 90 dB under the map's peak
    boxes = np.array([[0, 0, 0, 1, 3, 5, 3, 6], [0, 0, 1, 1, 9, 11, 9, 11]], np.int32)
    test = ref.copy()
    test[4, 5] += 1.0  # 1 dB off on target 0's second bin
    test[10, 11] += 30.0  # far off inside target 1's box
    e = map_errors(ref, test, boxes, region_db=20.0, dynamic_range_db=60.0)
    assert e["max_db"] == pytest.approx(1.0) and e["mean_db"] == pytest.approx(0.5)
    assert e["peak_bins"] == 0.0
    wide = map_errors(ref, test, boxes, region_db=20.0, dynamic_range_db=150.0)  # now target 1 counts
    assert wide["max_db"] == pytest.approx(30.0)
