"""neural_gen's ``sequence`` architecture (one generator of the five frames from every
frame's box map), the peak term, and what sampling and the cross-check give it. Tiny
32 x 32 maps, a few iterations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import require_module

torch = require_module("torch", "a dependency of neural_gen")

import fmcw_sim as fs  # noqa: E402
from fmcw_sim.boxes import Box  # noqa: E402
from fmcw_sim.dataset import open_dataset  # noqa: E402
from neural_gen import cli  # noqa: E402
from neural_gen import evaluate as ev  # noqa: E402
from neural_gen.checkpoint import CheckpointError, load_config  # noqa: E402
from neural_gen.conditioning import box_directions, box_map, mirror_doppler  # noqa: E402
from neural_gen.data import MapSource, SequencePairs  # noqa: E402
from neural_gen.sample import clean_frames, load_system, moved_boxes, sample  # noqa: E402
from neural_gen.train import Trainer, TrainSettings, build_networks  # noqa: E402

TINY_RADAR = {"preset": "tef810x-paper", "position_m": [0, 0, 1], "samples_per_chirp": 64,
              "sample_rate_hz": 640000.0, "chirps_per_frame": 32, "range_bins": 32}
SMALL = dict(recipe="paired", architecture="sequence", width=0.25, batch=4, checkpoint_every=1000,
             preview_every=1000, seed=3, combine=0.5)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = {"radar": TINY_RADAR, "frames": 6, "n_sequences": 6, "seed": 5, "objects": {"min": 1, "max": 2},
           "class_mix": {"pedestrian": 0.5, "cyclist": 0.5}, "start_range_m": {"uniform": [1.5, 2.8]},
           "azimuth_deg": {"uniform": [-10.0, 10.0]}, "heading": {"towards": 0.5, "spread_deg": 10.0},
           "fidelity": "rd-direct", "noise": {"thermal": True}}
    return fs.render_dataset_to_file(fs.dataset_config_from_dict(cfg), tmp_path_factory.mktemp("seq") / "tiny.h5")


@pytest.fixture(scope="module")
def checkpoint(tiny, tmp_path_factory):
    run = tmp_path_factory.mktemp("seqck") / "run"
    Trainer([tiny], run, TrainSettings(iterations=2, peak_weight=1.0, **SMALL), log=lambda *_: None).run()
    return run / "checkpoint"


def test_the_sequence_networks_take_every_frames_box_map_and_make_every_frame():
    """5 frames, class conditioning (2 channels): the generator takes 5 x 2 box-map channels
    and makes 5 frames; the discriminator judges 5 frames with their 10 box-map channels
    (paired) or the 5 frames alone (paper recipe); there is no predictor."""
    s = TrainSettings(recipe="paired", architecture="sequence", width=0.25, frames_out=5)
    g, d, p = build_networks(s, 32)
    assert p is None and g.in_channels == 10 and g.out_channels == 5 and d.in_channels == 15
    with torch.no_grad():
        out = g(torch.zeros(3, 10, 32, 32))
    assert out.shape == (3, 5, 32, 32) and float(out.abs().max()) <= 1.0
    with torch.no_grad():
        assert d(torch.zeros(3, 15, 32, 32)).shape == (3, 1)
    _, d_paper, _ = build_networks(TrainSettings(recipe="paper", architecture="sequence", width=0.25), 32)
    assert d_paper.in_channels == 5
    g_paper, _, p_paper = build_networks(TrainSettings(recipe="paired", width=0.25), 32)
    assert g_paper.in_channels == 2 and g_paper.out_channels == 1 and p_paper.frames_out == 5


def test_sequence_pairs_stack_each_frames_box_map_with_its_frame(tiny):
    """Item i: block f of the box-map channels is frame f's box map (its own boxes, each with
    its object's direction), target f is frame f's clean map; a mirror flips every frame."""
    src = MapSource([tiny])
    pairs = SequencePairs(src, frames=5, conditioning="class")
    assert len(pairs) == 6 * 2  # 6-frame sequences: two windows of 5 each
    cond, target = pairs.item(1, np.random.default_rng(0))
    k, s, f0 = pairs.windows[1]
    assert cond.shape == (10, 32, 32) and target.shape == (5, 32, 32)
    for f in range(5):
        b = src.boxes(k, s, f0 + f)
        want = box_map(b, (32, 32), "class", directions=src.directions(k, s, f0 + f, b), classes=src.classes)
        assert np.array_equal(cond[2 * f:2 * f + 2], want)
        assert np.allclose(target[f], 2 * src.dynamic_range.to_unit(src.clean_db(k, s, f0 + f)) - 1)
    mirrored = SequencePairs(src, frames=5, conditioning="class", mirror=True)
    for seed in range(20):  # find a draw that mirrors
        c2, t2 = mirrored.item(1, np.random.default_rng(seed))
        if not np.array_equal(t2, target):
            break
    assert np.allclose(t2, mirror_doppler(target, axis=-2))
    assert np.array_equal(np.abs(c2).sum(0) > 0, mirror_doppler(np.abs(cond).sum(0) > 0, axis=0))


def test_sampling_conditions_each_frame_on_its_own_moved_boxes(checkpoint, monkeypatch):
    """clean_frames for the sequence architecture: the generator's input block f is the box
    map of frame t's boxes moved f frames by their Doppler velocity (what `sample` labels)."""
    system = load_system(checkpoint, "cpu")
    radar = fs.radar_from_dict(system.config["radar"])
    seen = []
    forward = system.generator.forward
    monkeypatch.setattr(system.generator, "forward", lambda x: seen.append(x.clone()) or forward(x))
    n_d = system.map_shape[0]
    boxes = np.array([[0, 0, 0, 1, n_d - 6, n_d - 2, 10, 13]], np.int32)  # receding fast: it moves
    out = clean_frames(system, [boxes], [np.array([1.0], np.float32)])
    assert out.shape == (1, 5, 32, 32)
    (x,) = seen
    starts = []
    for f in range(5):
        b, _, kept = moved_boxes(boxes, f, radar, 32)
        assert list(kept) == [0]
        starts.append(int(b[0, Box.RANGE_LO]))
        want = box_map(b, (32, 32), system.config["conditioning"], directions=np.array([1.0]), classes=system.classes)
        assert np.array_equal(x[0, 2 * f:2 * f + 2].numpy(), want)
    assert starts[-1] > starts[0]  # the boxes did move


