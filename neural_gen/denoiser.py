"""The paper's 3-CAE denoiser (its reference [14], Fig. 3): noisy RD frames to clean ones.

Three convolutional autoencoders in parallel, one on each of three consecutive noisy
frames (t-1, t, t+1), whose outputs a 1 x 1 convolution fuses into one clean frame t.
The paper gives no layer table for it; each CAE here is a small encoder-decoder (two
3 x 3 convolutions with 2 x 2 pooling down, two transposed convolutions up; ``width``
scales the channels). Trained on one source's (noisy, clean) pairs with binary
cross-entropy on maps in [0, 1] of a stated `fmcw_sim.db.DynamicRange` (the clean maps
of simulated data are sparse: BCE's gradient does not vanish on the empty background
the way MSE's through a sigmoid does). At the first and last frame of a sequence the
missing neighbour is the frame itself.

Two users, one implementation:

* `compare.detector`'s paper detector denoises before its foreground detector;
* `neural-gen train` on labelled maps without clean twins (measured imports) makes the
  generator's clean targets with a denoiser trained on the simulator's (noisy, clean)
  pairs, as the paper cleaned its 1 898 measured frames before training its GAN
  (Section III-A): `train_on_dataset`, `save_denoiser` / `load_denoiser` (safetensors
  and JSON), `denoise_dataset` (a new dataset whose clean maps are the denoiser's).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from fmcw_sim.db import MAP_FLOOR_DB, DynamicRange
from torch import nn

class _Cae(nn.Module):
    """One convolutional autoencoder: (B, 1, H, W) -> (B, 1, H, W); H, W divisible by 4."""

    def __init__(self, width: float = 1.0):
        super().__init__()
        c1, c2 = max(4, round(16 * width)), max(4, round(32 * width))
        self.net = nn.Sequential(
            nn.Conv2d(1, c1, 3, padding=1), nn.ReLU(),                 # (c1, H, W)
            nn.MaxPool2d(2),                                           # (c1, H/2, W/2)
            nn.Conv2d(c1, c2, 3, padding=1), nn.ReLU(),                # (c2, H/2, W/2)
            nn.MaxPool2d(2),                                           # (c2, H/4, W/4)
            nn.ConvTranspose2d(c2, c1, 2, stride=2), nn.ReLU(),        # (c1, H/2, W/2)
            nn.ConvTranspose2d(c1, c1, 2, stride=2), nn.ReLU(),        # (c1, H, W)
            nn.Conv2d(c1, 1, 3, padding=1),                            # (1, H, W)
        )

    def forward(self, x):
        return self.net(x)


class Denoiser(nn.Module):
    """Three CAEs on frames t-1, t, t+1 (channels of the input), fused by a 1 x 1
    convolution into the logits of the clean frame t: (B, 3, H, W) -> (B, 1, H, W)."""

    def __init__(self, width: float = 1.0):
        super().__init__()
        self.caes = nn.ModuleList(_Cae(width) for _ in range(3))
        self.fuse = nn.Conv2d(3, 1, 1)

    def forward(self, x):
        """Denoise frame t from frames t-1, t and t+1.

        Parameters
        ----------
        x : Tensor, shape (B, 3, H, W)
            Noisy frames in [0, 1]; H and W divisible by 4.

        Returns
        -------
        Tensor, shape (B, 1, H, W)
            Logits of the clean frame t (a sigmoid gives [0, 1]).
        """
        return self.fuse(torch.cat([cae(x[:, i:i + 1]) for i, cae in enumerate(self.caes)], dim=1))


def triplets(seq: np.ndarray) -> np.ndarray:
    """(F, H, W) frames -> (F, 3, H, W): each frame with its neighbours (edge frames repeat).

    Parameters
    ----------
    seq : ndarray, shape (F, H, W)
        One sequence.

    Returns
    -------
    ndarray, shape (F, 3, H, W)
        Frames t-1, t, t+1 as channels: the `Denoiser`'s input.
    """
    idx = np.arange(len(seq))
    return np.stack([seq[np.maximum(idx - 1, 0)], seq, seq[np.minimum(idx + 1, len(seq) - 1)]], axis=1)


@dataclass(frozen=True)
class DenoiserSettings:
    """How a `Denoiser` is trained (`train_denoiser`).

    Attributes
    ----------
    epochs : int
        Passes over the training frames.
    batch : int
        Frames per optimiser step.
    learning_rate : float
        Adam's learning rate.
    width : float
        Channel multiplier of the autoencoders.
    foreground_weight : float
        Weight of the bins whose clean target is above 0 (objects are a few % of a map).
    """

    epochs: int = 8
    batch: int = 16
    learning_rate: float = 1e-3
    width: float = 1.0
    #: weight of the bins whose clean target is above 0 (objects are a few % of a map)
    foreground_weight: float = 10.0


def train_denoiser(noisy_unit: np.ndarray, clean_unit: np.ndarray, settings: DenoiserSettings, *,
                   seed: int, device: str | torch.device = "cpu", log=None) -> tuple[Denoiser, float]:
    """Train a `Denoiser` on sequences of (noisy, clean) maps in [0, 1].

    Binary cross-entropy on logits, with the clean maps' non-zero bins weighted by
    ``settings.foreground_weight``; Adam.

    Parameters
    ----------
    noisy_unit, clean_unit : ndarray, shape (S, F, H, W)
        Maps in [0, 1] of one stated dynamic range.
    settings : DenoiserSettings
        Width, epochs, batch, learning rate, foreground weight.
    seed : int
        Seeds the initial weights and the batches.
    device : str or torch.device
    log : callable, optional
        Called with a line per epoch.

    Returns
    -------
    net : Denoiser
        In eval mode.
    seconds : float
        Training wall-clock time (s).
    """
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    x = np.concatenate([triplets(s) for s in noisy_unit]).astype(np.float32)     # (S F, 3, H, W)
    y = clean_unit.reshape(-1, 1, *clean_unit.shape[-2:]).astype(np.float32)      # (S F, 1, H, W)
    # channels-last memory: 1.6x faster training steps on CPU (oneDNN; benchmarks/detector_cost.py)
    net = Denoiser(settings.width).to(device, memory_format=torch.channels_last)
    opt = torch.optim.Adam(net.parameters(), lr=settings.learning_rate)
    for epoch in range(settings.epochs):
        order = rng.permutation(len(x))
        total = 0.0
        for i in range(0, len(order), settings.batch):
            j = order[i:i + settings.batch]
            xb = torch.from_numpy(x[j]).to(device).contiguous(memory_format=torch.channels_last)
            yb = torch.from_numpy(y[j]).to(device).contiguous(memory_format=torch.channels_last)
            w = 1.0 + (settings.foreground_weight - 1.0) * (yb > 0).float()
            loss = nn.functional.binary_cross_entropy_with_logits(net(xb), yb, weight=w)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(j)
        if log is not None:
            log(f"denoiser epoch {epoch + 1}/{settings.epochs}: loss {total / len(x):.4f}")
    net.eval()
    return net, time.perf_counter() - t0


@torch.no_grad()
def denoise(net: Denoiser, noisy_unit: np.ndarray, *, batch: int = 64,
            device: str | torch.device = "cpu") -> np.ndarray:
    """Clean frames in [0, 1] (S, F, H, W) from noisy sequences in [0, 1] (S, F, H, W).

    Parameters
    ----------
    net : Denoiser
    noisy_unit : ndarray, shape (S, F, H, W)
        Noisy maps in [0, 1].
    batch : int
        Frames per forward pass.
    device : str or torch.device

    Returns
    -------
    ndarray of float32, shape (S, F, H, W)
    """
    x = np.concatenate([triplets(s) for s in noisy_unit]).astype(np.float32)
    net = net.to(memory_format=torch.channels_last)
    out = [torch.sigmoid(net(torch.from_numpy(x[i:i + batch]).to(device).contiguous(
        memory_format=torch.channels_last))).cpu().numpy() for i in range(0, len(x), batch)]
    return np.concatenate(out)[:, 0].reshape(noisy_unit.shape)




# ------------------------------------------------------------------ a denoiser as data
DENOISER_FORMAT = "neural_gen.denoiser"
"""The ``format`` of a saved denoiser's ``config.json``."""
DENOISER_FORMAT_VERSION = 1
"""The version of that format this neural_gen reads and writes."""
_DENOISER_REQUIRED = ("format", "format_version", "width", "dynamic_range", "map_shape", "power_unit")


