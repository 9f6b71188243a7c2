"""The Generator-Predictor's networks (de Oliveira & Bekooij, RadarConf 2020, Tables I and II).

Defaults are the paper's: 128 x 128 maps, the channel counts of the tables
(``width = 1``), one frame in and five out for the predictor. ``width`` scales every
channel count (0.5 halves them), ``map_size`` must be a multiple of 8.

Where the paper had to be interpreted (said at each place below):

* "Pad 0" with every output size equal to its input size: the convolutions are
  size-preserving (3 x 3 kernels, padding 1), as Keras' ``padding="same"``.
* "Deconvolutional layer" with unchanged sizes: a stride-1 transposed convolution
  (``ConvTranspose2d``, padding 1); the upsampling is the separate "Up Sampling 2x2"
  layer (nearest neighbour, Keras' ``UpSampling2D`` default).
* "Batch Normalization 0.78": Keras' momentum 0.78 (running = 0.78 running + 0.22
  batch) is PyTorch's ``momentum=0.22``.
* The generator's first deconvolution has no activation listed before its batch
  normalisation; the table lists ReLU after it, so ReLU follows the normalisation.
* The discriminator's first dense layer has no activation listed: ReLU (Keras users
  write ``Dense(128, activation="relu")``); its last layer outputs a logit, and the
  binary cross-entropy takes the sigmoid (``BCEWithLogitsLoss``, numerically the
  same as a sigmoid layer followed by BCE).
"""

from __future__ import annotations

import torch
from torch import nn

BN_MOMENTUM = 0.22
"""Keras' batch-norm momentum 0.78 in PyTorch's convention (1 - 0.78)."""


def _ch(n: int, width: float) -> int:
    return max(1, int(round(n * width)))


def _check_size(map_size: int, factor: int) -> None:
    if map_size < factor or map_size % factor:
        raise ValueError(f"map_size must be a positive multiple of {factor}, got {map_size}")


def _conv(c_in: int, c_out: int) -> nn.Conv2d:
    return nn.Conv2d(c_in, c_out, 3, padding=1)  # size-preserving ("Pad 0" with sizes kept)


def _deconv(c_in: int, c_out: int) -> nn.ConvTranspose2d:
    return nn.ConvTranspose2d(c_in, c_out, 3, padding=1)  # stride 1: size-preserving


class Generator(nn.Module):
    """Table I (a): a box map (``in_channels`` x M x M) to one clean map in [-1, 1] (tanh);
    with ``out_channels = F`` (the ``sequence`` architecture: the box maps of F frames in,
    ``in_channels = F x C``) the F clean frames, one per output channel.

    Shapes for M = 128, width 1 (batch first):

        input                      (B, C, 128, 128)
        conv 32, ReLU              (B, 32, 128, 128)
        max pool 2                 (B, 32, 64, 64)
        conv 64, ReLU              (B, 64, 64, 64)
        max pool 2                 (B, 64, 32, 32)
        conv 128, ReLU             (B, 128, 32, 32)
        conv 128, ReLU             (B, 128, 32, 32)
        up 2                       (B, 128, 64, 64)
        deconv 64, BN, ReLU        (B, 64, 64, 64)
        up 2                       (B, 64, 128, 128)
        deconv 32, BN, ReLU        (B, 32, 128, 128)
        deconv 1, tanh             (B, 1, 128, 128)   (B, F, 128, 128) with F out
    """

    def __init__(self, *, map_size: int = 128, width: float = 1.0, in_channels: int = 1, out_channels: int = 1):
        super().__init__()
        _check_size(map_size, 4)
        if in_channels < 1 or out_channels < 1:
            raise ValueError(f"in_channels and out_channels must be >= 1, got {in_channels}, {out_channels}")
        self.map_size, self.width, self.in_channels, self.out_channels = map_size, width, in_channels, out_channels
        c32, c64, c128 = _ch(32, width), _ch(64, width), _ch(128, width)
        self.net = nn.Sequential(
            _conv(in_channels, c32), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c32, c64), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c64, c128), nn.ReLU(),
            _conv(c128, c128), nn.ReLU(),
            nn.Upsample(scale_factor=2, mode="nearest"),
            _deconv(c128, c64), nn.BatchNorm2d(c64, momentum=BN_MOMENTUM), nn.ReLU(),
            nn.Upsample(scale_factor=2, mode="nearest"),
            _deconv(c64, c32), nn.BatchNorm2d(c32, momentum=BN_MOMENTUM), nn.ReLU(),
            _deconv(c32, out_channels), nn.Tanh(),
        )

    def forward(self, box_map: torch.Tensor) -> torch.Tensor:
        """Generate clean maps.

        Parameters
        ----------
        box_map : Tensor, shape (B, in_channels, M, M)
            Box maps (`neural_gen.conditioning.box_map`).

        Returns
        -------
        Tensor, shape (B, out_channels, M, M)
            Clean maps in [-1, 1].
        """
        return self.net(box_map)


