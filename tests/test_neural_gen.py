"""neural_gen (issue 12): the networks of Tables I and II, box maps, data over the
project's datasets, safe checkpoints, the trainer (losses fall, exact resume) and the
sampling pipeline writing a dataset that the reader accepts. Tiny 32 x 32 maps."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from conftest import require_module

torch = require_module("torch", "a dependency of neural_gen")

import fmcw_sim as fs  # noqa: E402
from fmcw_sim.boxes import Box  # noqa: E402
from fmcw_sim.dataset import open_dataset  # noqa: E402
from neural_gen import cli  # noqa: E402
from neural_gen.checkpoint import CheckpointError, load_config, load_training, load_weights  # noqa: E402
from neural_gen.conditioning import CENTRE_EDGE, box_map, doppler_profiles, mirror_boxes, mirror_doppler  # noqa: E402
from neural_gen.data import DataError, GeneratorPairs, MapSource, PredictorSequences  # noqa: E402
from neural_gen.networks import BN_MOMENTUM, Discriminator, Generator, Predictor  # noqa: E402
from neural_gen.sample import SampleError, pixel_noise, sample  # noqa: E402
from neural_gen.train import Trainer, TrainSettings  # noqa: E402

TINY_RADAR = {"preset": "tef810x-paper", "position_m": [0, 0, 1], "samples_per_chirp": 64,
              "sample_rate_hz": 640000.0, "chirps_per_frame": 32, "range_bins": 32}


def tiny_config(seed=5, n=6, radar=TINY_RADAR) -> dict:
    return {"radar": radar, "frames": 6, "n_sequences": n, "seed": seed, "objects": {"min": 1, "max": 2},
            "class_mix": {"pedestrian": 0.5, "cyclist": 0.5}, "start_range_m": {"uniform": [1.5, 2.8]},
            "azimuth_deg": {"uniform": [-10.0, 10.0]}, "heading": {"towards": 0.5, "spread_deg": 10.0},
            "fidelity": "rd-direct", "noise": {"thermal": True}}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ng") / "tiny.h5"
    return fs.render_dataset_to_file(fs.dataset_config_from_dict(tiny_config()), out)


SMALL = dict(width=0.25, batch=4, checkpoint_every=1000, preview_every=1000, seed=3, combine=0.5)


# ---------------------------------------------------------------------- networks
def test_layer_shapes_follow_tables_one_and_two():
    """Table I (a), (b) and Table II of the paper, at 128 x 128 and width 1: every
    listed output size, layer by layer."""
    g, d, p = Generator(), Discriminator(), Predictor()
    x = torch.zeros(1, 1, 128, 128)

    def shapes(seq, x):
        out = []
        for layer in seq:
            x = layer(x)
            if not isinstance(layer, (torch.nn.ReLU,)):
                out.append(tuple(x.shape[1:]))
        return out

    assert shapes(g.net, x) == [(32, 128, 128), (32, 64, 64), (64, 64, 64), (64, 32, 32), (128, 32, 32),
                                (128, 32, 32), (128, 64, 64), (64, 64, 64), (64, 64, 64), (64, 128, 128),
                                (32, 128, 128), (32, 128, 128), (1, 128, 128), (1, 128, 128)]
    assert shapes(d.features, x) == [(32, 128, 128), (32, 64, 64), (64, 64, 64), (64, 32, 32), (128, 32, 32),
                                     (128, 16, 16), (256, 16, 16), (256, 1, 1), (256,)]
    assert tuple(d(x).shape) == (1, 1)
    assert [m.out_features for m in d.head if isinstance(m, torch.nn.Linear)] == [128, 1]
    assert shapes(p.net, x) == [(32, 128, 128), (32, 64, 64), (64, 64, 64), (64, 32, 32), (128, 32, 32),
                                (128, 32, 32), (128, 64, 64), (64, 64, 64), (64, 128, 128), (5, 128, 128),
                                (5, 128, 128), (5, 128, 128)]
    # Keras' momentum 0.78 is PyTorch's 0.22
    assert {m.momentum for m in g.modules() if isinstance(m, torch.nn.BatchNorm2d)} == {BN_MOMENTUM} == {0.22}
    out = g(torch.zeros(2, 1, 128, 128))
    assert out.min() >= -1 and out.max() <= 1
    with torch.no_grad():
        y = p(torch.rand(1, 1, 128, 128))
    assert 0 <= float(y.min()) and float(y.max()) <= 1


def test_width_scales_channels_and_bad_sizes_are_refused():
    half = Generator(width=0.5, map_size=32)
    assert half.net[0].out_channels == 16
    with pytest.raises(ValueError, match="multiple of 8"):
        Discriminator(map_size=36)


# ------------------------------------------------------------------ conditioning
def test_paper_box_map_is_white_with_black_boxes_and_class_map_codes_direction():
    b = np.array([[0, 0, 0, 1, 2, 4, 5, 9], [0, 0, 1, 2, 20, 22, 1, 3]], np.int32)
    m = box_map(b, (32, 32), "paper")
    assert m.shape == (1, 32, 32) and m[0, 2:5, 5:10].max() == 0 and m.sum() == 32 * 32 - 15 - 9
    c = box_map(b, (32, 32), "class", directions=np.array([-1.0, 1.0]))
    assert c.shape == (2, 32, 32)
    assert np.all(c[0, 2:5, 5:10] == -1) and np.all(c[1, 20:23, 1:4] == 1) and np.abs(c).sum() == 24


def test_class_box_map_skips_classes_without_a_channel_and_needs_one_direction_per_box():
    """A point target's box has no channel in the class conditioning (pedestrian,
    cyclist): it is left out and the boxes after it are still drawn. Directions must
    come one per box; none, or a different number, is refused by name."""
    b = np.array([[0, 0, 0, 0, 10, 12, 3, 4], [0, 0, 1, 1, 2, 4, 5, 9], [0, 0, 2, 2, 20, 22, 1, 3]], np.int32)
    c = box_map(b, (32, 32), "class", directions=np.array([1.0, 1.0, -1.0]))
    assert np.all(c[0, 2:5, 5:10] == 1) and np.all(c[1, 20:23, 1:4] == -1) and np.abs(c).sum() == 15 + 9
    for bad in (None, np.array([1.0, 1.0])):
        with pytest.raises(ValueError, match="one direction .* per box"):
            box_map(b, (32, 32), "class", directions=bad)


def test_centre_box_map_marks_each_objects_doppler_centre_across_the_wrap():
    """The centre conditioning: the class map's channels, signs and support, with the
    magnitude 1 - |p - (h - 1) / 2| / h at offset p of an h-row Doppler span (1 on the
    centre, falling to CENTRE_EDGE = 0.5 past the edges). A box that wraps at +-v_max
    (two rows of one target, at rows 0 and n - 1) is one span across the wrap; a
    target's rows that do not touch are spans of their own; point targets have no channel."""
    b = np.array([[0, 0, 0, 1, 2, 6, 5, 9],        # pedestrian, rows 2..6: centre row 4
                  [0, 0, 1, 2, 0, 2, 1, 3],        # cyclist wrapping: rows 29..31 and 0..2
                  [0, 0, 1, 2, 29, 31, 1, 3],
                  [0, 0, 2, 0, 12, 14, 20, 21]],   # a point target
                 np.int32)
    dirs = np.array([-1.0, 1.0, 1.0, 1.0])
    c = box_map(b, (32, 32), "centre", directions=dirs)
    flat = box_map(b, (32, 32), "class", directions=dirs)
    assert c.shape == flat.shape == (2, 32, 32)
    assert np.array_equal(np.sign(c), flat)  # same support and signs as the class map
    assert np.allclose(c[0, 2:7, 7], -np.array([0.6, 0.8, 1.0, 0.8, 0.6]))
    wrapped = 1 - np.abs(np.arange(6) - 2.5) / 6  # rows 29, 30, 31, 0, 1, 2
    assert np.allclose(c[1, [29, 30, 31, 0, 1, 2], 2], wrapped)
    assert np.allclose(c[1, [29, 30, 31, 0, 1, 2], 1:4], wrapped[:, None])  # flat along range
    assert c[1, 31, 2] == c[1, 0, 2] == c.max()
    assert CENTRE_EDGE < np.abs(c[c != 0]).min() and np.abs(c).max() <= 1
    # a target's two rows far apart: two spans, each with its own centre
    apart = np.array([[0, 0, 4, 1, 2, 4, 0, 0], [0, 0, 4, 1, 20, 22, 0, 0]], np.int32)
    p = doppler_profiles(apart, 32)
    assert np.allclose(p[0, 2:5], [2 / 3, 1, 2 / 3]) and np.allclose(p[1, 20:23], [2 / 3, 1, 2 / 3])
    # a training map that combines two frames' objects: the same target number from
    # another sequence is another object (its own span and centre), even where they overlap
    combined = np.array([[0, 3, 0, 2, 2, 6, 0, 1], [7, 1, 0, 2, 5, 7, 4, 5]], np.int32)
    p = doppler_profiles(combined, 32)
    assert np.allclose(p[0, 2:7], [0.6, 0.8, 1.0, 0.8, 0.6]) and np.allclose(p[1, 5:8], [2 / 3, 1, 2 / 3])
    for bad in (None, np.array([1.0])):
        with pytest.raises(ValueError, match="centre conditioning needs one direction .* per box"):
            box_map(apart, (32, 32), "centre", directions=bad)