def test_a_resumed_sequence_run_takes_the_same_next_steps(tiny, tmp_path):
    """Exact resume for the sequence architecture (with the peak term): 4 iterations straight
    against 2, a checkpoint, 2 more: the same weights and losses to the last bit."""
    s = {**SMALL, "checkpoint_every": 2, "peak_weight": 1.0}
    a = Trainer([tiny], tmp_path / "a", TrainSettings(iterations=4, **s), log=lambda *_: None)
    a.run()
    Trainer([tiny], tmp_path / "b", TrainSettings(iterations=2, **s), log=lambda *_: None).run()
    b = Trainer([tiny], tmp_path / "b", TrainSettings(iterations=4, **s), resume=True, log=lambda *_: None)
    b.run()
    assert set(a.networks) == set(b.networks) == {"generator", "discriminator"}
    for name in a.networks:
        sa, sb = a.networks[name].state_dict(), b.networks[name].state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), name
    assert np.array_equal(np.array(a.losses), np.array(b.losses), equal_nan=True)
    assert all(np.isnan(row[3]) for row in a.losses)  # no predictor loss


def test_the_architecture_is_stored_and_checked_on_resume_and_init(checkpoint, tiny, tmp_path, capsys):
    cfg = load_config(checkpoint)
    assert cfg["architecture"] == "sequence" and not (checkpoint / "predictor.safetensors").exists()
    with pytest.raises(CheckpointError, match="init: the checkpoint's networks are the 'sequence' architecture, "
                                              "not 'paper'"):
        Trainer([tiny], tmp_path / "i", TrainSettings(**{**SMALL, "architecture": "paper"}, iterations=1),
                init=checkpoint, log=lambda *_: None)
    with pytest.raises(ValueError, match="architecture must be one of paper, frames, sequence"):
        TrainSettings(architecture="video")
    with pytest.raises(ValueError, match="no predictor to train"):
        TrainSettings(architecture="sequence", train="predictor")
    with pytest.raises(ValueError, match="peak_weight must be a finite number >= 0"):
        TrainSettings(peak_weight=-1.0)
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "c"), "--architecture", "sequence",
                     "--peak-weight", "-2", "--iterations", "1"]) == 2
    assert "--peak-weight must be a finite number >= 0" in capsys.readouterr().err


