"""neural_gen learning from labelled maps without clean twins (the paper's pipeline: a
denoiser trained on the simulator's pairs makes the clean targets), and the noise step's
sources beyond the paper's 50 empty maps (a labelled set's object-free bins, drawn front
ends). Tiny 32 x 32 maps."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import require_module

torch = require_module("torch", "a dependency of neural_gen")

import fmcw_sim as fs  # noqa: E402
from fmcw_sim.boxes import Box  # noqa: E402
from fmcw_sim.dataset import DatasetAttrs, DatasetReader, DatasetWriter, open_dataset  # noqa: E402
from fmcw_sim.db import MAP_FLOOR_DB, DynamicRange  # noqa: E402
from neural_gen import cli  # noqa: E402
from neural_gen.checkpoint import CheckpointError, load_config  # noqa: E402
from neural_gen.data import DataError  # noqa: E402
from neural_gen.denoiser import (Denoiser, DenoiserSettings, denoise_dataset, load_denoiser,  # noqa: E402
                                 save_denoiser, train_on_dataset)
from neural_gen.sample import SampleError, masked_pixel_noise, object_free_maps, sample  # noqa: E402
from neural_gen.train import Trainer, TrainSettings  # noqa: E402

TINY_RADAR = {"preset": "tef810x-paper", "position_m": [0, 0, 1], "samples_per_chirp": 64,
              "sample_rate_hz": 640000.0, "chirps_per_frame": 32, "range_bins": 32}
TINY = {"radar": TINY_RADAR, "frames": 5, "n_sequences": 4, "seed": 5, "objects": {"min": 1, "max": 2},
        "class_mix": {"pedestrian": 0.5, "cyclist": 0.5}, "start_range_m": {"uniform": [1.5, 2.8]},
        "azimuth_deg": {"uniform": [-10.0, 10.0]}, "heading": {"towards": 0.5, "spread_deg": 10.0},
        "fidelity": "rd-direct", "noise": {"thermal": True}}
SMALL = dict(recipe="paired", architecture="sequence", width=0.25, batch=4, checkpoint_every=1000,
             preview_every=1000, seed=3)
RANGE = DynamicRange(-150.0, -90.0)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return fs.render_dataset_to_file(fs.dataset_config_from_dict(TINY), tmp_path_factory.mktemp("meas") / "tiny.h5")


@pytest.fixture(scope="module")
def checkpoint(tiny, tmp_path_factory):
    """A one-iteration sequence checkpoint of the tiny maps (what sampling needs)."""
    run = tmp_path_factory.mktemp("measck") / "run"
    Trainer([tiny], run, TrainSettings(iterations=1, **SMALL), log=lambda *_: None).run()
    return run / "checkpoint"


def constant_denoiser(directory: Path, unit: float) -> Path:
    """A denoiser with a known answer: every weight 0, the fusing bias logit(unit), so that
    it maps any frame to ``unit`` in every bin."""
    net = Denoiser(0.25)
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.fuse.bias.fill_(float(np.log(unit / (1 - unit))))
    return save_denoiser(directory, net, {"width": 0.25, "dynamic_range": RANGE.to_dict(), "map_shape": [32, 32],
                                          "power_unit": "dBm"})


def measured_copy(src: Path, out: Path) -> Path:
    """``src`` as a measured import holds it: noisy maps, boxes and truths, no clean maps."""
    r = open_dataset(src)
    attrs = DatasetAttrs(source="measured", radar=r.attrs.radar, generator="test import", backend="measured",
                         fidelity="measured", power_unit=r.attrs.power_unit)
    with DatasetWriter(out, attrs, r.shape, with_clean=False, resume=False) as w:
        for s in range(r.n_sequences):
            for f in range(r.n_frames):
                w.write_frame(s, f, np.asarray(r.rd_db[s, f]), boxes=r.frame_boxes(s, f),
                              targets=r.frame_targets(s, f))
        return w.commit()


@pytest.fixture
def never_read_clean(monkeypatch):
    """Fail on any read of the clean maps of the files put in the returned set."""
    guarded: set[Path] = set()
    read = DatasetReader._read

    def guard(self, name, index):
        if name == "rd_clean_db" and Path(self.path).resolve() in guarded:
            raise AssertionError(f"the clean maps of {self.path} were read")
        return read(self, name, index)

    monkeypatch.setattr(DatasetReader, "_read", guard)
    return guarded


def test_denoised_targets_are_the_denoisers_output_and_the_sets_clean_maps_are_never_read(
        tiny, tmp_path, never_read_clean):
    """A set told to be measured (it has clean maps: they are hidden) is learnt from the
    denoiser's output: with a denoiser that answers 0.5 everywhere, every target bin of the
    generator is the range's middle, and the noisy maps, boxes and truths are the set's."""
    den = constant_denoiser(tmp_path / "den", 0.5)
    never_read_clean.add(Path(tiny).resolve())
    tr = Trainer([], tmp_path / "run", TrainSettings(iterations=1, **SMALL), measured=[tiny], denoiser=den,
                 log=lambda *_: None)
    (target,) = tr.source.paths
    assert target.parent == tmp_path / "run" / "targets"
    src, got = open_dataset(tiny), open_dataset(target)
    assert np.allclose(got.rd_clean_db[...], RANGE.from_unit(0.5))
    assert np.array_equal(got.rd_db[...], src.rd_db[...]) and np.array_equal(got.boxes, src.boxes)
    assert np.array_equal(got.targets, src.targets) and got.attrs.extra["denoised_from"] == "tiny.h5"
    _, t = tr.pairs.item(0, np.random.default_rng(0))
    assert np.allclose(t, 2 * tr.source.dynamic_range.to_unit(RANGE.from_unit(0.5)) - 1)
    tr.run()
    cfg = load_config(tmp_path / "run" / "checkpoint")
    assert cfg["measured"] == ["tiny.h5"] and cfg["denoiser"] == str(den)
    # a denoiser that finds nothing: bins under its first 8-bit step read as the simulator's empty bins
    low = denoise_dataset(constant_denoiser(tmp_path / "low", 1e-4), tiny, tmp_path / "low.h5", log=lambda *_: None)
    assert np.all(open_dataset(low).rd_clean_db[...] == MAP_FLOOR_DB)


def test_a_set_without_clean_maps_needs_a_denoiser_and_a_resumed_run_reuses_its_targets(tiny, tmp_path, capsys):
    meas = measured_copy(tiny, tmp_path / "measured.h5")
    with pytest.raises(DataError, match="denoiser: measured.h5 has no clean maps to learn from"):
        Trainer([meas], tmp_path / "a", TrainSettings(iterations=1, **SMALL), log=lambda *_: None)
    assert cli.main(["train", "--data", str(meas), "--out", str(tmp_path / "c"), "--recipe", "paired",
                     "--iterations", "1"]) == 2
    assert "--denoiser: measured.h5 has no clean maps" in capsys.readouterr().err
    den = constant_denoiser(tmp_path / "den", 0.3)
    lines = []
    s = {**SMALL, "checkpoint_every": 1, "width": 0.125}
    Trainer([meas], tmp_path / "r", TrainSettings(iterations=1, **s), denoiser=den, log=lines.append).run()
    Trainer([meas], tmp_path / "r", TrainSettings(iterations=2, **s), denoiser=den, resume=True,
            log=lines.append).run()
    assert any("reusing the denoised targets" in ln for ln in lines)
    assert load_config(tmp_path / "r" / "checkpoint")["iteration"] == 2


def test_a_denoiser_trained_on_the_simulators_pairs_round_trips_as_data(tiny, tmp_path):
    """train-denoiser: safetensors + JSON; the loaded network gives the saved one's output;
    a pickle in its place is refused; the CLI writes the same folder."""
    out = train_on_dataset([tiny], tmp_path / "den", DenoiserSettings(epochs=1, width=0.25), seed=0,
                           log=lambda *_: None)
    net, cfg, dr = load_denoiser(out)
    assert cfg["map_shape"] == [32, 32] and cfg["data"] == ["tiny.h5"] and dr.span_db == 60.0
    again, _, _ = load_denoiser(out)
    x = torch.rand(2, 3, 32, 32)
    with torch.no_grad():
        assert torch.equal(net(x), again(x))
    bad = Path(shutil.copytree(out, tmp_path / "bad"))
    torch.save({"w": torch.zeros(1)}, bad / "denoiser.safetensors")
    with pytest.raises(CheckpointError, match="pickle"):
        load_denoiser(bad)
    with pytest.raises(CheckpointError, match="no config.json"):
        load_denoiser(tmp_path / "nowhere")
    assert cli.main(["train-denoiser", "--data", str(tiny), "-o", str(tmp_path / "cli"), "--epochs", "1",
                     "--width", "0.25"]) == 0
    assert (tmp_path / "cli" / "denoiser.safetensors").is_file()


def test_compares_detector_and_the_generators_targets_share_one_denoiser():
    import compare.detector as det
    import neural_gen.denoiser as nd

    assert det.Denoiser is nd.Denoiser and det.train_denoiser is nd.train_denoiser and det.denoise is nd.denoise


def test_object_free_noise_takes_each_bin_from_a_map_where_it_is_free():
    """Map k holds k everywhere; bin (0, 0) is free only in map 3, bin (1, 1) in none (it is
    drawn from any map), the others in maps 0-2."""
    maps = np.stack([np.full((2, 3), float(k)) for k in range(4)])
    free = np.zeros((4, 2, 3), bool)
    free[:3] = True
    free[:, 0, 0] = [False, False, False, True]
    free[:, 1, 1] = False
    for seed in range(20):
        x = masked_pixel_noise(maps, free, np.random.default_rng(seed))
        assert x[0, 0] == 3.0 and 0.0 <= x[1, 1] <= 3.0
        others = np.delete(x.ravel(), [0, 4])
        assert set(others.tolist()) <= {0.0, 1.0, 2.0}


def test_sampling_draws_noise_from_a_labelled_sets_object_free_bins(tiny, checkpoint, tmp_path, never_read_clean):
    never_read_clean.add(Path(tiny).resolve())  # from here on, tiny is a measured set
    groups = object_free_maps(tiny, (32, 32), "dBm")
    r = open_dataset(tiny)
    maps, free = groups[1]
    b = r.frame_boxes(1, 0)[0]
    assert not free[0, b[Box.DOPPLER_LO], b[Box.RANGE_LO]] and free.mean() > 0.5
    out = sample(checkpoint, 3, tmp_path / "n.h5", noise=f"object-free:{tiny}", noise_per="sequence",
                 log=lambda *_: None)
    ds = open_dataset(out)
    assert ds.attrs.extra["noise"] == "object-free:tiny.h5" and ds.attrs.extra["noise_groups"] == 4
    # every noisy bin is the clean bin plus (in power) a bin of the noise set's own maps
    assert np.all(ds.rd_db[...] >= ds.rd_clean_db[...] - 1e-3)


def test_the_scene_step_takes_a_noisy_bin_and_its_clean_twin_from_the_same_map():
    """scene: map k's noisy bins hold k + 10 dB, its clean bins k; bin (0, 0) is free only
    in map 3. On a generated frame far below both, every noisy bin is 10 dB over its
    clean bin (the same map drawn for both), the noisy bins come from maps 0-3 alone, and
    bin (0, 0) from map 3."""
    from fmcw_sim.db import MAP_FLOOR_DB

    from neural_gen.sample import NoiseGroup, noisy_and_clean

    maps = np.stack([np.full((4, 5), 10.0 * k + 10.0) for k in range(4)]).astype(np.float32)
    background = maps - 10.0
    free = np.ones(maps.shape, bool)
    free[:3, 0, 0] = False
    gen = np.full((4, 5), MAP_FLOOR_DB, np.float32)
    seen = set()
    for seed in range(30):
        noisy, clean = noisy_and_clean(gen, NoiseGroup(maps, free, background), np.random.default_rng(seed))
        np.testing.assert_allclose(noisy - clean, 10.0, atol=1e-3)
        assert noisy[0, 0] == pytest.approx(40.0, abs=1e-3)
        seen |= set(np.round(clean.ravel(), 3).tolist())
    assert seen == {0.0, 10.0, 20.0, 30.0}
    # without a background the clean map is the generator's, the noise drawn as before
    n0, c0 = noisy_and_clean(gen, NoiseGroup(maps, free), np.random.default_rng(1))
    assert c0 is gen and np.array_equal(n0, masked_pixel_noise(maps, free, np.random.default_rng(1)).clip(min=gen))


def test_sampling_takes_a_labelled_sets_scene_into_both_maps(tiny, checkpoint, tmp_path, capsys, never_read_clean):
    """neural-gen denoise makes a measured set's scene (its clean maps never read: here a
    denoiser that answers the range's middle, -120 dBm, everywhere); sample(noise="scene:")
    draws the same bins as noise="object-free:" of that set (the same seed: the same
    noisy maps) and puts the scene's bins into the clean maps beside the generator's:
    each clean bin is the object-free sample's plus -120 dBm, in power. A set without
    clean maps is refused by name."""
    den = constant_denoiser(tmp_path / "den", 0.5)
    never_read_clean.add(Path(tiny).resolve())  # from here on, tiny is a measured set
    scene = tmp_path / "tiny.denoised.h5"
    assert cli.main(["denoise", "--denoiser", str(den), "--data", str(tiny), "-o", str(scene)]) == 0
    assert cli.main(["denoise", "--denoiser", str(den), "--data", str(tiny), "-o", str(scene)]) == 2
    assert "-o: " in capsys.readouterr().err  # no overwrite unless asked
    (tmp_path / "bad.h5").write_text("not a dataset")
    assert cli.main(["denoise", "--denoiser", str(den), "--data", str(tmp_path / "bad.h5"), "-o",
                     str(tmp_path / "bad.denoised.h5")]) == 2
    assert "--data: " in capsys.readouterr().err and not (tmp_path / "bad.denoised.h5").exists()
    measured = measured_copy(tiny, tmp_path / "measured.h5")
    kw = dict(noise_per="sequence", seed=2, log=lambda *_: None)
    a = open_dataset(sample(checkpoint, 4, tmp_path / "scene.h5", noise=f"scene:{scene}", **kw))
    b = open_dataset(sample(checkpoint, 4, tmp_path / "free.h5", noise=f"object-free:{measured}", **kw))
    assert a.attrs.extra["noise"] == "scene:tiny.denoised.h5" and a.attrs.extra["noise_groups"] == 4
    np.testing.assert_array_equal(a.rd_db[...], b.rd_db[...])
    np.testing.assert_allclose(a.rd_clean_db[...], fs.add_map_noise(b.rd_clean_db[...], RANGE.from_unit(0.5)),
                               atol=1e-4)
    measured = measured_copy(tiny, tmp_path / "measured.h5")
    with pytest.raises(SampleError, match=r"noise: scene:measured.h5 holds no clean maps"):
        sample(checkpoint, 1, tmp_path / "m.h5", noise=f"scene:{measured}", log=lambda *_: None)


def test_drawn_streets_put_their_static_scene_into_the_clean_maps_too(checkpoint, tmp_path):
    """front-ends:CONFIG of a config that draws streets (walls, cars, ground): the empty
    draws' clean maps hold the street's static returns (free space's are empty), and a
    sampled clean map is the generator's with them added: never below the free-space
    sample of the same seed (the same generated frames), and above it at zero Doppler."""
    import yaml

    import neural_gen.sample as ns
    from compare import defaults

    env = defaults.config("fast-streets", 2)["environment"]  # one wall within the tiny radar's reach
    env["walls"].update(count={"min": 1, "max": 1}, distance_m={"uniform": [1.5, 2.5]}, along_m={"uniform": [0, 1]})
    (tmp_path / "st.yaml").write_text(yaml.safe_dump({**TINY, "n_sequences": 2, "environment": env}))
    (tmp_path / "fs.yaml").write_text(yaml.safe_dump({**TINY, "n_sequences": 2}))
    radar = fs.radar_from_dict(load_config(checkpoint)["radar"])
    groups = ns.noise_groups(f"front-ends:{tmp_path / 'st.yaml'}", radar, (32, 32), "dBm", draws=3)
    zd = 16  # the zero-Doppler row of 32 (the axis is centred)
    assert all(g.background[:, zd].max() > np.median(g.maps) + 20.0 for g in groups)  # the wall, over the floor
    kw = dict(noise_draws=3, seed=4, log=lambda *_: None)
    a = open_dataset(sample(checkpoint, 3, tmp_path / "a.h5", noise=f"front-ends:{tmp_path / 'st.yaml'}", **kw))
    b = open_dataset(sample(checkpoint, 3, tmp_path / "b.h5", noise=f"front-ends:{tmp_path / 'fs.yaml'}", **kw))
    assert abs(float(a.velocity_mps[zd])) < 1e-6
    more = np.asarray(a.rd_clean_db[...]) - np.asarray(b.rd_clean_db[...])
    assert more.min() > -1e-3 and more[:, :, zd].max() > 1.0


def test_sampling_with_drawn_front_ends_gives_each_sequence_one_noise_regime(checkpoint, tmp_path, monkeypatch):
    """front-ends:CONFIG: the config's scene without objects, rendered for drawn front ends
    (noise figures drawn over 0-30 dB): the draws' floors differ, and each generated
    sequence takes every frame's noise from one draw."""
    import yaml

    import neural_gen.sample as ns

    cfg = {**TINY, "n_sequences": 2, "front_end": {"noise_figure_db": {"uniform": [0.0, 30.0]}}}
    (tmp_path / "fe.yaml").write_text(yaml.safe_dump(cfg))
    made, used = [], []
    groups_of, draw = ns.noise_groups, ns.noisy_and_clean
    monkeypatch.setattr(ns, "noise_groups", lambda *a, **k: made.append(groups_of(*a, **k)) or made[-1])
    monkeypatch.setattr(ns, "noisy_and_clean", lambda clean, g, rng: used.append(float(np.median(g.maps)))
                        or draw(clean, g, rng))
    out = sample(checkpoint, 12, tmp_path / "n.h5", noise=f"front-ends:{tmp_path / 'fe.yaml'}",
                 noise_draws=6, seed=4, log=lambda *_: None)
    (groups,) = made
    floors = [float(np.median(g.maps)) for g in groups]
    assert len(groups) == 6 and all(g.maps.shape == (10, 32, 32) for g in groups)
    assert max(floors) - min(floors) > 5
    # free space: the draws' clean maps are empty, so the clean maps are the generator's
    assert all(np.all(g.background == MAP_FLOOR_DB) for g in groups)
    per_seq = np.array(used).reshape(12, 5)
    assert all(len(set(row)) == 1 for row in per_seq) and len(set(per_seq[:, 0])) >= 3
    assert set(per_seq[:, 0]) <= set(floors)
    ds = open_dataset(out)
    assert ds.attrs.extra["noise"] == "front-ends:fe.yaml" and ds.attrs.extra["noise_groups"] == 6