@pytest.mark.parametrize("n", [8, 7])
def test_the_centre_map_follows_a_doppler_mirror(n):
    """Mirroring the boxes (a box at row 0 of an even axis becomes row 0 and its mirrored
    span, which touch across the wrap) gives the mirrored centre map."""
    for b in ([0, 0, 0, 1, 2, 4, 1, 2], [0, 0, 0, 1, 0, 2, 1, 2], [0, 0, 0, 2, n - 3, n - 1, 0, 3]):
        b = np.array([b], np.int32)
        m = mirror_boxes(b, n)
        want = mirror_doppler(box_map(b, (n, 4), "centre", directions=np.ones(1)), -2)
        assert np.allclose(box_map(m, (n, 4), "centre", directions=np.ones(len(m))), want)


@pytest.mark.parametrize("n", [8, 7])
def test_mirroring_maps_and_boxes_agree(n):
    """Velocity k dv goes to -k dv (fftshifted axis); the boxes follow the map."""
    for b in ([0, 0, 0, 1, 2, 4, 1, 2], [0, 0, 0, 1, 0, 2, 1, 2], [0, 0, 0, 1, n - 2, n - 1, 0, 3]):
        b = np.array([b], np.int32)
        assert np.array_equal(mirror_doppler(box_map(b, (n, 4))[0], 0), box_map(mirror_boxes(b, n), (n, 4))[0])
    # several boxes at once: each mirrored (none dropped), in order
    many = np.array([[0, 0, 0, 1, 2, 4, 1, 2], [0, 0, 1, 2, 1, 1, 0, 3]], np.int32)
    assert np.array_equal(mirror_doppler(box_map(many, (n, 4))[0], 0), box_map(mirror_boxes(many, n), (n, 4))[0])
    assert len(mirror_boxes(many, n)) == 2
    v = np.fft.fftshift(np.fft.fftfreq(n)) * n  # bin k in fftshifted order
    mirrored = mirror_doppler(v, 0)
    keep = np.arange(n) != 0 if n % 2 == 0 else slice(None)
    assert np.array_equal(mirrored[keep], -v[keep])


# --------------------------------------------------------------------------- data
def test_data_pairs_sequences_and_the_stored_dynamic_range(tiny):
    src = MapSource([tiny])
    dr = src.dynamic_range
    assert dr.span_db == 60.0 and dr.ceiling_db == np.ceil(dr.ceiling_db)
    pairs = GeneratorPairs(src, conditioning="class", mirror=True, combine=0.5)
    cond, target = pairs[3]
    assert cond.shape == (2, 32, 32) and target.shape == (1, 32, 32)
    assert float(target.min()) >= -1 and float(target.max()) <= 1
    assert len(pairs) == 6 * 6
    seqs = PredictorSequences(src)
    x, y = seqs[0]
    assert x.shape == (1, 32, 32) and y.shape == (5, 32, 32) and torch.equal(x[0], y[0])
    # the networks' precision: a float64 input or target would promote the losses to
    # double (autograd accepts the mix silently) and double the batches' memory
    assert cond.dtype == target.dtype == x.dtype == y.dtype == torch.float32
    assert len(seqs) == 6 * 2  # windows of 5 in 6 frames
    loader = torch.utils.data.DataLoader(pairs, batch_size=4, num_workers=0)
    assert next(iter(loader))[0].shape == (4, 2, 32, 32)


def test_predictor_windows_are_mirrored_by_a_draw_of_seed_index_and_epoch(tiny):
    """With mirroring on, a window is Doppler-mirrored (every frame alike) when the first
    uniform draw of a generator seeded by (seed, index, epoch) is below 1/2, else left
    as stored: reproducible per (seed, index, epoch), so that a resumed run sees the
    same augmentation; over the windows and 3 epochs both outcomes occur."""
    src = MapSource([tiny])
    plain = PredictorSequences(src)
    seqs = PredictorSequences(src, mirror=True, seed=5)
    outcomes = set()
    for epoch in range(3):
        seqs.epoch = epoch
        for i in range(len(seqs)):
            x, y = seqs[i]
            y0 = plain[i][1].numpy()
            flip = bool(np.random.default_rng([5, i, epoch]).random() < 0.5)
            np.testing.assert_array_equal(y.numpy(), mirror_doppler(y0, axis=-2) if flip else y0)
            np.testing.assert_array_equal(x.numpy(), y.numpy()[:1])
            outcomes.add(flip)
    assert outcomes == {True, False}


def test_box_sizes_are_inclusive_bin_counts_per_class(tiny):
    """MapSource.box_sizes (what sample draws box shapes from): per class, every box's
    (Doppler rows, range columns) with inclusive bins, hi - lo + 1, read from the
    dataset's boxes table."""
    src = MapSource([tiny])
    ds = open_dataset(tiny)
    sizes = src.box_sizes()
    want: dict[str, list[list[int]]] = {}
    for row in ds.boxes:
        want.setdefault(ds.classes[int(row[Box.CLASS_ID])], []).append(
            [int(row[Box.DOPPLER_HI]) - int(row[Box.DOPPLER_LO]) + 1,
             int(row[Box.RANGE_HI]) - int(row[Box.RANGE_LO]) + 1])
    assert sizes == want and sum(len(v) for v in sizes.values()) == len(ds.boxes) > 0
    assert all(d >= 1 and r >= 1 for v in sizes.values() for d, r in v)