class Discriminator(nn.Module):
    """Table I (b): a map (``in_channels`` x M x M; 1 for the paper, 1 + the conditioning's
    channels for the ``paired`` recipe) to one logit.

    Shapes for M = 128, width 1:

        input                      (B, C, 128, 128)
        conv 32, ReLU; pool 2      (B, 32, 64, 64)
        conv 64, ReLU; pool 2      (B, 64, 32, 32)
        conv 128, ReLU; pool 2     (B, 128, 16, 16)
        conv 256, ReLU             (B, 256, 16, 16)
        global average pool        (B, 256)
        dense 128, ReLU            (B, 128)
        dense 1 (logit)            (B, 1)
    """

    def __init__(self, *, map_size: int = 128, width: float = 1.0, in_channels: int = 1):
        super().__init__()
        _check_size(map_size, 8)
        self.map_size, self.width, self.in_channels = map_size, width, in_channels
        c32, c64, c128, c256 = _ch(32, width), _ch(64, width), _ch(128, width), _ch(256, width)
        self.features = nn.Sequential(
            _conv(in_channels, c32), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c32, c64), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c64, c128), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c128, c256), nn.ReLU(),
            nn.AdaptiveAvgPool2d(1), nn.Flatten(),
        )
        self.head = nn.Sequential(nn.Linear(c256, _ch(128, width)), nn.ReLU(), nn.Linear(_ch(128, width), 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Score maps as real or generated.

        Parameters
        ----------
        x : Tensor, shape (B, in_channels, M, M)
            Maps in [-1, 1] (with the box map's channels for the ``paired`` recipe).

        Returns
        -------
        Tensor, shape (B, 1)
            Logits: > 0 reads as real.
        """
        return self.head(self.features(x))


class Predictor(nn.Module):
    """Table II: one clean frame in [0, 1] (``frames_in`` x M x M) to ``frames_out`` frames
    in [0, 1] (sigmoid): the current frame and the next ``frames_out - 1``.

    Shapes for M = 128, width 1, 1 frame in, 5 out:

        input                      (B, 1, 128, 128)
        conv 32, ReLU; pool 2      (B, 32, 64, 64)
        conv 64, ReLU; pool 2      (B, 64, 32, 32)
        conv 128, ReLU             (B, 128, 32, 32)
        deconv 128, ReLU           (B, 128, 32, 32)
        up 2                       (B, 128, 64, 64)
        deconv 64, ReLU            (B, 64, 64, 64)
        up 2                       (B, 64, 128, 128)
        deconv 5, ReLU             (B, 5, 128, 128)
        conv 5, sigmoid            (B, 5, 128, 128)
    """

    def __init__(self, *, map_size: int = 128, width: float = 1.0, frames_in: int = 1, frames_out: int = 5):
        super().__init__()
        _check_size(map_size, 4)
        if frames_in < 1 or frames_out < 1:
            raise ValueError(f"frames_in and frames_out must be >= 1, got {frames_in}, {frames_out}")
        self.map_size, self.width, self.frames_in, self.frames_out = map_size, width, frames_in, frames_out
        c32, c64, c128 = _ch(32, width), _ch(64, width), _ch(128, width)
        self.net = nn.Sequential(
            _conv(frames_in, c32), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c32, c64), nn.ReLU(), nn.MaxPool2d(2),
            _conv(c64, c128), nn.ReLU(),
            _deconv(c128, c128), nn.ReLU(),
            nn.Upsample(scale_factor=2, mode="nearest"),
            _deconv(c128, c64), nn.ReLU(),
            nn.Upsample(scale_factor=2, mode="nearest"),
            _deconv(c64, frames_out), nn.ReLU(),
            _conv(frames_out, frames_out), nn.Sigmoid(),
        )

    def forward(self, frame: torch.Tensor, *, logits: bool = False) -> torch.Tensor:
        """Predict the current frame and the next ones.

        Parameters
        ----------
        frame : Tensor, shape (B, frames_in, M, M)
            Clean frame(s) in [0, 1].
        logits : bool
            Return the values before the final sigmoid (for a loss on logits, whose
            gradient does not vanish where the sigmoid saturates).

        Returns
        -------
        Tensor, shape (B, frames_out, M, M)
            Frames in [0, 1] (or logits).
        """
        z = self.net[:-1](frame)
        return z if logits else self.net[-1](z)
