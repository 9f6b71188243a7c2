"""The built-in source set of ``compare report`` when no ``--source`` is given.

* ``reference`` (plays "measured"): a held-out simulation at the highest fidelity this
  machine affords, ray traced (Sionna RT) at the ``chirp`` level with calibrated targets
  (the default ``rcs_model``), in one of two worlds (``compare report --reference``):

  - ``one-place`` (the default until the streets report is measured): a concrete ground
    with diffuse clutter and a wall, Gaussian antenna patterns and one front end;
  - ``streets``: 100 drawn streets (`STREETS`, ten sequences each), each sequence with
    a front end of its own (`REFERENCE_FRONT_ENDS`, phase noise in half);

* ``fast``: the same population at the fastest level (``rd-direct``, free space);
* ``fast-streets`` (with the streets reference): ``rd-direct`` with the image method's
  multipath and clutter in 200 streets of its own and drawn front ends (`FAST_FRONT_ENDS`);
* ``chirp``: the same population at ``chirp`` (free space, analytic);
* ``neural``: ``neural-gen sample`` from the shipped checkpoint (which was trained on
  ``rd-direct``-like data of this population), its noise from 50 simulated empty maps.
  Drawing the noise from ``fast-streets``' world instead (``--noise front-ends:``, its
  streets and front ends) was measured and not kept: with the streets in the noisy maps
  only, every detector trained on it found nothing (0.000 with the 0.7.1 and the 0.8
  checkpoints); since the draws' clean maps go into the clean maps too (the shipped
  checkpoint) it finds more of the objects with every detection kept (0.687 against
  0.637) at fewer false alarms (3.9 against 6.6 a frame), but fewer at 0.3 false alarms
  a frame (0.019 against 0.049) and a lower AP (0.123 against 0.138): no better at the
  report's headline operating point (docs/evidence/compare-reports.md).

The population is the paper's (scenes/paper_dataset.yaml, embedded here so that an
installed package needs no scene files). Every set has its own seed, so none shares a
sequence (or a place) with another. Antenna beamwidths (120 deg azimuth, 30 deg elevation) are
assumed in one place: the TEF810X evaluation board's are not published (the one measured figure
in reach, a 120 deg 3-dB azimuth field of view, is TI's AWR1443 board's); the
one-place impairments are the example front end of the docs' scene-file page, less its
IQ imbalance (the preset samples real) and its phase noise, which that reference has
always been rendered without (its step now costs about a quarter of a reference frame,
benchmarks/phase_noise_cost.py; the streets reference carries it).
"""

from __future__ import annotations

import copy
from pathlib import Path

import fmcw_sim as fs

POPULATION = {
    "radar": {"preset": "tef810x-paper", "position_m": [0, 0, 1]},
    "frames": 5, "objects": {"min": 0, "max": 2}, "class_mix": {"pedestrian": 0.5, "cyclist": 0.5},
    "start_range_m": {"uniform": [2.0, 11.5]}, "azimuth_deg": {"uniform": [-20.0, 20.0]},
    "heading": {"towards": 0.5, "spread_deg": 10.0},
    "pedestrian": {"height_m": {"normal": [1.72, 0.09], "clip": [1.5, 2.0]}, "speed_mps": {"uniform": [0.8, 1.8]},
                   "arms_still": 0.1},
    "cyclist": {"speed_mps": {"uniform": [2.0, 6.0]}, "rider_height_m": {"normal": [1.75, 0.08], "clip": [1.55, 2.0]},
                "wheel_radius_m": 0.34, "n_spokes": 32, "gear_ratio": {"uniform": [1.8, 3.2]}, "coasting": 0.2},
    "noise": {"thermal": True},
}
"""The paper's population (scenes/paper_dataset.yaml): the dataset config every set shares."""

REFERENCE = {
    "backend": "raytrace", "fidelity": "chirp",
    "environment": {"ground": {"height_m": 0.0, "material": "concrete", "scattering_coefficient": 0.1},
                    "walls": [{"position_m": [7.0, 4.5, 1.5], "size_m": [16.0, 3.0], "material": "concrete"}]},
    "raytrace": {"retrace_every_chirps": 128, "samples_per_point": 2000, "clutter_diffuse": True},
    "impairments": {"leakage": {"power_dbm": -40, "range_m": 0.05}, "dc_offset_dbm": -70,
                    "adc": {"bits": 12, "full_scale_dbm": -20}},
    "radar_extra": {"antenna_pattern": "gaussian", "azimuth_beamwidth_deg": 120.0, "elevation_beamwidth_deg": 30.0},
}
"""What the ``reference`` set adds to the population: ray tracing over a concrete ground with
diffuse clutter and a wall, the ``chirp`` level, front-end impairments, Gaussian antenna
patterns (120 x 30 deg, assumed)."""