class _Draws:
    """A stand-in generator whose uniform draws are given (and integers() is 0)."""

    def __init__(self, *values):
        self.values = list(values)

    def random(self):
        return self.values.pop(0)

    def integers(self, n):
        return 0


def _pairs_over(frames, classes, **kw):
    """GeneratorPairs over synthetic (clean, boxes, directions) frames of a 16 x 32 map
    (Doppler rows != range columns, so that the axes cannot be swapped unseen)."""
    from types import SimpleNamespace

    from fmcw_sim.db import DynamicRange

    src = SimpleNamespace(frames=list(range(len(frames))), classes=classes,
                          dynamic_range=DynamicRange(-100.0, -40.0))
    pairs = GeneratorPairs(src, **kw)
    pairs._frame = lambda i: frames[i]
    return pairs


def test_generator_pair_mirroring_mirrors_map_boxes_and_directions_together():
    """The mirror augmentation (probability 1/2: a draw in [0, 0.5)) flips the clean map
    about zero Doppler and the class box map with it, every fill's sign negated (a
    target coming towards becomes one going away): the mirrored box map is the mirror
    of the unmirrored one, times -1, for boxes anywhere, on row 0 alone, from row 0 to
    row 1 and from row 0 further up (the rows a mirror splits); the paper's box map
    is mirrored unchanged. A draw of exactly 0.5, or mirroring off, leaves the pair as
    stored. The class channels follow the dataset's class order (here cyclist before
    pedestrian, not fmcw_sim's)."""
    rng = np.random.default_rng(0)
    classes = ("cyclist", "pedestrian")
    clean = rng.uniform(-100, -40, (16, 32))

    def rowb(cls, d0, d1, r0, r1):
        r = np.zeros(8, np.int32)
        r[Box.CLASS_ID], r[Box.DOPPLER_LO], r[Box.DOPPLER_HI], r[Box.RANGE_LO], r[Box.RANGE_HI] = cls, d0, d1, r0, r1
        return r

    boxes = np.stack([rowb(0, 0, 0, 2, 4), rowb(1, 0, 1, 8, 9), rowb(0, 0, 5, 14, 16), rowb(1, 9, 12, 20, 25)])
    dirs = np.array([1.0, -1.0, -1.0, 1.0])
    frame = (clean, boxes, dirs)
    for conditioning, sign in (("class", -1.0), ("paper", 1.0)):
        pairs = _pairs_over([frame], classes, conditioning=conditioning, mirror=True)
        c0, t0 = pairs.item(0, _Draws(0.5))        # 0.5: not below 1/2, as stored
        c1, t1 = pairs.item(0, _Draws(0.3))        # mirrored
        np.testing.assert_allclose(t0[0], 2.0 * np.clip((clean + 100.0) / 60.0, 0, 1) - 1.0, atol=1e-6)
        np.testing.assert_array_equal(t1[0], mirror_doppler(t0[0], axis=0))
        np.testing.assert_array_equal(c1, sign * mirror_doppler(c0, axis=-2))
        if conditioning == "class":  # the first box is a cyclist (class 0 here) coming away: channel 1, +1
            assert c0[1, 0, 2] == 1.0 and c0[0, 0, 2] == 0.0
        off = _pairs_over([frame], classes, conditioning=conditioning, mirror=False)
        np.testing.assert_array_equal(off.item(0, _Draws(0.3))[0], c0)
        np.testing.assert_array_equal(pairs.item(0, _Draws(0.7))[0], c0)


def test_generator_pair_combining_adds_a_second_frame_with_its_probability():
    """combine = p: a draw below p adds a second frame in power and its boxes; a draw of
    exactly p or above leaves the frame alone."""
    classes = ("point", "pedestrian", "cyclist")
    a = (np.full((16, 32), -90.0), np.zeros((0, 8), np.int32), np.zeros(0))
    b_boxes = np.zeros((1, 8), np.int32)
    b_boxes[0, Box.CLASS_ID], b_boxes[0, Box.DOPPLER_HI], b_boxes[0, Box.RANGE_HI] = 1, 3, 3
    b = (np.full((16, 32), -90.0), b_boxes, np.array([1.0]))
    pairs = _pairs_over([b, a], classes, conditioning="class", combine=0.3)
    alone = pairs.item(1, _Draws(0.3))  # exactly p: not combined
    both = pairs.item(1, _Draws(0.29))
    assert (alone[0] == 0).all() and alone[1].max() == pytest.approx(2 * (10.0 / 60.0) - 1)
    assert both[0][0, 0, 0] == 1.0  # the pedestrian box of the second frame
    assert both[1].max() == pytest.approx(2 * ((-90 + 10 * np.log10(2) + 100) / 60.0) - 1, abs=1e-6)


def test_generator_pair_options_defaults_and_bounds(tiny):
    """combine is a probability: 0 and 1 are accepted, 1.5 and -0.1 refused with the value;
    by default neither augmentation happens (a draw of 0 combines nothing and mirrors
    nothing). The predictor mirrors below 1/2 only (a draw of exactly 0.5 keeps the
    window), and asking for more frames than a sequence has names the longest."""
    classes = ("point", "pedestrian", "cyclist")
    frame = (np.full((16, 32), -90.0), np.zeros((0, 8), np.int32), np.zeros(0))
    other = (np.full((16, 32), -60.0), np.zeros((0, 8), np.int32), np.zeros(0))
    for ok in (0.0, 1.0):
        _pairs_over([frame], classes, combine=ok)
    for bad in (1.5, -0.1):
        with pytest.raises(ValueError, match=f"combine is a probability in \\[0, 1\\], got {bad}"):
            _pairs_over([frame], classes, combine=bad)
    plain = _pairs_over([other, frame], classes)  # defaults: no combining, no mirroring
    np.testing.assert_array_equal(plain.item(1, _Draws(0.0, 0.0))[1], plain.item(1, _Draws(0.9, 0.9))[1])
    assert plain.item(1, _Draws(0.0, 0.0))[1].max() == pytest.approx(2 * (10.0 / 60.0) - 1)
    src = MapSource([tiny])
    seqs = PredictorSequences(src, mirror=True)
    np.testing.assert_array_equal(seqs.item(0, _Draws(0.5))[1], PredictorSequences(src).item(0, _Draws(0.1))[1])
    with pytest.raises(DataError, match="the predictor needs sequences of at least 7 frames; the longest has 6"):
        PredictorSequences(src, frames_out=7)


@pytest.mark.parametrize("peak_at", [0, 3, 99])
def test_the_default_dynamic_range_looks_at_every_frame_up_to_its_sample_size(peak_at):
    """The stored dynamic range's ceiling is the clean maps' peak rounded up, from up to
    512 frames spread over the source: with 100 frames every one is looked at, the
    first, the last and one between two of a 50-point spread (frame 3) included."""
    from types import SimpleNamespace

    from neural_gen.data import DEFAULT_SPAN_DB

    maps = np.full((100, 4, 4), -80.0)
    maps[peak_at, 1, 2] = -20.4
    fake = SimpleNamespace(frames=[(0, 0, f) for f in range(100)], clean_db=lambda k, s, f: maps[f])
    dr = MapSource._default_range(fake)
    assert dr.ceiling_db == -20.0 and dr.floor_db == -20.0 - DEFAULT_SPAN_DB