def save_denoiser(directory: str | Path, net: Denoiser, config: dict) -> Path:
    """Write a denoiser: ``denoiser.safetensors`` (weights only) and ``config.json``,
    atomically (`neural_gen.checkpoint.save_checkpoint`'s folder swap).

    Parameters
    ----------
    directory : str or Path
        The folder to write.
    net : Denoiser
    config : dict
        At least ``width``, ``dynamic_range`` (a `DynamicRange`'s dict), ``map_shape``
        and ``power_unit``; ``format`` and ``format_version`` are added.

    Returns
    -------
    Path
        ``directory``.
    """
    from .checkpoint import write_folder

    config = {**config, "format": DENOISER_FORMAT, "format_version": DENOISER_FORMAT_VERSION}
    missing = [k for k in _DENOISER_REQUIRED if k not in config]
    if missing:
        raise ValueError(f"denoiser config lacks {missing}")
    return write_folder(directory, config, {"denoiser": net})


def load_denoiser(directory: str | Path, device: str | torch.device = "cpu") -> tuple[Denoiser, dict, DynamicRange]:
    """Read a denoiser written by `save_denoiser` (safetensors only: a pickle is refused).

    Parameters
    ----------
    directory : str or Path
        The denoiser's folder.
    device : str or torch.device

    Returns
    -------
    net : Denoiser
        In eval mode, on ``device``.
    config : dict
    dynamic_range : DynamicRange
        The range its maps are normalised with.

    Raises
    ------
    neural_gen.checkpoint.CheckpointError
        No such folder, not a denoiser, another format version, or weights that are
        missing, a pickle or do not fit.
    """
    from .checkpoint import CheckpointError, load_weights, read_format_config

    directory = Path(directory)
    path = directory / "config.json"
    if not path.is_file():
        raise CheckpointError(f"denoiser: {directory} holds no config.json (a folder written by neural-gen "
                              "train-denoiser)")
    config = read_format_config(path, DENOISER_FORMAT, DENOISER_FORMAT_VERSION, _DENOISER_REQUIRED, "denoiser: ")
    net = Denoiser(float(config["width"]))
    load_weights(directory, "denoiser", net)
    return net.to(device).eval(), config, DynamicRange(**config["dynamic_range"])