STREETS = {
    "ground": {"material": {"choice": ["concrete", "asphalt"]}, "scattering_coefficient": {"uniform": [0.0, 0.3]}},
    "walls": {"count": {"min": 0, "max": 2}, "side": "both", "distance_m": {"uniform": [3.0, 9.0]},
              "along_m": {"uniform": [2.0, 14.0]}, "yaw_deg": {"uniform": [-10.0, 10.0]},
              "length_m": {"uniform": [6.0, 20.0]}, "height_m": {"uniform": [2.5, 6.0]},
              "material": {"choice": ["concrete", "glass", "wood"]}},
    "cars": {"count": {"min": 0, "max": 4}, "side": "both", "kerb_m": {"uniform": [1.5, 3.0]},
             "start_m": {"uniform": [0.5, 5.0]}, "gap_m": {"uniform": [0.5, 4.0]}, "length_m": {"uniform": [3.8, 4.9]},
             "width_m": {"uniform": [1.7, 1.9]}, "height_m": {"uniform": [1.4, 1.7]}, "material": "metal"},
    "poles": {"count": {"min": 0, "max": 3}, "side": "both", "distance_m": {"uniform": [1.0, 4.0]},
              "along_m": {"uniform": [1.0, 15.0]}, "radius_m": {"uniform": [0.04, 0.12]},
              "height_m": {"uniform": [1.0, 5.0]}, "material": "metal"},
    "radar": {"height_m": {"uniform": [0.5, 1.5]}, "pitch_deg": {"uniform": [-5.0, 5.0]}},
}
"""The streets of ``--reference streets`` and ``fast-streets`` (scenes/streets_dataset.yaml's
distributions): 0-2 building fronts, 0-4 parked cars, 0-3 posts, the radar 0.5-1.5 m up.
Each set draws its own places from its own seed, so the reference's places are none of
the training sets'."""

REFERENCE_FRONT_ENDS = {
    "noise_figure_db": {"uniform": [8.0, 30.0]},
    "azimuth_beamwidth_deg": {"uniform": [60.0, 150.0]}, "elevation_beamwidth_deg": {"uniform": [20.0, 60.0]},
    "adc": {"probability": 0.9, "bits": {"choice": [8, 10, 12, 14]}, "full_scale_dbm": {"uniform": [-30.0, -10.0]}},
    "leakage": {"probability": 1.0, "power_dbm": {"uniform": [-70.0, -25.0]}, "range_m": {"uniform": [0.0, 0.15]}},
    "dc_offset": {"probability": 0.5, "level_dbm": {"uniform": [-95.0, -60.0]}},
    "phase_noise": {"probability": 0.5, "dbc_hz_at_100khz": {"uniform": [-100.0, -85.0]}},
}
"""The front ends of ``--reference streets``, one per sequence (scenes/front_ends_dataset.yaml's,
phase noise in half): 8- to 14-bit ADCs whose floors run from far below the targets to
filling the map, as measured radars' do."""

FAST_FRONT_ENDS = {
    "noise_figure_db": {"uniform": [8.0, 40.0]},
    "azimuth_beamwidth_deg": {"uniform": [60.0, 150.0]}, "elevation_beamwidth_deg": {"uniform": [20.0, 60.0]},
    "adc": {"probability": 0.9, "bits": {"choice": [12, 14]}, "full_scale_dbm": {"uniform": [-45.0, -33.0]}},
    "leakage": {"probability": 1.0, "power_dbm": {"uniform": [-70.0, -50.0]}, "range_m": {"uniform": [0.0, 0.15]}},
    "dc_offset": {"probability": 0.5, "level_dbm": {"uniform": [-95.0, -60.0]}},
}
"""The front ends of ``fast-streets`` (scenes/front_ends_fast_dataset.yaml's): what ``rd-direct``
models in the map (no phase noise; ADCs the thermal noise dithers), floors from the
noise figure up to one that fills the report's window."""

SIZES = {"reference": (1250, 14), "reference-streets": (1000, 14), "fast": (1000, 8), "fast-streets": (1000, 8),
         "chirp": (300, 6), "neural": (1000, 8)}