def test_mixed_radars_and_files_without_clean_maps_are_refused(tiny, tmp_path):
    other = fs.render_dataset_to_file(fs.dataset_config_from_dict(
        tiny_config(n=1, radar={**TINY_RADAR, "frame_rate_hz": 10.0})), tmp_path / "other.h5")
    with pytest.raises(DataError, match="different radars"):
        MapSource([tiny, other])
    with pytest.raises(DataError, match="at least one"):
        MapSource([])


# ---------------------------------------------------------------------- training
def test_a_tiny_run_lowers_the_losses(tiny, tmp_path):
    """Paired recipe, 40 iterations: the generator's L1 to the true maps and the
    predictor's cross-entropy fall (means of the first and last 8 iterations; the
    cross-entropy's floor is the targets' own entropy, not 0: 0.64 -> 0.50 measured)."""
    tr = Trainer([tiny], tmp_path / "run", TrainSettings(recipe="paired", iterations=40, **SMALL), log=lambda *_: None)
    tr.run()
    a = np.asarray(tr.losses)
    assert np.isfinite(a).all()
    assert a[-8:, 2].mean() < 0.8 * a[:8, 2].mean()  # L1
    assert a[-8:, 3].mean() < 0.9 * a[:8, 3].mean()  # predictor BCE on logits
    assert (tmp_path / "run" / "losses.png").stat().st_size > 0
    assert list((tmp_path / "run").glob("samples_*.png"))


def test_a_resumed_run_takes_the_same_next_steps(tiny, tmp_path):
    """6 iterations straight against 3, a checkpoint, and 3 more after --resume: the
    same weights to the last bit (optimiser states and batches restored)."""
    s = dict(recipe="paper", **{**SMALL, "checkpoint_every": 3})
    a = Trainer([tiny], tmp_path / "a", TrainSettings(iterations=6, **s), log=lambda *_: None)
    a.run()
    b = Trainer([tiny], tmp_path / "b", TrainSettings(iterations=3, **s), log=lambda *_: None)
    b.run()
    b2 = Trainer([tiny], tmp_path / "b", TrainSettings(iterations=6, **s), resume=True, log=lambda *_: None)
    assert b2.iteration == 3
    b2.run()
    for name in ("generator", "discriminator", "predictor"):
        sa, sb = a.networks[name].state_dict(), b2.networks[name].state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), name
    assert a.losses == b2.losses


@pytest.mark.parametrize("recipe", ["paper", "paired"])
def test_the_generator_step_leaves_the_discriminators_gradients_alone(tiny, tmp_path, recipe):
    """The generator's step back-propagates through the discriminator for its input
    gradient only: the discriminator's weight gradients stay those of its own step (none
    computed, none added), and it is trainable again for the next iteration."""
    tr = Trainer([tiny], tmp_path / "run", TrainSettings(recipe=recipe, iterations=2, **SMALL), log=lambda *_: None)
    seen = {}
    step = tr.opt["discriminator"].step

    def snapshot(*a, **k):
        seen.update({n: p.grad.clone() for n, p in tr.D.named_parameters()})
        return step(*a, **k)

    tr.opt["discriminator"].step = snapshot
    tr.step()
    assert seen and all(p.requires_grad for p in tr.D.parameters())
    for n, p in tr.D.named_parameters():
        assert torch.equal(p.grad, seen[n]), n
    assert all(p.grad is not None for p in tr.G.parameters())


def test_resume_refuses_other_settings_and_out_refuses_a_used_directory(tiny, tmp_path):
    Trainer([tiny], tmp_path / "r", TrainSettings(iterations=1, **SMALL), log=lambda *_: None).run()
    with pytest.raises(FileExistsError, match="out_dir: .* exists and is not empty"):
        Trainer([tiny], tmp_path / "r", TrainSettings(iterations=1, **SMALL))
    with pytest.raises(CheckpointError, match="recipe"):
        Trainer([tiny], tmp_path / "r", TrainSettings(recipe="paired", iterations=2, **SMALL), resume=True)
    with pytest.raises(CheckpointError, match="nothing to resume"):
        Trainer([tiny], tmp_path / "none", TrainSettings(iterations=1, **SMALL), resume=True)


# ------------------------------------------------------------------- checkpoints
@pytest.fixture(scope="module")
def checkpoint(tiny, tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("ck") / "run"
    Trainer([tiny], run, TrainSettings(recipe="paper", iterations=2, **SMALL), log=lambda *_: None).run()
    return run / "checkpoint"


def copy_of(checkpoint, tmp_path) -> Path:
    import shutil

    return Path(shutil.copytree(checkpoint, tmp_path / "ck"))


def test_checkpoint_is_safetensors_and_json(checkpoint):
    cfg = load_config(checkpoint)
    assert cfg["format_version"] == 1 and cfg["map_shape"] == [32, 32] and cfg["recipe"] == "paper"
    assert {"floor_db", "ceiling_db"} == set(cfg["dynamic_range"]) and cfg["data_seed"] == 3
    for name in ("generator", "discriminator", "predictor"):
        assert (checkpoint / f"{name}.safetensors").read_bytes()[:1] != b"\x80"
    assert load_training(checkpoint)["losses"].shape == (2, 4)


def test_pickled_corrupt_missing_and_incompatible_checkpoints_are_refused(checkpoint, tmp_path):
    ck = copy_of(checkpoint, tmp_path)
    g = Generator(map_size=32, width=0.25)
    (ck / "generator.safetensors").write_bytes(pickle.dumps({"w": [1, 2, 3]}))
    with pytest.raises(CheckpointError, match="pickle"):
        load_weights(ck, "generator", g)
    (ck / "generator.safetensors").write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json}")
    with pytest.raises(CheckpointError, match="safetensors"):
        load_weights(ck, "generator", g)
    with pytest.raises(CheckpointError, match="does not fit"):
        load_weights(checkpoint, "generator", Generator(map_size=32, width=0.5))

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    torch.save({"optimizers": Evil()}, ck / "training.pt")
    with pytest.raises(CheckpointError, match="refused"):
        load_training(ck)
    cfg = json.loads((ck / "config.json").read_text())
    (ck / "config.json").write_text(json.dumps({**cfg, "format_version": 99}))
    with pytest.raises(CheckpointError, match="format_version"):
        load_config(ck)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_config(tmp_path / "nowhere")


# ---------------------------------------------------------------------- sampling
def test_pixel_noise_takes_every_pixel_from_one_of_the_maps():
    maps = np.stack([np.full((4, 5), float(k)) for k in range(50)])
    noise = pixel_noise(maps, np.random.default_rng(0))
    assert noise.shape == (4, 5) and set(np.unique(noise)) <= set(range(50)) and len(np.unique(noise)) > 5


def test_sample_writes_a_dataset_the_reader_accepts(checkpoint, tiny, tmp_path):
    out = sample(checkpoint, 5, tmp_path / "n.h5", seed=2, batch=2, log=lambda *_: None)
    ds = open_dataset(out)
    assert ds.attrs.source == "neural" and ds.shape == (5, 5, 32, 32)
    assert np.isfinite(ds.rd_db[0, 0]).all() and ds.rd_clean_db is not None
    assert np.all(ds.rd_db[0] >= ds.rd_clean_db[0] - 1e-3)  # noise adds power
    assert ds.attrs.seconds_per_frame > 0
    # boxes from a dataset: the first frame's boxes of each sequence
    out2 = sample(checkpoint, 3, tmp_path / "m.h5", boxes=str(tiny), log=lambda *_: None)
    ds2, src = open_dataset(out2), open_dataset(tiny)
    want = src.frame_boxes(1, 0)[:, Box.CLASS_ID:]
    assert np.array_equal(ds2.frame_boxes(1, 0)[:, Box.CLASS_ID:Box.DOPPLER_HI + 1],
                          want[:, :Box.DOPPLER_HI + 1 - Box.CLASS_ID])