def train_on_dataset(paths, out_dir: str | Path, settings: DenoiserSettings = DenoiserSettings(), *, seed: int = 0,
                     dynamic_range: DynamicRange | None = None, device: str = "cpu", log=print) -> Path:
    """Train a denoiser on the (noisy, clean) pairs of simulated datasets and save it.

    Parameters
    ----------
    paths : sequence of paths
        Datasets with clean maps, of one radar and power unit (the simulator's).
    out_dir : str or Path
        The denoiser's folder (`save_denoiser`); must not exist or be empty.
    settings : DenoiserSettings
    seed : int
    dynamic_range : DynamicRange, optional
        Default: 60 dB below the clean maps' peak (the generator's default,
        `neural_gen.data.MapSource`).
    device : str
    log : callable

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    neural_gen.data.DataError
        A dataset without clean maps, or datasets of different radars.
    FileExistsError
        ``out_dir`` exists and is not empty.
    """
    from .data import MapSource

    out = Path(out_dir)
    if out.exists() and any(out.iterdir()):
        raise FileExistsError(f"out: {out} exists and is not empty")
    src = MapSource(paths, dynamic_range=dynamic_range)
    dr = src.dynamic_range
    noisy = np.concatenate([np.asarray(r.rd_db[:], np.float32) for r in src.readers])
    clean = np.concatenate([np.asarray(r.rd_clean_db[:], np.float32) for r in src.readers])
    net, seconds = train_denoiser(dr.to_unit(noisy), dr.to_unit(clean), settings, seed=seed, device=device, log=log)
    config = {"width": settings.width, "dynamic_range": dr.to_dict(), "map_shape": list(src.map_shape),
              "power_unit": src.power_unit, "settings": asdict(settings), "seed": seed, "train_seconds": seconds,
              "data": [p.name for p in src.paths], "frames": int(noisy.shape[0] * noisy.shape[1])}
    save_denoiser(out, net.cpu(), config)
    log(f"denoiser: {out} ({noisy.shape[0]} sequences, {seconds:.0f} s)")
    return out