def test_the_peak_term_asks_for_the_level_not_the_bin():
    """The peak term is the L1 of 4 x 4 max-pooled maps: an object drawn one bin off is no
    cost to it (the plain L1 pays for it twice), a fainter one is."""
    real = -torch.ones(1, 1, 8, 8)
    real[0, 0, 1, 1] = 1.0
    shifted = -torch.ones(1, 1, 8, 8)
    shifted[0, 0, 2, 2] = 1.0
    faint = real.clone()
    faint[0, 0, 1, 1] = 0.0

    def pooled(x):
        return torch.nn.functional.max_pool2d(x, 4)

    assert torch.equal(pooled(shifted), pooled(real)) and not torch.equal(shifted, real)
    assert float(torch.abs(pooled(faint) - pooled(real)).sum()) == 1.0


def test_the_peak_term_enters_the_generators_loss(tiny, tmp_path):
    """Same data and seed, peak weight 0 and 1: the first iteration's discriminator loss is
    the same, the generator's L1 terms larger by the pooled term."""
    runs = [Trainer([tiny], tmp_path / f"p{w}", TrainSettings(iterations=1, peak_weight=w, **SMALL),
                    log=lambda *_: None) for w in (0.0, 1.0)]
    (d0, _, l0, _), (d1, _, l1, _) = (r.step() for r in runs)
    assert d0 == d1 and l1 > l0


def test_the_level_term_is_blind_to_where_in_the_box_a_level_is_drawn():
    """The level term compares the sorted levels inside each class's dilated boxes (a 1-D
    Wasserstein distance): an object drawn elsewhere in its box costs nothing, one drawn
    fainter costs its level difference over the box's bins, one drawn outside the dilated
    box (or in the other class's channel) is missed inside it; a known answer."""
    from neural_gen.train import LEVEL_DILATE, level_distance

    cond = torch.zeros(1, 2, 16, 16)
    cond[0, 1, 4:8, 4:8] = 1.0  # one cyclist box (channel 1), rows/cols 4..7
    real = -torch.ones(1, 1, 16, 16)
    real[0, 0, 5, 5] = 1.0
    moved = -torch.ones(1, 1, 16, 16)
    moved[0, 0, 7, 4] = 1.0
    assert float(level_distance(moved, real, cond, "class")) == 0.0
    assert float(torch.abs(moved - real).sum()) == 4.0  # the L1 pays twice for the bin
    faint = real.clone()
    faint[0, 0, 5, 5] = 0.0
    n_bins = (4 + 2 * LEVEL_DILATE) ** 2  # the 4 x 4 box grown by 2 bins each side
    assert math.isclose(float(level_distance(faint, real, cond, "class")), 1.0 / n_bins, rel_tol=1e-6)
    # weighted like the L1: the rank that holds the object weighs 1 + fg
    fg = 20.0
    assert math.isclose(float(level_distance(faint, real, cond, "class", fg)), (1 + fg) / (n_bins + fg),
                        rel_tol=1e-6)
    outside = -torch.ones(1, 1, 16, 16)
    outside[0, 0, 14, 14] = 1.0
    assert math.isclose(float(level_distance(outside, real, cond, "class")), 2.0 / n_bins, rel_tol=1e-6)
    # the paper's one-channel box map: boxes are its 0s on a white 1
    paper = torch.ones(1, 1, 16, 16)
    paper[0, 0, 4:8, 4:8] = 0.0
    assert float(level_distance(moved, real, paper, "paper")) == 0.0
    assert float(level_distance(real, real, torch.zeros(1, 2, 16, 16), "class")) == 0.0  # no box: no cost


def _tall_and_narrow():
    """One cyclist box (channel 1, rows and columns 4..7; grown by 2 bins: 2..9), a true
    object lighting its 4 rows in column 5, and one drawn in a single bin (row 6, column 3)."""
    cond = torch.zeros(1, 2, 16, 16)
    cond[0, 1, 4:8, 4:8] = 1.0
    real = -torch.ones(1, 1, 16, 16)
    real[0, 0, 4:8, 5] = 1.0
    narrow = -torch.ones(1, 1, 16, 16)
    narrow[0, 0, 6, 3] = 1.0
    return cond, real, narrow