def test_sample_bad_input(checkpoint, tmp_path):
    with pytest.raises(SampleError, match="n must be an integer >= 1"):
        sample(checkpoint, 0, tmp_path / "z.h5")
    (tmp_path / "exists.h5").write_bytes(b"x")
    with pytest.raises(FileExistsError, match="exists"):
        sample(checkpoint, 1, tmp_path / "exists.h5")
    assert cli.main(["sample", "--checkpoint", str(tmp_path / "nope"), "--n", "1", "-o", str(tmp_path / "q.h5")]) == 2
    assert not (tmp_path / "q.h5").exists()
    assert cli.main(["sample", "--checkpoint", str(checkpoint), "--n", "-3", "-o", str(tmp_path / "q.h5")]) == 2
    assert not (tmp_path / "q.h5").exists()


def test_cli_trains_and_samples(tiny, tmp_path):
    rc = cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "run"), "--iterations", "2", "--batch", "2",
                   "--width", "0.25", "--seed", "1"])
    assert rc == 0 and (tmp_path / "run" / "checkpoint" / "config.json").exists()
    rc = cli.main(["sample", "--checkpoint", str(tmp_path / "run" / "checkpoint"), "--n", "2", "-o",
                   str(tmp_path / "s.h5")])
    assert rc == 0 and open_dataset(tmp_path / "s.h5").n_sequences == 2


def test_cli_l1_weight_reaches_the_checkpoint_and_bad_values_are_refused(tiny, tmp_path, capsys):
    """--l1-weight (the paired recipe's L1 against the adversarial term) is stored with
    the run's settings; a negative or non-finite weight is refused before training."""
    rc = cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "run"), "--iterations", "1", "--batch", "2",
                   "--width", "0.25", "--recipe", "paired", "--l1-weight", "25"])
    assert rc == 0
    assert load_config(tmp_path / "run" / "checkpoint")["settings"]["l1_weight"] == 25.0
    for bad in ("-1", "nan", "inf"):
        with pytest.raises(ValueError, match="l1_weight must be a finite number >= 0"):
            TrainSettings(recipe="paired", l1_weight=float(bad))
        assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / f"bad{bad}"), "--iterations", "1",
                         "--l1-weight", bad]) == 2
        # the library names its parameter, the CLI its flag
        assert "error: --l1-weight must be a finite number >= 0" in capsys.readouterr().err
        assert not (tmp_path / f"bad{bad}").exists()


# -------------------------------------------------------------------- evaluate
from neural_gen import evaluate as ev  # noqa: E402
from neural_gen import metrics as nm  # noqa: E402
from neural_gen.metrics import nearest_rms  # noqa: E402


def test_cross_check_metrics_on_maps_with_known_answers():
    """PSNR of a map against itself + 0.1 everywhere: 10 log10(1 / 0.01) = 20 dB; SSIM of a
    map with itself 1; the box energy of a map whose only power is in a box is 1 and
    of one with equal power outside the dilated box 0.5; extents and drift of a line
    that moves one bin per frame."""
    rng = np.random.default_rng(0)
    a = rng.random((32, 32))
    assert ev.psnr_db(a, np.clip(a + 0.1, None, 10)) == pytest.approx(20.0, abs=1e-9)
    assert ev.ssim(a, a) == pytest.approx(1.0)
    floor = -100.0
    x = np.full((32, 32), floor)
    box = np.array([[0, 0, 0, 1, 10, 12, 5, 8]], np.int32)
    x[10:13, 5:9] = -60.0
    assert nm.box_energy_fraction(x, box, floor) == pytest.approx(1.0)
    y = x.copy()
    y[25:28, 20:24] = -60.0  # as much power far outside
    assert nm.box_energy_fraction(y, box, floor) == pytest.approx(0.5)
    assert ev.extents(x, box[0]) == (3, 4)
    from neural_gen.metrics import box_peak_db

    z = x.copy()
    z[14, 10] = -40.0  # 2 bins past the box in Doppler and range: inside the dilated box
    z[16, 12] = -20.0  # 4 bins past: outside
    assert box_peak_db(x, box[0], floor, -30.0) == -60.0
    assert box_peak_db(z, box[0], floor, -30.0) == -40.0
    assert box_peak_db(z, box[0], floor, -45.0) == -45.0  # clipped to the ceiling
    assert box_peak_db(np.full((32, 32), -300.0), box[0], floor, -30.0) == floor  # nothing drawn: the floor
    from neural_gen.metrics import peak_position

    # the box's rows 10..12: its strongest bin at row 11 is halfway, at 10 the first row, 14 (margin) past the last
    w = x.copy()
    w[11, 6] = -50.0
    assert peak_position(w, box[0]) == 0.5 and peak_position(x, box[0]) == 0.0
    assert peak_position(z, box[0]) == 2.0  # row 14: two rows past the box, a box height of 2 rows
    frames = []
    for h in range(5):
        f = np.full((32, 32), floor)
        f[11, 10 + h] = -50.0
        frames.append(ev.range_centroid(f, np.array([0, 0, 0, 1, 10, 12, 9, 11]), floor))
    assert ev.drift_bins_per_frame(frames) == pytest.approx(1.0)
    bank = rng.random((10, 4, 4))
    assert nearest_rms(bank[:3], bank) == pytest.approx(np.zeros(3))


def test_box_energy_by_frame_keeps_each_frame_apart_and_leaves_out_what_has_no_answer():
    """Two sequences of two frames, 20 x 20 maps at the floor but for two 1 mW bins: one
    inside the box, one far outside (0.5), or both inside (1.0). Sequence 1's second
    frame has no box, sequence 0's second frame no power: both left out."""
    floor = -100.0
    maps = np.full((2, 2, 20, 20), -200.0)
    box = np.array([[0, 0, 0, 1, 2, 4, 2, 4]])  # a pedestrian: Doppler rows 2-4, range bins 2-4
    maps[0, 0, 3, 3] = maps[0, 0, 18, 18] = 0.0  # half inside
    maps[1, 0, 3, 3] = maps[1, 0, 4, 4] = 0.0    # all inside
    maps[1, 1, 3, 3] = 0.0                        # power, but no box in that frame
    per = nm.box_energy_by_frame(maps, lambda i, f: box if (i, f) != (1, 1) else box[:0], floor)
    assert len(per) == 2 and sorted(per[0]) == pytest.approx([0.5, 1.0]) and per[1] == []