"""Sequences of each set: (full, quick). The streets reference is 100 places of ten
sequences: a street frame ray traced on one core costs about twice a one-place frame
(its cars, fronts and posts), and 1 250 of them would take the report past two hours."""
BUDGETS_STREETS = (10, 20, 40, 80, 100, 200, 400, 800)
"""The budget curve of the streets reference: its training part is 80 places, 800 sequences."""
SPAN_DB = 60.0
"""The dynamic range of the one-place report, dB below the reference's training peak (the paper's)."""
SPAN_DB_STREETS = 80.0
"""The dynamic range of the streets report. Measured maps show their radar's noise floor
inside the window (the paper's noisy maps score 6.57 dB PSNR against their clean ones),
and the streets' drawn front ends are there to vary that floor. Their held-out sequences'
floors (map medians) lie at -137 / -127 / -118 dBm (10th / 50th / 90th percentile): in
the paper's 60 dB below the training peak (-111 dBm) 0.5 % of them show, in 80 dB
(-131 dBm) 68.5 %; the objects' peaks (median -94 dBm) stay far above either floor
(1.6 % of them under 60 dB's, 0.1 % under 80 dB's)."""
STREETS_SAMPLES_PER_POINT = 1000
"""Rays per scattering point of the streets reference (the one-place reference's 2 000
costs it a quarter more for a map within 0.1 dB of it in all but one box of 18)."""
SEEDS = {"reference": 7, "reference-streets": 23, "fast": 11, "fast-streets": 19, "chirp": 13, "neural": 17}
"""Each set's own seed, so that no two share a sequence (or a place)."""
SEQUENCES_PER_PLACE = {"reference": 10, "fast-streets": 5}
"""Sequences in one drawn street: the full streets reference's 1 000 visit 100 places (its
quick 14, 2), fast-streets' 1 000 visit 200."""
WORLDS = ("streets", "one-place")
"""What ``compare report --reference`` may give: the reference in drawn streets with drawn
front ends (the default) or in one place (concrete ground, a wall, one front end)."""


def config(name: str, n_sequences: int, *, world: str = "one-place") -> dict:
    """The dataset config of one built-in source set.

    Parameters
    ----------
    name : str
        ``"reference"``, ``"fast"``, ``"fast-streets"`` or ``"chirp"`` (see the module
        docstring; ``neural`` is sampled, not rendered).
    n_sequences : int
        Sequences to render.
    world : str
        The reference's: ``"one-place"`` or ``"streets"`` (`WORLDS`); the other sets ignore it.

    Returns
    -------
    dict
        A config for `fmcw_sim.dataset_config_from_dict`: the paper's population
        with the set's own seed and fidelity.
    """
    if world not in WORLDS:
        raise ValueError(f"world: {world!r}; allowed: {', '.join(WORLDS)}")
    c = copy.deepcopy(POPULATION)
    c["n_sequences"], c["seed"] = n_sequences, SEEDS[name]
    if name == "reference" and world == "streets":
        ref = copy.deepcopy(REFERENCE)
        c["radar"].update(ref.pop("radar_extra"))
        ref.pop("impairments")
        ref["raytrace"]["samples_per_point"] = STREETS_SAMPLES_PER_POINT
        c.update(ref, seed=SEEDS["reference-streets"], environment=copy.deepcopy(STREETS),
                 front_end=copy.deepcopy(REFERENCE_FRONT_ENDS), sequences_per_place=SEQUENCES_PER_PLACE[name])
    elif name == "reference":
        ref = copy.deepcopy(REFERENCE)
        c["radar"].update(ref.pop("radar_extra"))
        c.update(ref)
    elif name == "fast-streets":
        c["radar"].update(REFERENCE["radar_extra"])
        c.update(backend="analytic", fidelity="rd-direct", environment=copy.deepcopy(STREETS),
                 front_end=copy.deepcopy(FAST_FRONT_ENDS), sequences_per_place=SEQUENCES_PER_PLACE[name],
                 raytrace={"clutter_diffuse": True})
    elif name == "fast":
        c["fidelity"] = "rd-direct"
    elif name == "chirp":
        c["fidelity"] = "chirp"
    return c