def test_the_profile_term_counts_the_rows_and_columns_an_object_lights():
    """of="profiles": the sorted strongest bin of every Doppler row and range column of the
    dilated box. An object lighting 4 rows of one column against one drawn in 1 row of
    another column: 3 row ranks differ by 2, the column profiles agree; a known answer."""
    from neural_gen.train import level_distance

    cond, real, narrow = _tall_and_narrow()
    assert float(level_distance(real, real, cond, "class", of="profiles")) == 0.0
    assert math.isclose(float(level_distance(narrow, real, cond, "class", of="profiles")), 3 * 2 / (8 + 8),
                        rel_tol=1e-6)
    # the bins' distance sees the same 3 missing bright bins among 64
    assert math.isclose(float(level_distance(narrow, real, cond, "class")), 3 * 2 / 64, rel_tol=1e-6)
    with pytest.raises(ValueError, match="of must be 'bins' or 'profiles'"):
        level_distance(real, real, cond, "class", of="rows")


def test_the_extent_term_counts_rows_within_20_db_of_the_true_peak():
    """extent_distance: the Doppler rows and range columns of the dilated box whose
    strongest bin lies within EXTENT_DB (20 dB) of the true map's peak in the box, each
    counted by a logistic EXTENT_SOFTNESS_DB wide; the cost is the rows and columns
    counted wrong over those the true map lights. Known answers from the logistic: an
    object lighting 4 rows of one column against one lighting 1 row; the same object
    moved in its box (nothing); drawn 10 dB fainter (its rows count 0.966 instead of
    0.999); spokes 15 dB under the peak count, 25 dB under do not; a brighter generated
    peak does not move the line."""
    from fmcw_sim.db import DynamicRange
    from neural_gen.metrics import EXTENT_DB
    from neural_gen.train import EXTENT_SOFTNESS_DB, extent_distance

    dr = DynamicRange(floor_db=-130.0, ceiling_db=-70.0)  # 60 dB onto [-1, 1]: 1/30 a dB
    cond, real, narrow = _tall_and_narrow()

    def lit(below_db):  # a row whose strongest bin lies below_db under the true peak
        return 1.0 / (1.0 + math.exp(-(EXTENT_DB - below_db) / EXTENT_SOFTNESS_DB))

    off = lit(60.0)  # a row at the floor, 60 dB under a peak at the ceiling
    lit_true = (4 * lit(0.0) + 4 * off) + (lit(0.0) + 7 * off)  # rows + columns the true map lights
    expected = 3 * (lit(0.0) - off) / lit_true
    assert math.isclose(float(extent_distance(narrow, real, cond, "class", dr)), expected, rel_tol=1e-5)
    assert 0.59 < expected < 0.61
    moved = -torch.ones(1, 1, 16, 16)
    moved[0, 0, 2:6, 8] = 1.0
    assert float(extent_distance(moved, real, cond, "class", dr)) < 1e-6
    fainter = torch.where(real > -1, real - 10.0 / 30.0, real)
    assert math.isclose(float(extent_distance(fainter, real, cond, "class", dr)),
                        5 * (lit(0.0) - lit(10.0)) / lit_true, rel_tol=1e-4)
    # a cross: one bright bin, spokes lighting 4 more rows 15 dB (true) or 25 dB (generated) under it
    spokes = -torch.ones(1, 1, 16, 16)
    spokes[0, 0, 5, 5] = 1.0
    faint_spokes = spokes.clone()
    spokes[0, 0, [3, 4, 6, 7], 5] = 1.0 - 15.0 / 30.0
    faint_spokes[0, 0, [3, 4, 6, 7], 5] = 1.0 - 25.0 / 30.0
    fake = faint_spokes.clone().requires_grad_(True)
    cost = extent_distance(fake, spokes, cond, "class", dr)
    lit_spokes = (lit(0.0) + 4 * lit(15.0) + 3 * off) + (lit(0.0) + 7 * off)
    assert math.isclose(float(cost.detach()), 4 * (lit(15.0) - lit(25.0)) / lit_spokes, rel_tol=1e-5)
    cost.backward()
    assert float(fake.grad[0, 0, 3, 5]) < 0  # raising the faint spokes lowers the cost
    # the generated peak counts only as its own row and column (saturated), not as the line
    assert abs(float(fake.grad[0, 0, 5, 5])) < abs(float(fake.grad[0, 0, 3, 5])) / 50
    brighter = spokes.clone()
    brighter[0, 0, 5, 5] = 1.0 + 10.0 / 30.0  # (above the range's ceiling: only the line matters)
    assert float(extent_distance(brighter, spokes, cond, "class", dr)) < 1e-3
    assert float(extent_distance(real, real, torch.zeros(1, 2, 16, 16), "class", dr)) == 0.0  # no box
    paper = torch.ones(1, 1, 16, 16)
    paper[0, 0, 4:8, 4:8] = 0.0
    assert math.isclose(float(extent_distance(narrow, real, paper, "paper", dr)), expected, rel_tol=1e-5)
    with pytest.raises(ValueError, match="level_db and softness_db must be > 0"):
        extent_distance(real, real, cond, "class", dr, softness_db=0.0)