def test_copying_ratio_tells_copies_from_fainter_maps():
    """The memorisation check's ratio (nearest training frame over nearest of as many
    unseen frames of the same distribution; Meehan et al., AISTATS 2020): copies of
    training frames score 0; unseen draws of the distribution ~1; the same draws at
    half amplitude ~1 as well, although their distance to the nearest training frame
    drops by half (what the plain nearest-neighbour distance cannot tell from copying);
    a map's own sequence is left out of the held-out bank."""
    from neural_gen.metrics import copying_ratio

    rng = np.random.default_rng(0)
    dist = lambda n: rng.standard_normal((n, 4, 4))  # noqa: E731
    train = [dist(300) for _ in range(4)]
    held = dist(301)
    group = np.arange(301)  # each frame its own sequence: 300 left after the exclusion
    copies = copying_ratio(train[0][:50], np.full(50, -1), train, held[:300], group[:300])
    assert copies.shape == (50, 4) and copies[:, 0] == pytest.approx(np.zeros(50), abs=1e-6)  # the draw that holds them
    assert np.all(copies[:, 1:] > 0.3)
    fresh = dist(400)
    ratio = copying_ratio(fresh, np.full(400, -1), train, held[:300], group[:300])
    assert np.median(ratio) == pytest.approx(1.0, abs=0.05)
    faint = copying_ratio(0.5 * fresh, np.full(400, -1), train, held[:300], group[:300])
    assert np.median(faint) == pytest.approx(1.0, abs=0.05)
    assert np.median(nearest_rms(0.5 * fresh, train[0])) < 0.8 * np.median(nearest_rms(fresh, train[0]))
    own = copying_ratio(held[:10], group[:10], train, held, group)  # not 0: own frame left out
    assert np.all(own > 0.3)
    with pytest.raises(ValueError, match="unequal size"):
        copying_ratio(fresh[:3], np.full(3, -1), train, held, group)


def test_copying_banks_hold_whole_sequences_of_equal_size():
    """The banks the copying ratio needs (used by neural-gen evaluate and compare report):
    S held-out sequences of F frames, and training draws of S - 1 whole sequences each,
    so that every bank holds (S - 1) F frames once a map's own sequence is left out;
    each frame's group is its held-out sequence; draws without replacement; refusals
    for too few sequences and a reader that returns the wrong shape."""
    from neural_gen.metrics import copying_banks, copying_ratio

    rng = np.random.default_rng(3)
    s_, f_, n_train = 5, 3, 12
    held = rng.standard_normal((s_, f_, 4, 4))
    train = rng.standard_normal((n_train, f_, 4, 4))
    picked = []

    def read(pick):
        picked.append(pick)
        return train[pick]

    banks, bank, group = copying_banks(held, n_train, read, draws=6, rng=np.random.default_rng(0))
    assert len(banks) == 6 and all(b.shape == ((s_ - 1) * f_, 4, 4) for b in banks)
    assert bank.shape == (s_ * f_, 4, 4) and np.array_equal(bank[f_ * 2 + 1], held[2, 1])
    assert np.array_equal(group, np.repeat(np.arange(s_), f_))
    for pick, b in zip(picked, banks):
        assert len(set(pick.tolist())) == s_ - 1 and np.all(np.diff(pick) > 0)  # whole, distinct, sorted
        assert np.array_equal(b[f_:2 * f_], train[pick[1]])
    assert len({tuple(p) for p in picked}) > 1  # the draws differ
    ratio = copying_ratio(bank[:4], group[:4], banks, bank, group)  # equal sizes: accepted
    assert ratio.shape == (4, 6) and np.all(np.isfinite(ratio))
    with pytest.raises(ValueError, match=">= 2 held-out"):
        copying_banks(held[:1], n_train, read, draws=1, rng=rng)
    with pytest.raises(ValueError, match="training sequences"):
        copying_banks(held, s_ - 2, read, draws=1, rng=rng)
    with pytest.raises(ValueError, match="read_train gave"):
        copying_banks(held, n_train, lambda pick: train[pick][:, :2], draws=1, rng=rng)
    with pytest.raises(ValueError, match="sequences, frames"):
        copying_banks(held[0], n_train, read, draws=1, rng=rng)


def test_evaluate_writes_its_report(checkpoint, tiny, tmp_path):
    r = ev.evaluate([checkpoint], tiny, tmp_path / "ev", train=tiny, log=lambda *_: None)
    (res,) = r.values()
    assert len(res["psnr_db"]) == 5 and len(res["ssim"]) == 5 and "memorisation" in res
    lo, hi = res["dynamic_range"]["floor_db"], res["dynamic_range"]["ceiling_db"]
    for e in res["extent_ratio"].values():  # a difference of two levels within the range
        assert abs(e["peak_db_difference"]) <= hi - lo
    text = (tmp_path / "ev" / "report.md").read_text()
    assert "PSNR (dB)" in text and "[" in text and list((tmp_path / "ev").glob("examples_*.png"))
    with pytest.raises(FileExistsError):
        ev.evaluate([checkpoint], tiny, tmp_path / "ev")


def test_evaluate_puts_checkpoints_side_by_side(checkpoint, tiny, tmp_path):
    """Several checkpoints (the recipes and widths compared): one row each in the
    report's first table, holding the numbers of its metrics.json entry."""
    import shutil

    other = tmp_path / "other" / "checkpoint"
    shutil.copytree(checkpoint, other)
    r = ev.evaluate([checkpoint, other], tiny, tmp_path / "ev", log=lambda *_: None)
    assert len(r) == 2
    table = [ln for ln in (tmp_path / "ev" / "report.md").read_text().splitlines() if ln.startswith("| ")]
    head, rows = table[0], [ln for ln in table[1:] if ln.split(" | ")[1] in ("paper", "paired")]
    assert "recipe" in head and "width" in head and len(rows) == 2
    for ln, res in zip(rows, r.values()):
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert cells[1] == res["recipe"] and float(cells[2]) == res["width"]
        assert int(cells[3]) == res["iterations_total"] == res["iteration"]
        assert cells[5] == f"{res['psnr_db'][0]:.2f} / {res['psnr_db'][-1]:.2f}"
        assert cells[7] == (f"{res['box_energy_generated']:.3f} / "
                            f"{res['box_energy_generated_by_horizon'][-1]:.3f}")
        # frame t's box energy is the first of the per-horizon ones; the simulator's own
        # maps keep (almost) all their power in their own boxes at every horizon
        assert res["box_energy_generated_by_horizon"][0] == pytest.approx(res["box_energy_generated"])
        assert len(res["box_energy_simulated_by_horizon"]) == len(res["psnr_db"])
        assert min(res["box_energy_simulated_by_horizon"]) > 0.9
    assert rows[0].split(" | ")[0] == "| " + Path(checkpoint).parent.name and rows[1].startswith("| other |")


def test_init_starts_from_a_pretrained_checkpoint(checkpoint, tiny, tmp_path):
    """--init (pretrain on the simulator, fine-tune elsewhere): the new run starts from
    the checkpoint's weights and dynamic range, with fresh optimisers."""
    tr = Trainer([tiny], tmp_path / "ft", TrainSettings(recipe="paper", iterations=1, **SMALL), init=checkpoint,
                 log=lambda *_: None)
    g = Generator(map_size=32, width=0.25)
    load_weights(checkpoint, "generator", g)
    assert all(torch.equal(v, tr.G.state_dict()[k]) for k, v in g.state_dict().items())
    assert tr.source.dynamic_range.to_dict() == load_config(checkpoint)["dynamic_range"]
    assert tr.iteration == 0


