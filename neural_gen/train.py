"""Training the Generator-Predictor: two recipes, exact resume, previews and loss curves.

Recipes:

* ``paper`` (the paper's, Section III): a vanilla GAN with binary cross-entropy,
  RMSprop at 2.5e-4 for the discriminator and 2e-4 for the generator; the
  discriminator sees maps only. The predictor learns with MSE and RMSprop (the paper
  gives no rate: Keras' default 1e-3).
* ``paired`` (what only a simulator gives: the exact clean map of every box map): the
  discriminator also sees the box map (a conditional GAN), and the generator's loss
  adds 100 x the L1 distance to the true clean map (pix2pix's weight: Isola et al.,
  CVPR 2017). RD maps are sparse (about 2 % of the bins of the paper-like data lie
  above a 60 dB dynamic range's floor), so plain L1 and MSE are best met by an empty
  map: both the L1 and the predictor's loss weigh foreground bins 1 + 20 times,
  normalised by the mean weight (the ``foreground_weight``; a class-balancing weight;
  with plain losses the networks of a first CPU run put out empty maps after 500
  iterations). Foreground is the union of the bins above the floor in the true map and
  in the network's own output (more than ``DRAWN`` of the range over it): weighing the
  true map's alone made energy drawn beside an object 21 times cheaper than energy
  missed, and the first shipped checkpoint drew blobs twice the simulator's extent.
  The predictor learns with binary cross-entropy on its logits against the [0, 1]
  targets instead of MSE: with MSE through the final sigmoid a first CPU run's
  predictor settled at empty maps,
  where the sigmoid's gradient vanishes (its outputs at 5e-4); the logit loss's
  gradient, sigmoid(z) - y, does not.

Three architectures (``TrainSettings.architecture``):

* ``paper`` (the paper's Fig. 1): the generator makes frame t from its box map, the
  predictor (Table II) maps that frame to frames t .. t+4.
* ``frames``: the paper's generator draws every frame, each from its own box map (the
  boxes move at their objects' Doppler velocities); no predictor. Its generator and
  discriminator steps are exactly the ``paper`` architecture's (the predictor's step
  draws its batch after them and touches neither), so a ``paper`` run's generator is
  a ``frames`` generator of the same iterations.
* ``sequence``: one conditional generator of the five frames. Its input is the box
  maps of frames t .. t+4 stacked (the boxes of every frame are known when sampling:
  `neural_gen.sample` moves them by each object's Doppler velocity), its output the
  five clean frames, one per channel (Table I (a)'s network with 5 x C channels in and
  5 out); the discriminator judges the five frames with their box maps, so that a
  sequence that does not hold together, not only a bad frame, reads as generated.
  Why: the paper's predictor, trained on the simulator's frames t, loses the objects
  when it gets the generator's (box energy 0.96 at t, 0.52 at t+4 for the 0.7.1
  checkpoint), and trained on generated frames it blurs them (the simulator's
  sequence is an uncertain target for a frame that only resembles its frame t:
  docs/evidence/neural-checkpoints.md). A generator of the whole sequence has no such
  hand-over; every frame is drawn from its own boxes, and the paired L1 sees all five.

``peak_weight`` (beyond the paper) adds to the paired L1 the L1 between the maps
max-pooled over 4 x 4 bins, weighted like it: a blurred object (the L1's median of
an uncertain peak position) is as bright as the true one within a 4 x 4 window, so
this term asks for the peak level without asking for its bin.

``level_weight`` (beyond the paper) adds the 1-D Wasserstein distance between the
levels of the generated and the true bins inside each class's boxes (dilated by
``LEVEL_DILATE`` bins, the evaluation's margin): both sets of levels sorted and compared
rank by rank, weighted like the L1. It is blind to where in the box a level is drawn,
so it asks for the object's peak level and for as many bright bins as the simulator's
(an extent) where the L1, uncertain of a peak's bin, settles for its median: blurred,
faint objects. ``profile_weight`` adds the same distance between the boxes' Doppler and
range profiles (each row's and column's strongest bin): how many Doppler rows an
object lights (a cyclist's spokes) and how many range columns, wherever they lie.
``extent_weight`` adds the difference of the objects' extents as the evaluation counts
them (Doppler rows and range columns of the dilated box holding a bin within
`neural_gen.metrics.EXTENT_DB` of the box's peak), each row and column counted softly (a
logistic of its strongest bin's level below the true peak, ``EXTENT_SOFTNESS_DB`` wide):
where the profile term weighs every row's level alike, this one asks for the rows near
the 20 dB line that decide whether a cyclist's spokes count.

Each iteration takes one discriminator step, one generator step and (``paper``) one
predictor step, on batches whose frames and augmentations are drawn from
``np.random.default_rng([seed, iteration])``: a resumed run draws what an
uninterrupted one would, and with the optimiser states restored it takes the same
next step (tested). The networks' initial weights come from ``torch.manual_seed(seed)``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from fmcw_sim.db import DynamicRange
from torch import nn

from . import __version__
from .checkpoint import (FORMAT, FORMAT_VERSION, CheckpointError, chain_totals, load_config, load_training,
                         load_weights, save_checkpoint)
from .conditioning import n_channels
from .data import DataError, GeneratorPairs, MapSource, PredictorSequences, SequencePairs
from .metrics import EXTENT_DB
from .networks import Discriminator, Generator, Predictor

ARCHITECTURES = ("paper", "frames", "sequence")
"""``paper``: generator of frame t -> predictor of t .. t+4; ``frames``: the generator of every
frame from its own boxes; ``sequence``: one generator of the five frames (module docstring)."""
PEAK_POOL = 4
"""Bins (each axis) of the max-pooling window of the ``peak_weight`` term."""
LEVEL_DILATE = 2
"""Bins (each side) by which the boxes are grown for the ``level_weight`` term (as
`neural_gen.metrics.DILATE_BINS`)."""
EXTENT_SOFTNESS_DB = 3.0
"""Width (dB) of the logistic that counts a row or column into an object's extent for the
``extent_weight`` term: a row 3 dB over the line counts 0.73, 3 dB under 0.27."""
LOSS_WEIGHTS = ("l1_weight", "peak_weight", "level_weight", "profile_weight", "extent_weight")
"""The `TrainSettings` fields that weigh the generator's loss terms: what a fine-tune of a
checkpoint keeps of its recipe (``compare.neural_budget``)."""
RECIPES = ("paper", "paired")
"""Training recipes: ``paper`` (the paper's vanilla GAN) and ``paired`` (a conditional GAN with
L1; see the module docstring)."""


DRAWN = 1.0 / 60.0
"""A generated bin counts as drawn above the floor when it lies more than this fraction of the
dynamic range over it (1 dB of the default 60 dB): the foreground weight covers it."""
_DRAWN_LOGIT = math.log(DRAWN / (1.0 - DRAWN))
TRAINED = ("all", "predictor")
"""What a run trains (``TrainSettings.train``)."""


@dataclass
class TrainSettings:
    """What a run does; stored in the checkpoint's config.

    Attributes
    ----------
    recipe : {"paper", "paired"}
        See the module docstring.
    conditioning : {"paper", "class", "centre"}, optional
        The box maps' kind (`neural_gen.conditioning`). None: the `Trainer` keeps a
        resumed run's own or a fine-tuned checkpoint's, and a new run takes its recipe's
        (`default_conditioning`: ``paper`` for the paper's recipe, ``centre`` for
        ``paired``; ``class`` was the default before the shipped checkpoint took ``centre``).
    width : float
        Channel multiplier of the networks (1: the paper's Tables I and II).
    iterations, batch : int
        Training iterations and batch size.
    lr_discriminator, lr_generator, lr_predictor : float
        RMSprop learning rates.
    l1_weight : float
        Weight of the generator's L1 term (``paired``; pix2pix's 100).
    foreground_weight : float, optional
        Extra weight of foreground bins in the L1 and the predictor's loss; default 0
        for ``paper``, 20 for ``paired``.
    frames_out : int
        Frames the predictor makes (the current one and the next ones).
    seed : int
    mirror : bool
        Augment with Doppler mirrors.
    combine : float
        Probability of adding a second frame's objects to a training pair.
    checkpoint_every, preview_every : int
        Iterations between checkpoints and sample grids.
    device : str
    time_limit_min : float, optional
        Stop (with a checkpoint) after this many minutes.
    train : {"all", "predictor"}
        Train every network, or the predictor alone on a pretrained generator.
    predictor_on_generated : float
        Probability that a predictor sample's input is the generator's frame instead
        of the simulator's.
    architecture : {"paper", "frames", "sequence"}
        The paper's generator -> predictor, its generator on every frame's boxes, or
        one generator of the five frames.
    peak_weight : float
        Weight, relative to ``l1_weight``, of the L1 between 4 x 4 max-pooled maps
        (``paired``; 0: none, the 0.7 recipe).
    level_weight : float
        Weight, relative to ``l1_weight``, of the 1-D Wasserstein distance between the
        generated and true levels inside each class's dilated boxes (``paired``; 0: none;
        module docstring).
    profile_weight : float
        Weight, relative to ``l1_weight``, of the same distance between the generated and
        true Doppler and range profiles inside each class's dilated boxes (each row's and
        column's strongest bin; ``paired``; 0: none).
    extent_weight : float
        Weight, relative to ``l1_weight``, of the difference between the generated and
        true soft extents (Doppler rows, range columns within ``EXTENT_DB`` of each box's
        true peak; ``paired``; 0: none; `extent_distance`).
    extra : dict
        Free-form notes stored with the settings.
    """

    recipe: str = "paper"
    conditioning: str | None = None  # None: resolved by the Trainer (see above)
    width: float = 1.0
    iterations: int = 1000
    batch: int = 16
    lr_discriminator: float = 2.5e-4
    lr_generator: float = 2e-4
    lr_predictor: float = 1e-3
    l1_weight: float = 100.0
    #: extra weight of foreground bins (above the dynamic range's floor) in the paired
    #: recipe's L1 and the predictor's MSE; None: 0 for ``paper`` (the paper's plain
    #: losses), 20 for ``paired``
    foreground_weight: float | None = None
    frames_out: int = 5
    seed: int = 0
    mirror: bool = True
    combine: float = 0.25
    checkpoint_every: int = 500
    preview_every: int = 500
    device: str = "auto"
    #: stop (with a checkpoint) once this many minutes of training have passed; None: no limit
    time_limit_min: float | None = None
    #: "all" (discriminator, generator and predictor steps) or "predictor" (its steps only:
    #: fine-tuning the predictor of a pretrained checkpoint, ``--init``, on its generator)
    train: str = "all"
    #: probability that a predictor sample's input is the generator's frame for that
    #: window's boxes (in eval mode, as ``sample`` makes it) instead of the simulator's
    #: frame t; the targets stay the simulator's sequence. 0: the paper's predictor,
    #: which only ever sees true frames and at sampling time gets generated ones
    predictor_on_generated: float = 0.0
    architecture: str = "paper"
    peak_weight: float = 0.0
    level_weight: float = 0.0
    profile_weight: float = 0.0
    extent_weight: float = 0.0
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.recipe not in RECIPES:
            raise ValueError(f"recipe must be one of {', '.join(RECIPES)}, got {self.recipe!r}")
        if self.foreground_weight is None:
            self.foreground_weight = 0.0 if self.recipe == "paper" else 20.0
        if not (isinstance(self.foreground_weight, (int, float)) and self.foreground_weight >= 0):
            raise ValueError(f"foreground_weight must be >= 0, got {self.foreground_weight!r}")
        if not (isinstance(self.l1_weight, (int, float)) and math.isfinite(self.l1_weight) and self.l1_weight >= 0):
            raise ValueError(f"l1_weight must be a finite number >= 0, got {self.l1_weight!r}")
        if self.conditioning is not None:
            n_channels(self.conditioning)  # an unknown conditioning fails here
        for name in ("iterations", "batch", "checkpoint_every", "preview_every", "frames_out"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        if not (isinstance(self.width, (int, float)) and 0 < self.width <= 4):
            raise ValueError(f"width must be in (0, 4], got {self.width!r}")
        if self.train not in TRAINED:
            raise ValueError(f"train must be one of {', '.join(TRAINED)}, got {self.train!r}")
        p = self.predictor_on_generated
        if isinstance(p, bool) or not (isinstance(p, (int, float)) and 0.0 <= p <= 1.0):
            raise ValueError(f"predictor_on_generated must be a probability in [0, 1], got {p!r}")
        if self.architecture not in ARCHITECTURES:
            raise ValueError(f"architecture must be one of {', '.join(ARCHITECTURES)}, got {self.architecture!r}")
        if self.architecture != "paper" and (self.train != "all" or p > 0):
            raise ValueError(f"train: the {self.architecture} architecture has no predictor to train alone or on "
                             "generated frames (train 'all', predictor_on_generated 0)")
        for name in ("peak_weight", "level_weight", "profile_weight", "extent_weight"):
            w = getattr(self, name)
            if isinstance(w, bool) or not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {w!r}")

    @property
    def default_conditioning(self) -> str:
        """A new run's conditioning when none is given: the recipe's."""
        return "paper" if self.recipe == "paper" else "centre"

    def resolved(self, config: dict | None = None) -> TrainSettings:
        """These settings with a conditioning: the given one, else that of ``config``, else
        the recipe's.

        Parameters
        ----------
        config : dict, optional
            The config of the checkpoint a run resumes or is fine-tuned from.

        Returns
        -------
        TrainSettings
            ``self`` when it names a conditioning, else a copy that does.
        """
        if self.conditioning is not None:
            return self
        return replace(self, conditioning=config["conditioning"] if config is not None else self.default_conditioning)


def _grown_boxes(cond: torch.Tensor, frames: int, conditioning: str) -> torch.Tensor:
    """Each (map, frame, class channel)'s boxes grown by `LEVEL_DILATE` bins: bool, shape
    (B, F, C, D, R), from box maps (B, F * C, D, R) (``paper``: boxes are its 0s on a white
    1; ``class``: its non-zero bins)."""
    b, fc, d, r = cond.shape
    inside = (cond < 0.5) if conditioning == "paper" else (cond != 0)
    k = 2 * LEVEL_DILATE + 1
    grown = nn.functional.max_pool2d(inside.float().reshape(b * fc, 1, d, r), k, stride=1, padding=LEVEL_DILATE)
    return grown.reshape(b, frames, fc // frames, d, r) > 0


def level_distance(fake: torch.Tensor, real: torch.Tensor, cond: torch.Tensor, conditioning: str,
                   foreground_weight: float = 0.0, of: str = "bins") -> torch.Tensor:
    """The 1-D Wasserstein distance between generated and true levels inside the boxes.

    For every map and every class channel (``class`` conditioning; the one box channel
    for ``paper``), the levels inside the boxes dilated by `LEVEL_DILATE` are taken from
    both maps, each set sorted, and the sorted levels compared rank by rank (mean
    absolute difference: the W1 distance of the two empirical distributions). Ranks
    where either level is above the floor weigh ``1 + foreground_weight`` (as the paired
    L1's bins). The levels are, with ``of``:

    * ``"bins"``: every bin's (the peak level and how many bins are bright);
    * ``"profiles"``: each Doppler row's strongest bin and each range column's (the
      object's Doppler and range profiles: how many rows and columns hold it, its
      micro-Doppler spread and its range extent, wherever in the box they lie).

    Parameters
    ----------
    fake, real : Tensor, shape (B, F, D, R)
        Generated and true maps in [-1, 1] (F frames: 1, or 5 for ``sequence``).
    cond : Tensor, shape (B, F * C, D, R)
        Their box maps (C channels a frame).
    conditioning : {"paper", "class", "centre"}
    foreground_weight : float
    of : {"bins", "profiles"}

    Returns
    -------
    Tensor
        A scalar: the weighted mean over the ranks of every (map, frame, class) with a
        box; 0 when no map has one.
    """
    if of not in ("bins", "profiles"):
        raise ValueError(f"of must be 'bins' or 'profiles', got {of!r}")
    b, f = fake.shape[:2]
    c = cond.shape[1] // f
    grown = _grown_boxes(cond, f, conditioning)
    total, weight = fake.new_zeros(()), fake.new_zeros(())
    for i in range(b):
        for j in range(f):
            for ch in range(c):
                m = grown[i, j, ch]
                if not bool(m.any()):
                    continue
                if of == "bins":
                    pairs = [(fake[i, j][m], real[i, j][m])]
                else:  # the strongest bin of each row (Doppler profile) and column (range profile)
                    gf, gr = (torch.where(m, x[i, j], torch.full_like(x[i, j], -1.0)) for x in (fake, real))
                    rows, cols = m.any(dim=1), m.any(dim=0)
                    pairs = [(gf.amax(dim=1)[rows], gr.amax(dim=1)[rows]), (gf.amax(dim=0)[cols], gr.amax(dim=0)[cols])]
                for lf, lr in pairs:
                    vf, _ = torch.sort(lf)
                    vr, _ = torch.sort(lr)
                    w = 1.0 + foreground_weight * ((vr > -1.0) | (vf.detach() > -1.0 + 2.0 * DRAWN)).float()
                    total = total + torch.sum(w * torch.abs(vf - vr))
                    weight = weight + torch.sum(w)
    return total / weight if float(weight) > 0 else total


def extent_distance(fake: torch.Tensor, real: torch.Tensor, cond: torch.Tensor, conditioning: str,
                    dynamic_range: DynamicRange, level_db: float = EXTENT_DB,
                    softness_db: float = EXTENT_SOFTNESS_DB) -> torch.Tensor:
    """The difference between generated and true soft extents inside the boxes.

    For every map, frame and class channel with a box, the box is dilated by
    `LEVEL_DILATE` bins (the evaluation's margin, `neural_gen.metrics.DILATE_BINS`) and
    each of its Doppler rows and range columns counted by ``sigmoid((level - peak +
    level_db) / softness)``, ``level`` its strongest bin and ``peak`` the true map's
    strongest bin in the box, for both maps: a soft form of `neural_gen.metrics.extents`
    (the rows and columns within ``level_db`` of the peak) whose line the generated map
    cannot move by changing its own peak (the level terms ask for the peak). The cost is
    the rows and columns counted wrong over those the true maps light, ``sum |n_fake -
    n_true| / sum n_true`` over every box and both axes: each object weighs by its size, so
    a point target's two rows do not outweigh a cyclist's spokes.

    Parameters
    ----------
    fake, real : Tensor, shape (B, F, D, R)
        Generated and true maps in [-1, 1].
    cond : Tensor, shape (B, F * C, D, R)
        Their box maps (C channels a frame).
    conditioning : {"paper", "class", "centre"}
    dynamic_range : fmcw_sim.db.DynamicRange
        What [-1, 1] spans (dB): it turns ``level_db`` and ``softness_db`` into map units.
    level_db, softness_db : float
        The extent's line below the peak and the logistic's width (dB), both > 0.

    Returns
    -------
    Tensor
        A scalar; 0 when no map has a box.
    """
    if not (level_db > 0 and softness_db > 0):
        raise ValueError(f"level_db and softness_db must be > 0, got {level_db!r}, {softness_db!r}")
    b, f = fake.shape[:2]
    c = cond.shape[1] // f
    d, r = cond.shape[2:]
    m = _grown_boxes(cond, f, conditioning).reshape(b * f * c, d, r)
    has = m.flatten(1).any(dim=1)
    if not bool(has.any()):
        return fake.sum() * 0.0
    m = m[has]
    per_db = 2.0 / (dynamic_range.ceiling_db - dynamic_range.floor_db)  # map units per dB
    line, width = level_db * per_db, softness_db * per_db

    def inside_box(x):
        x = x.unsqueeze(2).expand(b, f, c, d, r).reshape(b * f * c, d, r)[has]
        return torch.where(m, x, torch.full_like(x, -1e4))

    true = inside_box(real.detach())
    peak = true.flatten(1).amax(dim=1)[:, None]  # the true map's: the line of both counts

    def counts(x):
        return [torch.sum(torch.sigmoid((x.amax(dim=axis) - peak + line) / width) * valid, dim=1)
                for axis, valid in ((2, m.any(dim=2)), (1, m.any(dim=1)))]  # rows (Doppler), columns (range)

    n_true = counts(true)
    miss = sum(torch.sum(torch.abs(nf - nr)) for nf, nr in zip(counts(inside_box(fake)), n_true))
    return miss / sum(torch.sum(nr) for nr in n_true)


def pick_device(device: str) -> torch.device:
    """The torch device to run on.

    Parameters
    ----------
    device : str
        ``"auto"`` (CUDA when available, else the CPU) or a torch device name
        (``"cpu"``, ``"cuda"``, ``"cuda:1"``).

    Returns
    -------
    torch.device
    """
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


class Trainer:
    """Owns the networks, their optimisers, the data and the checkpoints of one run."""

    def __init__(self, data, out_dir: str | Path, settings: TrainSettings, *, resume: bool = False,
                 init: str | Path | None = None, measured=(), denoiser: str | Path | None = None, log=print):
        self.out = Path(out_dir)
        self.log = log
        self.device = pick_device(settings.device)
        ckpt = self.out / "checkpoint"
        prior = None
        if resume:
            if not ckpt.is_dir():
                raise CheckpointError(f"resume: {ckpt} does not exist (nothing to resume)")
            prior = load_config(ckpt)
        elif self.out.exists() and any(p.name != TARGETS_DIR for p in self.out.iterdir()):
            raise FileExistsError(f"out_dir: {self.out} exists and is not empty (resume continues that run; or give "
                                  "another directory)")
        base = load_config(init) if init is not None else None
        # no conditioning given: a resumed run keeps its own, a fine-tune its checkpoint's
        settings = settings.resolved(prior if prior is not None else base)
        self.s = settings
        if prior is not None:
            self._check_same(prior, settings)
        if base is not None:
            self._check_same_networks(base, settings)
        # a resumed or fine-tuned run keeps the normalisation its weights were trained with
        dr = next((DynamicRange(**cfg["dynamic_range"]) for cfg in (prior, base) if cfg is not None), None)
        data = [Path(p) for p in data]
        #: labelled sets without clean twins (measured): their targets are denoised, their
        #: clean maps (where a set treated as measured has some) never read
        self.measured = [Path(p) for p in measured] + [p for p in data if not has_clean_maps(p)]
        data = [p for p in data if p not in self.measured]
        self.denoiser = None if denoiser is None else Path(denoiser)
        if self.measured and self.denoiser is None:
            raise DataError(f"denoiser: {self.measured[0].name} has no clean maps to learn from (or is treated as "
                            "measured); give a denoiser (neural-gen train-denoiser on the simulator's pairs) to make "
                            "its clean targets")
        targets = self._denoised_targets() if self.measured else []
        self.source = MapSource(data + targets, dynamic_range=dr)
        for cfg, what in ((prior, "resume"), (base, "init")):
            if cfg is not None and tuple(cfg["map_shape"]) != tuple(self.source.map_shape):
                raise CheckpointError(f"{what}: the checkpoint's maps are {cfg['map_shape']}, the data's "
                                      f"{list(self.source.map_shape)}")
        n_d, n_r = self.source.map_shape
        if n_d != n_r or n_d % 8:
            raise ValueError(f"maps must be square with a side divisible by 8 for these networks, got {n_d} x {n_r}")
        n_channels(settings.conditioning)  # an unknown conditioning fails here
        sequence = settings.architecture == "sequence"
        if sequence:
            self.pairs = SequencePairs(self.source, frames=settings.frames_out, conditioning=settings.conditioning,
                                       mirror=settings.mirror, combine=settings.combine, seed=settings.seed)
            self.seqs = None
        else:
            self.pairs = GeneratorPairs(self.source, conditioning=settings.conditioning, mirror=settings.mirror,
                                        combine=settings.combine, seed=settings.seed)
            self.seqs = None if settings.architecture == "frames" else PredictorSequences(
                self.source, frames_out=settings.frames_out, mirror=settings.mirror, seed=settings.seed,
                conditioning=settings.conditioning)
        if settings.train == "predictor" and init is None and not resume:
            raise ValueError("train: 'predictor' fine-tunes the predictor of a pretrained generator; give init "
                             "(a checkpoint)")
        torch.manual_seed(settings.seed)
        self.G, self.D, self.P = build_networks(settings, n_d)
        for net in self.networks.values():
            net.to(self.device)
        # channels-last memory: 1.3-1.7x faster convolutions on CPU (oneDNN), same results
        self.memory_format = torch.channels_last
        for net in self.networks.values():
            net.to(memory_format=self.memory_format)
        rates = {"discriminator": settings.lr_discriminator, "generator": settings.lr_generator,
                 "predictor": settings.lr_predictor}
        self.opt = {name: torch.optim.RMSprop(net.parameters(), lr=rates[name])
                    for name, net in self.networks.items()}
        self.iteration = 0
        self.losses: list[list[float]] = []  # per iteration: d, g, (l1), p
        self.seconds = 0.0
        #: what this run's weights started from (a fine-tune's pretrained checkpoint, and
        #: that one's own history): its iterations and training seconds count towards the
        #: totals that the config reports, so that a chain of runs states its whole cost
        self.lineage = lineage_of(base, init) if base is not None else None
        if base is not None:
            for name, net in self.networks.items():
                load_weights(init, name, net)
            switch = (f", conditioning {base['conditioning']} -> {settings.conditioning}"
                      if base["conditioning"] != settings.conditioning else "")
            self.log(f"initialised from {init} (iteration {base['iteration']}, recipe {base['recipe']}{switch})")
        if prior is not None:
            for name, net in self.networks.items():
                load_weights(ckpt, name, net)
            state = load_training(ckpt)
            if state is None:
                raise CheckpointError(f"resume: {ckpt} holds no training state (training.pt)")
            for name, opt in self.opt.items():
                opt.load_state_dict(state["optimizers"][name])
            self.iteration = int(prior["iteration"])
            self.losses = state["losses"].tolist()
            self.seconds = float(prior.get("train_seconds", 0.0))
            self.lineage = prior.get("init")
            self.log(f"resuming {self.out} at iteration {self.iteration}")
        self.bce = nn.BCEWithLogitsLoss()

    def _denoised_targets(self) -> list[Path]:
        """The measured sets' clean targets: each a dataset in ``<out>/targets`` whose
        clean maps are the denoiser's (`neural_gen.denoiser.denoise_dataset`), made once
        and reused by a resumed run when made by the same denoiser from the same set."""
        from fmcw_sim.dataset import open_dataset

        from .denoiser import denoise_dataset

        out = []
        for k, src in enumerate(self.measured):
            target = denoised_target(self.out, k, src)
            if target.exists():
                with open_dataset(target) as r:
                    extra = dict(r.attrs.extra)
                if extra.get("denoised_from") == src.name and extra.get("denoiser") == self.denoiser.name:
                    self.log(f"reusing the denoised targets {target}")
                    out.append(target)
                    continue
            target.parent.mkdir(parents=True, exist_ok=True)
            out.append(denoise_dataset(self.denoiser, src, target, device=str(self.device), log=self.log))
        return out

    @property
    def networks(self) -> dict[str, nn.Module]:
        """The networks by checkpoint name: generator, discriminator and (``paper``
        architecture) predictor."""
        nets = {"generator": self.G, "discriminator": self.D}
        if self.P is not None:
            nets["predictor"] = self.P
        return nets

    @staticmethod
    def _check_same_networks(base: dict, s: TrainSettings) -> None:
        """A fine-tune loads the checkpoint's weights: its networks must be built alike."""
        if architecture_of(base) != s.architecture:
            raise CheckpointError(f"init: the checkpoint's networks are the {architecture_of(base)!r} architecture, "
                                  f"not {s.architecture!r}: fine-tune with the same architecture")
        for key in ("recipe", "width", "frames_out"):
            if base[key] != getattr(s, key):
                raise CheckpointError(f"init: the checkpoint's networks were made with {key} = {base[key]!r}, not "
                                      f"{getattr(s, key)!r}: fine-tune with the same {key}")
        # a conditioning with as many channels fits the same weights (class -> centre: the same
        # channels and signs, the body's place added); the new one is the run's from then on
        have, want = n_channels(base["conditioning"]), n_channels(s.conditioning)
        if have != want:
            raise CheckpointError(f"init: the checkpoint's networks take the {base['conditioning']!r} conditioning "
                                  f"({have} channel{'s' * (have != 1)}), not {s.conditioning!r} ({want}): fine-tune "
                                  "with a conditioning of as many channels")

    @staticmethod
    def _check_same(prior: dict, s: TrainSettings) -> None:
        if architecture_of(prior) != s.architecture:
            raise CheckpointError(f"resume: the run was made with architecture = {architecture_of(prior)!r}, not "
                                  f"{s.architecture!r}")
        for key in ("recipe", "conditioning", "width", "frames_out"):
            if prior[key] != getattr(s, key):
                raise CheckpointError(f"resume: the run was made with {key} = {prior[key]!r}, not "
                                      f"{getattr(s, key)!r}")
        if prior["data_seed"] != s.seed:
            raise CheckpointError(f"resume: the run was made with seed = {prior['data_seed']}, not {s.seed}")

    # ------------------------------------------------------------------ batches
    def _batch(self, dataset, rng: np.random.Generator, **kw) -> tuple[torch.Tensor, ...]:
        idx = rng.integers(len(dataset), size=self.s.batch)
        columns = zip(*(dataset.item(int(i), rng, **kw) for i in idx))
        return tuple(torch.from_numpy(np.stack(a)).to(self.device).contiguous(memory_format=self.memory_format)
                     for a in columns)

    def step(self) -> list[float]:
        """One iteration: discriminator, generator, predictor. Returns the losses.

        Returns
        -------
        list of float
            The discriminator's, generator's (adversarial and L1) and predictor's losses
            of this iteration (NaN for a network not trained).
        """
        rng = np.random.default_rng([self.s.seed, self.iteration])
        if self.s.train == "all":
            self.G.train(), self.D.train()
            losses = self._gan_step(rng)
        else:  # the predictor alone; the generator is as loaded
            losses = [math.nan, math.nan, math.nan]
        if self.P is None:  # frames, sequence: the generator makes every frame
            loss_p = math.nan
        else:
            self.P.train()
            loss_p = self._predictor_step(rng)
        self.iteration += 1
        out = [*losses, loss_p]
        self.losses.append(out)
        return out

    def _gan_step(self, rng: np.random.Generator) -> list[float]:
        """One discriminator step and one generator step: (d, adversarial, L1) losses."""
        cond, real = self._batch(self.pairs, rng)
        paired = self.s.recipe == "paired"

        def judge(x):
            return self.D(torch.cat([x, cond], 1) if paired else x)

        fake = self.G(cond)
        ones = torch.ones(len(real), 1, device=self.device)
        zeros = torch.zeros_like(ones)
        self.opt["discriminator"].zero_grad(set_to_none=True)
        loss_d = self.bce(judge(real), ones) + self.bce(judge(fake.detach()), zeros)
        loss_d.backward()
        self.opt["discriminator"].step()

        self.opt["generator"].zero_grad(set_to_none=True)
        # the generator's step needs the discriminator's input gradient only: its weight
        # gradients (a third of its backward pass) would be computed and thrown away
        self.D.requires_grad_(False)
        loss_adv = self.bce(judge(fake), ones)
        fg = self.s.foreground_weight
        # bins above the floor (-1) in the true map or in the generated one: energy drawn where
        # there is none costs as much as energy missed (weighing the true map's alone made
        # spreading energy around an object cheap: blobs 2x the simulator's extent)
        w_real = 1.0 + fg * ((real > -1.0) | (fake.detach() > -1.0 + 2.0 * DRAWN)).float() if fg else 1.0
        loss_l1 = torch.mean(w_real * torch.abs(fake - real)) / (torch.mean(w_real) if fg else 1.0)
        if paired and self.s.peak_weight:
            # the same L1 on 4 x 4 max-pooled maps: a peak's level, not its bin (module docstring)
            pf, pr = (nn.functional.max_pool2d(x, PEAK_POOL) for x in (fake, real))
            w_p = 1.0 + fg * ((pr > -1.0) | (pf.detach() > -1.0 + 2.0 * DRAWN)).float() if fg else 1.0
            loss_l1 = loss_l1 + self.s.peak_weight * torch.mean(w_p * torch.abs(pf - pr)) / (
                torch.mean(w_p) if fg else 1.0)
        if paired and self.s.level_weight:
            loss_l1 = loss_l1 + self.s.level_weight * level_distance(fake, real, cond, self.s.conditioning, fg)
        if paired and self.s.profile_weight:
            loss_l1 = loss_l1 + self.s.profile_weight * level_distance(fake, real, cond, self.s.conditioning, fg,
                                                                       of="profiles")
        if paired and self.s.extent_weight:
            loss_l1 = loss_l1 + self.s.extent_weight * extent_distance(fake, real, cond, self.s.conditioning,
                                                                       self.source.dynamic_range)
        loss_g = loss_adv + (self.s.l1_weight * loss_l1 if paired else 0.0)
        loss_g.backward()
        self.D.requires_grad_(True)
        self.opt["generator"].step()
        return [loss_d.item(), loss_adv.item(), loss_l1.item()]

    def _predictor_step(self, rng: np.random.Generator) -> float:
        """One predictor step; some of its inputs the generator's frames
        (``predictor_on_generated``). Returns the loss."""
        fg = self.s.foreground_weight
        paired = self.s.recipe == "paired"
        p_gen = self.s.predictor_on_generated
        if p_gen > 0:
            x0, seq, cond = self._batch(self.seqs, rng, with_boxes=True)
            use = torch.from_numpy(rng.random(len(x0)) < p_gen).to(self.device)
            if bool(use.any()):
                was_training = self.G.training
                self.G.eval()  # as sample() makes the frames the predictor gets
                with torch.no_grad():
                    g = (self.G(cond[use]) + 1.0) / 2.0
                self.G.train(was_training)
                x0 = x0.clone()
                x0[use] = g
        else:
            x0, seq = self._batch(self.seqs, rng)
        self.opt["predictor"].zero_grad(set_to_none=True)
        z = self.P(x0, logits=True)
        # as the generator's: bins above the floor in the true or the predicted sequence
        w_seq = 1.0 + fg * ((seq > 0.0) | (z.detach() > _DRAWN_LOGIT)).float() if fg else 1.0
        if paired:  # binary cross-entropy on the logits against the [0, 1] targets
            loss_p = torch.mean(w_seq * nn.functional.binary_cross_entropy_with_logits(
                z, seq, reduction="none")) / (torch.mean(w_seq) if fg else 1.0)
        else:  # the paper's MSE
            loss_p = torch.mean(w_seq * (torch.sigmoid(z) - seq) ** 2) / (torch.mean(w_seq) if fg else 1.0)
        loss_p.backward()
        self.opt["predictor"].step()
        return loss_p.item()

    # -------------------------------------------------------------- checkpoints
    def config(self) -> dict:
        """The checkpoint's ``config.json`` for the run as it stands.

        Returns
        -------
        dict
            Format and versions, map shape, settings, dynamic range, radar, classes,
            box sizes, iteration and training seconds (with those of a pretrained
            checkpoint the run started from, under ``init`` and the ``total_`` keys).
        """
        s = asdict(self.s)
        return {
            "format": FORMAT, "format_version": FORMAT_VERSION, "package_version": __version__,
            "map_shape": list(self.source.map_shape), "width": self.s.width, "conditioning": self.s.conditioning,
            "recipe": self.s.recipe, "frames_out": self.s.frames_out, "architecture": self.s.architecture,
            "dynamic_range": self.source.dynamic_range.to_dict(), "power_unit": self.source.power_unit,
            "radar": json.loads(self.source.radar.to_json()), "classes": list(self.source.classes),
            "box_sizes": self.source.box_sizes(), "data_seed": self.s.seed, "iteration": self.iteration,
            "data": [p.name for p in self.source.paths], "settings": s, "train_seconds": self.seconds,
            "frame_period_s": self.source.radar.frame_period_s,
            "init": self.lineage,
            "total_iterations": self.iteration + (self.lineage["iterations"] if self.lineage else 0),
            "total_train_seconds": self.seconds + (self.lineage["train_seconds"] if self.lineage else 0.0),
            # sets learnt without their clean maps, and the denoiser that made their targets
            "measured": [p.name for p in self.measured],
            "denoiser": None if self.denoiser is None else str(self.denoiser),
        }

    def save(self) -> Path:
        """Write the checkpoint (weights, config, optimiser state and losses).

        Returns
        -------
        Path
            The checkpoint folder, ``<out>/checkpoint``; a resumed run continues from it
            exactly.
        """
        training = {"optimizers": {k: o.state_dict() for k, o in self.opt.items()},
                    "losses": torch.tensor(self.losses, dtype=torch.float64).reshape(-1, 4)}
        return save_checkpoint(self.out / "checkpoint", self.config(), self.networks, training)

    def run(self, progress=None) -> Path:
        """Train to ``settings.iterations`` (from where a resumed run stands).

        Saves a checkpoint every ``checkpoint_every`` iterations and at the end (or at
        ``time_limit_min``), sample grids every ``preview_every``, and the loss plot.

        Parameters
        ----------
        progress : callable, optional
            Called as ``progress(iteration, iterations, losses)`` after each step.

        Returns
        -------
        Path
            The checkpoint folder, ``<out>/checkpoint``.
        """
        self.out.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        began = start
        done0 = self.iteration
        limit = None if self.s.time_limit_min is None else 60.0 * self.s.time_limit_min
        while self.iteration < self.s.iterations:
            if limit is not None and time.perf_counter() - began > limit:
                self.log(f"time limit of {self.s.time_limit_min:g} min reached at iteration {self.iteration}")
                self.seconds += time.perf_counter() - start
                self.save()
                self.preview(self.out / f"samples_{self.iteration:06d}.png")
                break
            losses = self.step()
            if progress is not None:
                progress(self.iteration, self.s.iterations, losses)
            if self.iteration % self.s.preview_every == 0 or self.iteration == self.s.iterations:
                self.preview(self.out / f"samples_{self.iteration:06d}.png")
            if self.iteration % self.s.checkpoint_every == 0 or self.iteration == self.s.iterations:
                self.seconds += time.perf_counter() - start
                start = time.perf_counter()
                self.save()
        if self.iteration == done0 and not (self.out / "checkpoint").exists():
            self.save()
        self.loss_plot(self.out / "losses.png")
        return self.out / "checkpoint"

    # ------------------------------------------------------------------ pictures
    @torch.no_grad()
    def preview(self, png: Path, n: int = 4) -> None:
        """A grid: box maps, generated clean maps, the true ones, and the predictor's 5 frames.

        Parameters
        ----------
        png : Path
            The image to write.
        n : int
            Rows (training frames, the same every time).
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        rng = np.random.default_rng([self.s.seed, 2**31 - 1])  # the same frames every time
        cond, real = self._batch(self.pairs, rng)
        cond, real = cond[:n], real[:n]
        was = {name: net.training for name, net in self.networks.items()}
        for net in self.networks.values():
            net.eval()
        fake = self.G(cond)
        c = n_channels(self.s.conditioning)
        if self.P is None:  # box map of frame t, the generated frames, the true ones
            pics_of = [lambda i: cond[i, :c].sum(0)] + [lambda i, h=h: (fake[i, h] + 1) / 2
                                                        for h in range(fake.shape[1])]
            pics_of += [lambda i, h=h: (real[i, h] + 1) / 2 for h in range(real.shape[1])]
            titles = ["box map t"] + [f"gen t+{h}" for h in range(fake.shape[1])] + [
                f"true t+{h}" for h in range(real.shape[1])]
        else:
            frames = self.P((fake + 1) / 2)
            pics_of = [lambda i: cond[i].sum(0), lambda i: (fake[i, 0] + 1) / 2, lambda i: (real[i, 0] + 1) / 2]
            pics_of += [lambda i, h=h: frames[i, h] for h in range(frames.shape[1])]
            titles = ["box map", "generated", "true"] + [f"t+{k}" for k in range(frames.shape[1])]
        for name, net in self.networks.items():
            net.train(was[name])
        cols = len(pics_of)
        fig, axes = plt.subplots(len(cond), cols, figsize=(1.6 * cols, 1.6 * len(cond)), squeeze=False)
        for i in range(len(cond)):
            for j, pic in enumerate(pics_of):
                axes[i, j].imshow(pic(i).cpu().numpy(), origin="lower", cmap="viridis", vmin=0 if j else None,
                                  vmax=1 if j else None)
                axes[i, j].set_axis_off()
        for j, t in enumerate(titles):
            axes[0, j].set_title(t, fontsize=7)
        fig.suptitle(f"iteration {self.iteration} ({self.s.recipe}, {self.s.architecture})", fontsize=8)
        fig.savefig(png, dpi=70)
        plt.close(fig)

    def loss_plot(self, png: Path) -> None:
        """Plot the smoothed losses of the networks trained against iteration (log scale).

        Parameters
        ----------
        png : Path
            The image to write; nothing is written before the first iteration.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        if not self.losses:
            return
        a = np.asarray(self.losses)
        fig, ax = plt.subplots(figsize=(7, 3.5))
        p_loss = "predictor (BCE)" if self.s.recipe == "paired" else "predictor (MSE)"
        for k, label in enumerate(("discriminator (BCE)", "generator (BCE)", "generator L1", p_loss)):
            if ((k == 2 and self.s.recipe != "paired") or (k < 3 and self.s.train == "predictor")
                    or (k == 3 and self.P is None)):
                continue
            w = max(1, len(a) // 100)
            smooth = np.convolve(a[:, k], np.ones(w) / w, mode="valid")
            ax.plot(np.arange(len(smooth)) + w, smooth, label=label)
        ax.set(xlabel="iteration", ylabel="loss", yscale="log", title=f"{self.out.name}: {self.s.recipe}")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(png, dpi=80)
        plt.close(fig)


TARGETS_DIR = "targets"
"""The folder of a run holding the denoised targets of its measured sets."""


def denoised_target(out_dir: str | Path, k: int, source: str | Path) -> Path:
    """Where a run keeps the denoised targets of one of its measured sets
    (`neural_gen.denoiser.denoise_dataset`): a labelled set whose clean maps are the
    denoiser's, which ``sample(noise="scene:...")`` can take its scene from.

    Parameters
    ----------
    out_dir : str or Path
        The run's folder.
    k : int
        The measured set's place among the run's measured sets (from 0).
    source : str or Path
        The measured set.

    Returns
    -------
    Path
    """
    return Path(out_dir) / TARGETS_DIR / f"{k:02d}_{Path(source).stem}.denoised.h5"


def has_clean_maps(path: str | Path) -> bool:
    """Whether a dataset stores clean maps (without reading any).

    Parameters
    ----------
    path : str or Path
        A dataset in the project's format.

    Returns
    -------
    bool
    """
    from fmcw_sim.dataset import DatasetError, open_dataset

    try:
        with open_dataset(path) as r:
            return r.rd_clean_db is not None
    except DatasetError as exc:
        raise DataError(f"data: {exc}") from None


def architecture_of(config: dict) -> str:
    """A checkpoint config's architecture (``paper`` for those written before 0.8, which had no other).

    Parameters
    ----------
    config : dict
        A checkpoint's config.

    Returns
    -------
    str
        One of `ARCHITECTURES`.
    """
    return config.get("architecture", "paper")


def build_networks(settings, map_size: int) -> tuple[Generator, Discriminator, Predictor | None]:
    """The untrained networks of an architecture (CPU, float32).

    Parameters
    ----------
    settings : TrainSettings or dict
        What fixes the networks' shapes: ``architecture``, ``recipe``, ``conditioning``,
        ``width``, ``frames_out`` (a checkpoint's config holds them too).
    map_size : int
        The maps' side in bins (a multiple of 8).

    Returns
    -------
    generator, discriminator : nn.Module
    predictor : nn.Module or None
        None for the ``frames`` and ``sequence`` architectures (their generator makes
        every frame).
    """
    if isinstance(settings, TrainSettings):
        settings = settings.resolved()
    get = settings.get if isinstance(settings, dict) else lambda k, d=None: getattr(settings, k, d)
    arch = get("architecture", "paper") or "paper"
    if arch not in ARCHITECTURES:
        raise CheckpointError(f"architecture {arch!r} is not one of {', '.join(ARCHITECTURES)}")
    c, frames, width = n_channels(get("conditioning")), int(get("frames_out")), float(get("width"))
    paired = get("recipe") == "paired"
    if arch == "sequence":
        g = Generator(map_size=map_size, width=width, in_channels=frames * c, out_channels=frames)
        d = Discriminator(map_size=map_size, width=width, in_channels=frames * (1 + (c if paired else 0)))
        return g, d, None
    g = Generator(map_size=map_size, width=width, in_channels=c)
    d = Discriminator(map_size=map_size, width=width, in_channels=1 + (c if paired else 0))
    return g, d, (Predictor(map_size=map_size, width=width, frames_out=frames) if arch == "paper" else None)


def lineage_of(config: dict, path) -> dict:
    """The part of a pretrained checkpoint's config that a run started from it carries:
    where it came from, its total iterations and training seconds (its own and, for a
    checkpoint that was itself fine-tuned, its ancestors'), and its provenance text.

    Parameters
    ----------
    config : dict
        The pretrained checkpoint's config.
    path : str or Path
        Where it was read from.

    Returns
    -------
    dict
        ``checkpoint``, ``recipe``, ``conditioning`` (a fine-tune may change it for one
        of as many channels), ``package_version``, ``iterations``, ``train_seconds``,
        ``data``, ``provenance``.
    """
    iterations, seconds = chain_totals(config)
    return {"checkpoint": str(path), "recipe": config["recipe"], "conditioning": config["conditioning"],
            "package_version": config.get("package_version"),
            "iterations": iterations, "train_seconds": seconds, "data": list(config.get("data", [])),
            "provenance": config.get("provenance")}


def losses_finite(losses) -> bool:
    """True when every loss of every logged iteration is finite (no NaN or inf).

    Parameters
    ----------
    losses : iterable of iterables of float
        Rows of losses, one per iteration (as ``Trainer.losses``).
    """
    return all(math.isfinite(x) for row in losses for x in row)