def test_the_level_term_enters_the_generators_loss(tiny, tmp_path, capsys):
    """Same data and seed, level and profile weights 0 or 1: the first discriminator loss
    is the same, the generator's L1 terms larger by each term; a negative weight is refused."""
    runs = [Trainer([tiny], tmp_path / f"q{i}", TrainSettings(iterations=1, level_weight=lw, profile_weight=pw,
                                                            extent_weight=ew, **SMALL), log=lambda *_: None)
            for i, (lw, pw, ew) in enumerate([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0)])]
    (d0, _, l0, _), (d1, _, l1, _), (d2, _, l2, _), (d3, _, l3, _) = (r.step() for r in runs)
    assert d0 == d1 == d2 == d3 and l3 > l2 > l1 > l0
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "c"), "--level-weight", "-1",
                     "--iterations", "1"]) == 2
    assert "--level-weight must be a finite number >= 0" in capsys.readouterr().err
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "c"), "--profile-weight", "nan",
                     "--iterations", "1"]) == 2
    assert "--profile-weight must be a finite number >= 0" in capsys.readouterr().err
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "c"), "--extent-weight", "-0.5",
                     "--iterations", "1"]) == 2
    assert "--extent-weight must be a finite number >= 0" in capsys.readouterr().err


def test_a_sequence_checkpoint_samples_with_a_datasets_boxes_of_every_frame(checkpoint, tiny, tmp_path):
    """boxes=DATASET: the sequence architecture draws and labels each frame with that
    dataset's boxes of the frame (the paper's predictor gets frame t's, moved)."""
    out = sample(checkpoint, 3, tmp_path / "n.h5", boxes=str(tiny), seed=1, log=lambda *_: None)
    ds, src = open_dataset(out), open_dataset(tiny)
    assert ds.shape == (3, 5, 32, 32) and ds.attrs.extra["architecture"] == "sequence"
    for i in range(3):
        for f in range(5):
            got, want = ds.frame_boxes(i, f), src.frame_boxes(i, f)
            assert np.array_equal(got[:, Box.CLASS_ID:], want[:, Box.CLASS_ID:])
            assert (got[:, Box.SEQUENCE] == i).all() and (got[:, Box.FRAME] == f).all()
            assert np.array_equal(box_directions(got, ds.frame_targets(i, f)),
                                  box_directions(want, src.frame_targets(i, f)))
    rand = sample(checkpoint, 2, tmp_path / "r.h5", seed=1, log=lambda *_: None)
    assert open_dataset(rand).shape == (2, 5, 32, 32)