def denoise_dataset(denoiser: str | Path, source: str | Path, out: str | Path, *, device: str = "cpu",
                    log=print) -> Path:
    """A copy of a labelled dataset whose clean maps are the denoiser's output: the
    generator's targets for maps that have no clean twin (measured ones).

    Only the source's noisy maps, boxes and truth rows are read, never its clean maps
    (a set treated as measured may hold them: the budget curve hides them). Bins under
    the first 8-bit step of the denoiser's range read ``MAP_FLOOR_DB``, as the
    generator's empty bins (`neural_gen.sample.clean_frames`).

    Parameters
    ----------
    denoiser : str or Path
        A denoiser folder (`save_denoiser`) of the source's map shape and power unit.
    source : str or Path
        A dataset with boxes (an ``import-rd`` import, or any labelled set).
    out : str or Path
        The dataset to write (atomic; an existing one is replaced only once the new
        one is whole).
    device : str
    log : callable

    Returns
    -------
    Path
        ``out``: noisy maps, boxes and truths of ``source``, clean maps denoised;
        ``extra`` names the denoiser and the source.

    Raises
    ------
    neural_gen.checkpoint.CheckpointError
        The denoiser cannot be read.
    neural_gen.data.DataError
        The source has no boxes, or another map shape or power unit than the denoiser.
    """
    from fmcw_sim.dataset import DatasetAttrs, DatasetError, DatasetWriter, open_dataset

    from .data import DataError

    net, config, dr = load_denoiser(denoiser, device)
    try:
        src = open_dataset(source)
    except DatasetError as exc:
        raise DataError(f"data: {exc}") from None
    name = Path(source).name
    if tuple(src.map_shape) != tuple(config["map_shape"]):
        raise DataError(f"data: {name} holds {src.map_shape} maps, the denoiser was trained on "
                        f"{tuple(config['map_shape'])}")
    if src.attrs.power_unit != config["power_unit"]:
        raise DataError(f"data: {name} is in {src.attrs.power_unit!r}, the denoiser's maps in "
                        f"{config['power_unit']!r}")
    if len(src.boxes) == 0:
        raise DataError(f"data: {name} holds no boxes: the generator learns box-conditioned maps")
    a = src.attrs
    attrs = DatasetAttrs(source=a.source, radar=a.radar, generator=a.generator, backend=a.backend,
                         fidelity=a.fidelity, power_unit=a.power_unit, seed=a.seed, scene_yaml=a.scene_yaml,
                         precision=a.precision,
                         extra={**dict(a.extra), "clean_maps": "denoised", "denoised_from": name,
                                "denoiser": Path(denoiser).name, "denoiser_data": json.dumps(config.get("data", []))})
    t0 = time.perf_counter()
    with DatasetWriter(out, attrs, src.shape, range_m=src.range_m, velocity_mps=src.velocity_mps,
                       resume=False) as w:
        for s in range(src.n_sequences):
            noisy = np.asarray(src.rd_db[s], np.float32)
            unit = denoise(net, dr.to_unit(noisy)[None], device=device)[0]
            clean = dr.from_unit(unit).astype(np.float32)
            clean[unit < 1.0 / 255.0] = MAP_FLOOR_DB
            for f in range(src.n_frames):
                w.write_frame(s, f, noisy[f], clean[f], boxes=src.frame_boxes(s, f), targets=src.frame_targets(s, f))
        path = w.commit()
    log(f"denoised {name} -> {path} ({src.n_sequences} sequences, {time.perf_counter() - t0:.1f} s)")
    return path