def test_init_refuses_networks_built_unlike_the_checkpoints(checkpoint, tiny, tmp_path, capsys):
    """A fine-tune loads every network's weights, so width and recipe must be the
    checkpoint's: a clear error naming the setting (was a state-dict size mismatch)."""
    other = {**SMALL, "width": 0.5}
    with pytest.raises(CheckpointError, match=r"init: the checkpoint's networks were made with width = 0.25, "
                                              r"not 0.5: fine-tune with the same width"):
        Trainer([tiny], tmp_path / "w", TrainSettings(recipe="paper", iterations=1, **other), init=checkpoint,
                log=lambda *_: None)
    with pytest.raises(CheckpointError, match="made with recipe = 'paper', not 'paired'"):
        Trainer([tiny], tmp_path / "r", TrainSettings(recipe="paired", iterations=1, **SMALL), init=checkpoint,
                log=lambda *_: None)
    assert not (tmp_path / "w").exists() or not any((tmp_path / "w").iterdir())
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "c"), "--width", "0.5",
                     "--init", str(checkpoint), "--iterations", "1"]) == 2
    assert "--init: the checkpoint's networks were made with width = 0.25, not 0.5" in capsys.readouterr().err


def test_init_may_change_the_conditioning_for_one_of_as_many_channels(checkpoint, tiny, tmp_path):
    """class -> centre (the same two channels and signs, the body's place added) fits the
    same weights, and the lineage says what the weights were trained on; the paper
    conditioning's one channel does not fit a two-channel one: refused by name."""
    with pytest.raises(CheckpointError, match=r"take the 'paper' conditioning \(1 channel\), not 'centre' \(2\)"):
        Trainer([tiny], tmp_path / "x", TrainSettings(recipe="paper", conditioning="centre", iterations=1, **SMALL),
                init=checkpoint, log=lambda *_: None)
    base = tmp_path / "class"
    Trainer([tiny], base, TrainSettings(recipe="paired", conditioning="class", iterations=1, **SMALL),
            log=lambda *_: None).run()
    ft = tmp_path / "centre"
    tr = Trainer([tiny], ft, TrainSettings(recipe="paired", conditioning="centre", iterations=1, **SMALL),
                 init=base / "checkpoint", log=lambda *_: None)
    g = Generator(map_size=32, width=0.25, in_channels=2)
    load_weights(base / "checkpoint", "generator", g)
    assert all(torch.equal(v, tr.G.state_dict()[k]) for k, v in g.state_dict().items())
    tr.run()
    cfg = load_config(ft / "checkpoint")
    assert cfg["conditioning"] == "centre" and cfg["init"]["conditioning"] == "class"
    # the command line keeps the checkpoint's conditioning unless told otherwise
    assert cli.main(["train", "--data", str(tiny), "--out", str(tmp_path / "cli"), "--recipe", "paired", "--width",
                     "0.25", "--batch", "4", "--iterations", "1", "--init", str(ft / "checkpoint")]) == 0
    assert load_config(tmp_path / "cli" / "checkpoint")["conditioning"] == "centre"
    # ... and a resumed run its own (here a class run resumed without the flag)
    assert cli.main(["train", "--data", str(tiny), "--out", str(base), "--recipe", "paired", "--width", "0.25",
                     "--batch", "4", "--iterations", "2", "--seed", "3", "--resume"]) == 0
    assert load_config(base / "checkpoint")["conditioning"] == "class"
    # the same in the Python API: a fine-tune of the class run, no conditioning given, stays class
    keep = Trainer([tiny], tmp_path / "keep", TrainSettings(recipe="paired", iterations=1, **SMALL),
                   init=base / "checkpoint", log=lambda *_: None)
    assert keep.s.conditioning == keep.pairs.conditioning == "class" and keep.G.in_channels == 2
    # a new run takes its recipe's: centre for paired (the shipped checkpoint's), paper for paper
    assert TrainSettings(recipe="paired").resolved().conditioning == "centre"
    assert TrainSettings(recipe="paper").resolved().conditioning == "paper"
    assert Trainer([tiny], tmp_path / "new", TrainSettings(recipe="paired", iterations=1, **SMALL),
                   log=lambda *_: None).s.conditioning == "centre"
    lit = np.concatenate([np.abs(c[c != 0]) for c, _ in (tr.pairs.item(i, np.random.default_rng(i)) for i in range(4))])
    assert len(lit) and lit.max() <= 1 and CENTRE_EDGE < lit.min() < 1  # the run's box maps are centre maps


def test_a_fine_tune_states_the_whole_cost_of_its_chain(checkpoint, tiny, tmp_path):
    """A run started with --init adds its pretrained checkpoint's iterations and training
    seconds to its own (totals that `evaluate` and `sample` report), names where it came
    from, and keeps that lineage when it is resumed."""
    base = load_config(checkpoint)
    ft = tmp_path / "ft"
    Trainer([tiny], ft, TrainSettings(recipe="paper", iterations=2, **SMALL), init=checkpoint,
            log=lambda *_: None).run()
    cfg = load_config(ft / "checkpoint")
    assert cfg["iteration"] == 2 and cfg["init"]["iterations"] == base["iteration"] == 2
    assert cfg["total_iterations"] == 4
    assert cfg["total_train_seconds"] == pytest.approx(cfg["train_seconds"] + base["train_seconds"])
    assert cfg["init"]["checkpoint"] == str(checkpoint) and base["init"] is None
    Trainer([tiny], ft, TrainSettings(recipe="paper", iterations=3, **SMALL), resume=True, log=lambda *_: None).run()
    again = load_config(ft / "checkpoint")
    assert again["init"] == cfg["init"] and again["total_iterations"] == 5
    # a second fine-tune counts the whole chain
    Trainer([tiny], tmp_path / "ft2", TrainSettings(recipe="paper", iterations=1, **SMALL), init=ft / "checkpoint",
            log=lambda *_: None).run()
    assert load_config(tmp_path / "ft2" / "checkpoint")["total_iterations"] == 6


def test_the_predictor_alone_fine_tunes_on_its_generators_frames(checkpoint, tiny, tmp_path, monkeypatch):
    """--train predictor: the generator and discriminator keep their pretrained weights,
    only the predictor learns; with --predictor-on-generated 1 every predictor input is
    the generator's frame (eval mode, as sample() makes it) for the window's boxes, and
    a resumed run takes the same steps."""
    s = dict(recipe="paper", train="predictor", predictor_on_generated=1.0, **{**SMALL, "checkpoint_every": 2})
    inputs = []
    tr = Trainer([tiny], tmp_path / "p", TrainSettings(iterations=4, **s), init=checkpoint, log=lambda *_: None)
    forward = tr.P.forward

    def spy(x, *a, **kw):
        if tr.P.training:
            inputs.append(x.detach().clone())
        return forward(x, *a, **kw)

    monkeypatch.setattr(tr.P, "forward", spy)
    before = {n: {k: v.clone() for k, v in net.state_dict().items()} for n, net in tr.networks.items()}
    tr.run()
    for name in ("generator", "discriminator"):
        assert all(torch.equal(v, tr.networks[name].state_dict()[k]) for k, v in before[name].items()), name
    assert not all(torch.equal(v, tr.P.state_dict()[k]) for k, v in before["predictor"].items())
    a = np.asarray(tr.losses)
    assert np.isnan(a[:, :3]).all() and np.isfinite(a[:, 3]).all()
    # the inputs of the last step: what the (frozen, eval-mode) generator draws for its boxes
    rng = np.random.default_rng([SMALL["seed"], 3])
    _, _, cond = tr._batch(tr.seqs, rng, with_boxes=True)
    tr.G.eval()
    with torch.no_grad():
        want = (tr.G(cond) + 1) / 2
    assert torch.allclose(inputs[-1], want)
    # resumed: the same predictor to the last bit
    b = Trainer([tiny], tmp_path / "b", TrainSettings(iterations=2, **s), init=checkpoint, log=lambda *_: None)
    b.run()
    b2 = Trainer([tiny], tmp_path / "b", TrainSettings(iterations=4, **s), resume=True, log=lambda *_: None)
    b2.run()
    assert all(torch.equal(v, b2.P.state_dict()[k]) for k, v in tr.P.state_dict().items())
    assert load_config(tmp_path / "p" / "checkpoint")["settings"]["train"] == "predictor"


