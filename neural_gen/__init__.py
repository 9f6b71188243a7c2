"""neural_gen: the Generator-Predictor of de Oliveira & Bekooij (RadarConf 2020).

A box-conditioned GAN generator makes one clean range-Doppler frame, a convolutional
autoencoder predicts it and the next four, then noise drawn from empty maps is added.
Trained on the simulator's datasets (``fmcw_sim.dataset``), it writes datasets in the
same format (``source: neural``). Uses only ``fmcw_sim``'s public API.

Modules: :mod:`.networks` (Tables I and II), :mod:`.conditioning` (box maps),
:mod:`.data` (PyTorch datasets), :mod:`.checkpoint` (safetensors + JSON),
:mod:`.train` (recipes, trainer), :mod:`.sample` (the generation pipeline),
:mod:`.cli` (``neural-gen``).
"""

from fmcw_sim import __version__

__all__ = ["__version__"]