def test_evaluate_gives_every_horizons_extents_and_the_targets(checkpoint, tiny, tmp_path):
    """The cross-check of a sequence checkpoint: extents and peaks per class at every horizon
    (against that frame's boxes), frame t's equal to the 0.7 figure, and the targets table
    each at its worst horizon."""
    r = ev.evaluate([checkpoint], tiny, tmp_path / "ev", log=lambda *_: None)
    (res,) = r.values()
    assert res["architecture"] == "sequence"
    for name, hs in res["extent_ratio_by_horizon"].items():
        assert len(hs) == 5
        if hs[0] is not None:
            assert hs[0] == res["extent_ratio"][name]
    t = ev.targets(res)
    be = [x for x in res["box_energy_generated_by_horizon"] if x is not None]
    assert t["box_energy"]["value"] == min(be) and t["copying_ratio"]["met"] is None
    for v in res["extent_ratio"].values():  # where the peak lies in its box: a fraction of box heights
        assert 0.0 <= v["peak_position_difference"] <= 2.0
        assert all(-1.0 <= v[f"peak_position_{w}"] <= 2.0 for w in ("generated", "simulated"))
    worst = max(abs(v["peak_db_difference"]) for hs in res["extent_ratio_by_horizon"].values() for v in hs if v)
    assert t["peak_db"]["value"] == worst and t["peak_db"]["met"] == (worst <= 3.0)
    # the worst cell named, with its median's interval (the median inside it)
    lo, hi = t["peak_db"]["interval"]
    assert abs(t["peak_db"]["median"]) == worst and lo <= t["peak_db"]["median"] <= hi
    k, h = t["peak_db"]["where"].split(", t+")
    assert abs(res["extent_ratio_by_horizon"][k][int(h)]["peak_db_difference"]) == worst
    for hs in res["extent_ratio_by_horizon"].values():
        for v in hs:
            if v is not None:
                for key in ("doppler", "range", "peak_db_difference"):
                    lo, hi = v["intervals"][key]
                    assert lo <= v[key] <= hi
    text = (tmp_path / "ev" / "report.md").read_text()
    assert "Targets, each at its worst horizon" in text and "Per horizon" in text and "peak's Doppler place" in text
    assert "with its 95 % interval" in text


def test_a_median_interval_is_reproducible_and_narrows_with_objects():
    """The bootstrap interval of a median: the same for the same objects, inside the
    range of the data, narrower (about as 1 / sqrt(n)) for 25 times as many draws of the
    same spread."""
    rng = np.random.default_rng(0)
    few, many = rng.normal(0.0, 3.0, 30), rng.normal(0.0, 3.0, 750)
    a = ev._median_interval(few)
    assert a == ev._median_interval(few.copy()) and few.min() <= a[0] < np.median(few) < a[1] <= few.max()
    b = ev._median_interval(many)
    assert 3 < (a[1] - a[0]) / (b[1] - b[0]) < 8  # sqrt(25) = 5
    assert ev._median_interval([]) is None


def test_the_drift_target_compares_each_direction_on_its_own():
    """Receding objects drift up in range, approaching ones down: a median over both falls
    between the two groups and moves with the mix, so the target is judged per direction;
    the pooled one is said beside it. Objects a source has no centroid for (NaN) are left
    out of the differences. (Rows without a class: per direction only.)"""
    drifts = [(1.0, 0.9, 1.5, 1.0), (1.1, 1.0, 1.5, 1.0), (1.2, 1.1, 1.5, 1.0),   # receding: 1.1 against 1.0
              (-1.0, -1.05, -1.5, -1.0), (-1.2, -1.45, -1.5, -1.0),              # approaching: -1.1 against -1.25
              (np.nan, 0.5, 1.5, 1.0)]
    d = ev._drift_summary(drifts)
    rec, app = d["by_direction"]["receding"], d["by_direction"]["approaching"]
    assert (rec["objects"], app["objects"]) == (3, 2) and d["by_class_direction"] == {}
    assert rec["generated_median"] == pytest.approx(1.1) and rec["simulated_median"] == pytest.approx(1.0)
    assert app["generated_median"] == pytest.approx(-1.1) and app["simulated_median"] == pytest.approx(-1.25)
    # every receding object's generated drift is its simulated one + 0.1: so is every resample's
    assert rec["difference_interval"] == pytest.approx([0.1, 0.1])
    t = ev.targets({"box_energy_generated": 1.0, "extent_ratio": {}, "drift_bins_per_frame": d})
    assert t["drift_bins_per_frame"]["value"] == pytest.approx(0.15)  # the approaching objects'
    assert t["drift_by_direction"]["value"] == pytest.approx(0.15)
    assert t["drift_pooled"]["value"] == pytest.approx(abs(1.0 - 0.9))  # each pooled median: the 3rd of 5
    # a metrics.json of before the per-direction figures: judged on the pooled medians
    old = {k: v for k, v in d.items() if k not in ("by_direction", "by_class_direction")}
    assert ev.targets({"box_energy_generated": 1.0, "extent_ratio": {}, "drift_bins_per_frame": old})[
        "drift_bins_per_frame"]["value"] == pytest.approx(0.1)