def reference_workers() -> int:
    """Worker processes for the reference set: one per core this process may use.

    Returns
    -------
    int
        ``OMP_NUM_THREADS`` where it is set to a positive integer (the CPU budget that Dask
        gives its workers and a parallel test run its processes: a process told to use one
        thread starts no second one), else the cores of the process's CPU affinity.
    """
    import os

    budget = os.environ.get("OMP_NUM_THREADS", "").strip()
    if budget.isdigit() and int(budget) >= 1:
        return int(budget)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def reference_chunk_sequences(n_sequences: int, workers: int) -> int:
    """Sequences per chunk of the reference store: at most 12 (~8 MiB of maps), at least
    4 chunks per worker (the sequences' costs differ several-fold, and the job ends with
    its last chunk).

    Parameters
    ----------
    n_sequences : int
        Sequences of the store.
    workers : int
        Dask worker processes.

    Returns
    -------
    int
        At least 1.
    """
    return max(1, min(12, n_sequences // (4 * workers)))


def _complete(store: Path) -> bool:
    """Whether ``store`` holds a finished dataset (an unfinished store does not open)."""
    from fmcw_sim.dataset import DatasetError, open_dataset

    if not store.exists():
        return False
    try:
        with open_dataset(store):
            return True
    except DatasetError:
        return False


def training_sets(world: str) -> tuple[str, ...]:
    """The rendered training sets of a world's default report.

    Parameters
    ----------
    world : str
        The reference's world (`WORLDS`).

    Returns
    -------
    tuple of str
        ``fast`` and ``chirp``, and ``fast-streets`` beside them where the reference is
        drawn streets.
    """
    return ("fast", "fast-streets", "chirp") if world == "streets" else ("fast", "chirp")


def build(data_dir: str | Path, *, quick: bool, world: str = "one-place",
          log=print) -> tuple[dict[str, Path], tuple[str, Path], list[str]]:
    """Render (or reuse, resuming an interrupted one) the default sets under ``data_dir``.

    Parameters
    ----------
    data_dir : str or Path
        Where the sets are kept (``reference.zarr`` or ``reference-streets.zarr``,
        ``fast.h5``, ``fast-streets.h5``, ``chirp.h5``, ``neural.h5``).
    quick : bool
        The tiny sizes of ``compare report --quick``.
    world : str
        The reference's world (`WORLDS`): ``"streets"`` draws a street per ten sequences
        and a front end per sequence, and adds the ``fast-streets`` training set.
    log : callable
        Called with a line of text per set rendered.

    Returns
    -------
    sources : dict of str to Path
        ``fast``, ``chirp`` and ``neural`` (and ``fast-streets`` in streets).
    test : (str, Path)
        ``("reference", path)``, the set playing "measured".
    notes : list of str
        Sentences for the report saying what the reference is (and is not).
    """
    from neural_gen.checkpoint import default_checkpoint
    from neural_gen.sample import sample

    d = Path(data_dir)
    d.mkdir(parents=True, exist_ok=True)
    paths = {}
    # the ray-traced reference is most of the report's cost: one worker process per core
    # (each with one Dr.Jit thread), into a Zarr store that resumes chunk by chunk
    if world not in WORLDS:
        raise ValueError(f"world: {world!r}; allowed: {', '.join(WORLDS)}")
    streets = world == "streets"
    p = d / ("reference-streets.zarr" if streets else "reference.zarr")
    if not _complete(p):
        n, workers = SIZES["reference-streets" if streets else "reference"][1 if quick else 0], reference_workers()
        cfg = fs.dataset_config_from_dict(config("reference", n, world=world))
        where = f", {cfg.n_places} places" if streets else ""
        log(f"rendering the reference set: {n} sequences{where} on {workers} worker(s) ({p})")
        # a chunk of whole places where the world is drawn: each worker builds a place's
        # Sionna scene once for all of its sequences
        chunk = SEQUENCES_PER_PLACE["reference"] if streets else reference_chunk_sequences(n, workers)
        fs.render_dataset_parallel(cfg, p, workers=workers, chunk_sequences=chunk, progress=not quick)
    paths["reference"] = p
    for name in training_sets(world):
        n = SIZES[name][1 if quick else 0]
        p = d / f"{name}.h5"
        if not p.exists():
            log(f"rendering the {name} set: {n} sequences ({p})")
            fs.render_dataset_to_file(fs.dataset_config_from_dict(config(name, n)), p, progress=not quick)
        paths[name] = p
    p = d / "neural.h5"
    if not p.exists():
        n = SIZES["neural"][1 if quick else 0]
        log(f"sampling the neural set: {n} sequences ({p})")
        sample(default_checkpoint(), n, p, seed=SEEDS["neural"], log=lambda *_: None)
    paths["neural"] = p
    if streets:
        n_ref = SIZES["reference-streets"][1 if quick else 0]
        places = fs.dataset_config_from_dict(config("reference", n_ref, world=world)).n_places
        notes = ["No measured data was given: the set playing \"measured\" (**reference**) is a held-out "
                 f"high-fidelity simulation in {places} drawn streets (ray traced at `chirp`: building fronts, "
                 "parked cars, posts, rough ground with diffuse clutter; the radar 0.5-1.5 m up), each sequence "
                 "with a front end of its own (8- to 14-bit ADCs, noise figures 8-30 dB, leakage, DC offset, "
                 "phase noise in half), calibrated targets. No training set visits its places or draws its front "
                 "ends. It is not a measurement."]
    else:
        notes = ["No measured data was given: the set playing \"measured\" (**reference**) is a held-out "
                 "high-fidelity simulation (ray traced over concrete ground with diffuse clutter and a wall, `chirp` "
                 "level, calibrated targets, assumed Gaussian antenna patterns of 120 x 30 deg, front-end "
                 "impairments on). It is not a measurement."]
    if quick:
        notes.append("**--quick**: tiny sizes, for a check that everything runs; the numbers mean nothing.")
    test = ("reference", paths.pop("reference"))
    return paths, test, notes