def test_predictor_windows_carry_the_box_map_of_their_first_frame(tiny):
    """with_boxes: frame t's box map, mirrored with the window, the same map as the
    generator's pairs give for that frame; the other outputs and the draws unchanged."""
    src = MapSource([tiny])
    seqs = PredictorSequences(src, frames_out=5, mirror=True, conditioning="class")
    pairs = GeneratorPairs(src, conditioning="class", mirror=True)
    seen = set()
    for i in range(len(seqs)):
        for seed in range(6):
            x, y = seqs.item(i, np.random.default_rng(seed))
            x2, y2, cond = seqs.item(i, np.random.default_rng(seed), with_boxes=True)
            assert np.array_equal(x, x2) and np.array_equal(y, y2)
            j = next(n for n, w in enumerate(src.frames) if tuple(w) == tuple(seqs.windows[i]))
            seen.add(not np.array_equal(y[0], src.dynamic_range.to_unit(src.clean_db(*seqs.windows[i]))))
            # combine off, the pair's first draw is its mirroring too
            c_pair, t = pairs.item(j, np.random.default_rng(seed))
            assert np.allclose((t[0] + 1) / 2, y[0], atol=1e-6) and np.array_equal(cond, c_pair)
    assert seen == {True, False}


def test_train_and_predictor_on_generated_are_checked(tiny, tmp_path):
    with pytest.raises(ValueError, match="train must be one of all, predictor, got 'gan'"):
        TrainSettings(train="gan")
    for bad in (-0.1, 1.5, True, "x"):
        with pytest.raises(ValueError, match="predictor_on_generated must be a probability"):
            TrainSettings(predictor_on_generated=bad)
    with pytest.raises(ValueError, match="train: 'predictor' .* give init"):
        Trainer([tiny], tmp_path / "r", TrainSettings(train="predictor", iterations=1, **SMALL))


def test_a_box_file_without_boxes_is_refused(checkpoint, tmp_path):
    scene = fs.scene_from_dict({"radar": TINY_RADAR, "frames": 2, "targets": [], "fidelity": "rd-direct"})
    empty = fs.render_to_file(scene, tmp_path / "empty.h5")
    with pytest.raises(SampleError, match="no boxes"):
        sample(checkpoint, 2, tmp_path / "o.h5", boxes=str(empty), log=lambda *_: None)
    assert not (tmp_path / "o.h5").exists()


def test_the_shipped_checkpoint_samples_on_a_fresh_install(tmp_path):
    """`neural-gen sample --n N -o OUT` with nothing else: the packaged checkpoint
    (safetensors + JSON only) loads and writes a dataset the reader accepts."""
    from neural_gen.checkpoint import default_checkpoint

    ck = default_checkpoint()
    assert sorted(p.name for p in ck.iterdir()) == ["config.json", "discriminator.safetensors",
                                                    "generator.safetensors"]
    assert load_config(ck)["architecture"] == "frames"  # every frame from its own boxes (0.8)
    assert cli.main(["sample", "--n", "2", "-o", str(tmp_path / "x.h5"), "--batch", "2"]) == 0
    ds = open_dataset(tmp_path / "x.h5")
    assert ds.shape == (2, 5, 128, 128) and ds.attrs.source == "neural"


def test_box_directions_read_each_boxs_own_target():
    """+1 away, -1 towards, from the sign of the box's own target's radial velocity (a
    slow walker moving away at 0.5 m/s is away; a radial velocity of exactly 0 counts as
    away, as documented)."""
    from fmcw_sim.boxes import Truth

    from neural_gen.conditioning import box_directions

    targets = np.zeros((2, 6))
    targets[:, Truth.TARGET] = [0, 1]
    targets[:, Truth.RADIAL_VELOCITY_MPS] = [0.5, -3.0]
    boxes = np.zeros((3, 8), np.int32)
    boxes[:, Box.TARGET] = [1, 0, 1]
    assert box_directions(boxes, targets).tolist() == [-1.0, 1.0, -1.0]
    targets[:, Truth.RADIAL_VELOCITY_MPS] = [0.0, -0.0]  # at rest (a tangential crossing): away, both zeros
    assert box_directions(boxes, targets).tolist() == [1.0, 1.0, 1.0]
    assert mirror_boxes(np.zeros((0, 8), np.int32), 32).shape == (0, 8)


def test_augmentations_are_reproducible_and_off_unless_asked(tiny):
    """An item is drawn from (seed, index, epoch): asking twice gives the same pair. With
    mirror off (the default) a sequence is the stored one, never its velocity mirror."""
    src = MapSource([tiny])
    pairs = GeneratorPairs(src, conditioning="class", mirror=True, combine=0.5, seed=4)
    for i in (0, 3, 7):
        a, b = pairs[i], pairs[i]
        assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1])
    seqs = PredictorSequences(src)
    assert seqs.mirror is False and GeneratorPairs(src).mirror is False
    k, s, f = seqs.windows[1]
    stored = src.dynamic_range.to_unit(np.stack([src.clean_db(k, s, f + j) for j in range(5)])).astype(np.float32)
    for seed in range(8):
        x, y = seqs.item(1, np.random.default_rng(seed))
        np.testing.assert_array_equal(y, stored)


def test_a_dataset_without_clean_maps_is_refused_for_training(tmp_path):
    """Measured maps (import-adc) carry no clean maps: the generator cannot learn from them."""
    from test_empty_map_noise import write_empty

    write_empty(tmp_path / "measured.h5")
    with pytest.raises(DataError, match="the generator learns clean maps"):
        MapSource([tmp_path / "measured.h5"])


def test_version_prints_the_package_version(capsys):
    import neural_gen

    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"neural-gen {neural_gen.__version__}"


def test_library_errors_name_parameters_and_the_cli_names_its_flags():
    """Library errors lead with the parameter (``recipe must be ...``); ``neural-gen``
    shows the command's flag for it, and leaves other messages alone."""
    with pytest.raises(ValueError, match="recipe must be one of paper, paired, got 'gan'"):
        TrainSettings(recipe="gan")
    assert cli.in_flag_terms("train", "recipe must be one of paper, paired, got 'gan'") == \
        "--recipe must be one of paper, paired, got 'gan'"
    assert cli.in_flag_terms("evaluate", "heldout: x.h5 holds no clean maps") == "--data: x.h5 holds no clean maps"
    assert cli.in_flag_terms("sample", "out: x.h5 exists") == "-o: x.h5 exists"
    assert cli.in_flag_terms("sample", "maps must be square") == "maps must be square"
    assert cli.in_flag_terms("train", "l1_weight must be >= 0") == "--l1-weight must be >= 0"