def test_the_drift_target_compares_each_class_on_its_own():
    """Walkers drift about a third as fast as riders, so with both in one direction the
    median of the mixture sits where few objects are, and an object's scatter moves it:
    here each class's generated median is the simulator's (the walkers scattered +-0.3
    about it), yet the pooled median is 0.3 off. The target is the worst class and
    direction; the classes pooled are said."""
    walk, ride = 1, 2  # class ids, into ("point", "pedestrian", "cyclist")
    drifts = [(-0.3, -0.6, -0.4, -1.0, walk), (-0.6, -0.6, -0.4, -1.0, walk), (-0.9, -0.6, -0.4, -1.0, walk),
              (-2.0, -2.0, -1.6, -1.0, ride), (-2.1, -2.0, -1.6, -1.0, ride), (1.9, 2.0, 1.6, 1.0, ride)]
    d = ev._drift_summary(drifts, ("point", "pedestrian", "cyclist"))
    assert set(d["by_class_direction"]) == {"pedestrian", "cyclist"}  # a class without objects: left out
    w, r = d["by_class_direction"]["pedestrian"]["approaching"], d["by_class_direction"]["cyclist"]["approaching"]
    assert (w["objects"], r["objects"]) == (3, 2) and d["by_class_direction"]["pedestrian"]["receding"]["objects"] == 0
    assert w["generated_median"] == pytest.approx(-0.6) and w["simulated_median"] == pytest.approx(-0.6)
    assert r["generated_median"] == pytest.approx(-2.05) and r["simulated_median"] == pytest.approx(-2.0)
    lo, hi = w["difference_interval"]  # resamples of three scattered walkers: 0 inside, wide
    assert lo < 0.0 < hi and hi - lo > 0.2
    t = ev.targets({"box_energy_generated": 1.0, "extent_ratio": {}, "drift_bins_per_frame": d})
    assert t["drift_bins_per_frame"]["value"] == pytest.approx(0.1)  # the receding rider's
    assert t["drift_bins_per_frame"]["met"]
    # the approaching five pooled: -0.9 (generated) against -0.6 (simulated), each the 3rd of 5
    assert t["drift_by_direction"]["value"] == pytest.approx(0.3) and t["drift_by_direction"]["met"] is None
    text = ev._report({"ck/checkpoint": _minimal_result(d)}, "held.h5")
    assert "| pedestrian | approaching | 3 | -0.600 | -0.600 | +0.000 [" in text


def _minimal_result(drift: dict) -> dict:
    """The fields `_report` reads, for a report of one made-up checkpoint."""
    return {"recipe": "paired", "width": 0.5, "iterations_total": 1, "train_seconds_total": 60.0,
            "conditioning": "centre", "iteration": 1, "n_sequences": 1, "psnr_db": [30.0], "ssim": [0.9],
            "box_energy_generated": 0.95, "box_energy_simulated": 0.97, "box_energy_generated_by_horizon": [0.95],
            "box_energy_simulated_by_horizon": [0.97], "extent_ratio": {},
            "dynamic_range": {"floor_db": -130.0, "ceiling_db": -50.0}, "drift_bins_per_frame": drift}


def test_the_frames_architecture_is_the_papers_generator_on_every_frames_boxes(tiny, tmp_path):
    """``frames``: the same generator and discriminator steps as the paper's architecture
    (its weights after 3 iterations are a paper run's to the last bit: the predictor's step
    draws after them), no predictor; sampling applies the generator to each frame's own box
    map."""
    s = {**SMALL, "architecture": "paper"}
    paper = Trainer([tiny], tmp_path / "p", TrainSettings(iterations=3, **s), log=lambda *_: None)
    paper.run()
    frames = Trainer([tiny], tmp_path / "f", TrainSettings(iterations=3, **{**s, "architecture": "frames"}),
                     log=lambda *_: None)
    frames.run()
    assert set(frames.networks) == {"generator", "discriminator"}
    for name in frames.networks:
        a, b = paper.networks[name].state_dict(), frames.networks[name].state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name
    system = load_system(tmp_path / "f" / "checkpoint", "cpu")
    assert system.architecture == "frames" and system.predictor is None
    src = open_dataset(tiny)
    fb = [src.frame_boxes(0, f) for f in range(5)]
    fd = [box_directions(b, src.frame_targets(0, f)) for f, b in enumerate(fb)]
    out = clean_frames(system, [fb], [fd])
    for f in range(5):
        one = clean_frames(system, [[fb[f]] * 5], [[fd[f]] * 5])[0, 0]
        assert np.allclose(out[0, f], one, atol=1e-5)
