"""Checkpoints that are data, never code.

A checkpoint is a directory:

    config.json              what the networks are and what they were trained on
    generator.safetensors    weights (and batch-norm buffers) of each network
    discriminator.safetensors
    predictor.safetensors
    training.pt              optimiser states and the losses so far (optional: only
                             to resume), read with ``torch.load(weights_only=True)``

Weights go through safetensors (a JSON header and raw tensors: nothing executes on
load); ``config.json`` is plain JSON. The optimiser file is a torch archive, loaded
with ``weights_only=True``, which refuses any pickled object that is not a tensor or
a plain container. A weights file that is not safetensors (a pickle renamed, say) is
refused with a clear error, as is a checkpoint of another format version or map size.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

FORMAT = "neural_gen.checkpoint"
"""The ``format`` key of every checkpoint's ``config.json``."""
FORMAT_VERSION = 1
"""The checkpoint layout this module writes and reads."""
NETWORKS = ("generator", "discriminator", "predictor")
"""The networks of a checkpoint, each a ``<name>.safetensors`` file."""
REQUIRED = ("format", "format_version", "package_version", "map_shape", "width", "conditioning", "recipe",
            "frames_out", "dynamic_range", "power_unit", "radar", "data_seed", "iteration")
"""Config keys every checkpoint has."""


class CheckpointError(ValueError):
    """A checkpoint that is missing, corrupt, unsafe or does not fit."""


DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "default"
"""The checkpoint shipped inside the package (weights and config only, no training state)."""


def default_checkpoint() -> Path:
    """The shipped checkpoint's directory (an error naming how to get one if it is absent)."""
    if not (DEFAULT_CHECKPOINT / "config.json").is_file():
        raise CheckpointError(f"checkpoint: none given and no shipped one at {DEFAULT_CHECKPOINT}: give a "
                              "checkpoint directory (RUN_DIR/checkpoint, which neural-gen train writes)")
    return DEFAULT_CHECKPOINT


def _pickle_magic(path: Path) -> bool:
    with open(path, "rb") as fh:
        head = fh.read(2)
    return head[:1] == b"\x80" or head == b"PK"  # pickle protocol 2+ or a zip (torch.save) archive


def save_checkpoint(directory: str | Path, config: dict, networks: dict[str, torch.nn.Module],
                    training: dict | None = None) -> Path:
    """Write a checkpoint atomically: into a temporary sibling, then renamed over
    ``directory`` (an older checkpoint there is replaced only once the new one is whole).

    Parameters
    ----------
    directory : str or Path
        The checkpoint folder.
    config : dict
        Written as ``config.json``; must hold the keys of ``REQUIRED``.
    networks : dict of str to torch.nn.Module
        Each written as ``<name>.safetensors`` (weights only: nothing that runs code
        when loaded).
    training : dict, optional
        Optimiser states and loss history, written as ``training.pt`` (tensors and
        plain containers), for an exact resume.

    Returns
    -------
    Path
        ``directory``.

    Raises
    ------
    ValueError
        ``config`` lacks a required key.
    """
    missing = [k for k in REQUIRED if k not in config]
    if missing:
        raise ValueError(f"checkpoint config lacks {missing}")
    return write_folder(directory, config, networks, training)


def write_folder(directory: str | Path, config: dict, networks: dict[str, torch.nn.Module],
                 training: dict | None = None) -> Path:
    """Write ``config.json``, a ``<name>.safetensors`` per network and an optional
    ``training.pt`` into a temporary sibling of ``directory``, then rename it over
    ``directory`` (an older folder there is replaced only once the new one is whole).

    Parameters
    ----------
    directory : str or Path
    config : dict
        JSON-serialisable.
    networks : dict of str to torch.nn.Module
    training : dict, optional
        Tensors and plain containers.

    Returns
    -------
    Path
        ``directory``.
    """
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", dir=directory.parent))
    try:
        (tmp / "config.json").write_text(json.dumps(config, indent=1, sort_keys=True) + "\n")
        for name, net in networks.items():
            state = {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}
            save_file(state, str(tmp / f"{name}.safetensors"))
        if training is not None:
            torch.save(training, tmp / "training.pt")
        for f in tmp.iterdir():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        old = None
        if directory.exists():
            old = directory.with_name(f".{directory.name}.old")
            if old.exists():
                shutil.rmtree(old)
            directory.rename(old)
        tmp.rename(directory)
        if old is not None:
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return directory


def load_config(directory: str | Path) -> dict:
    """The checked ``config.json`` of a checkpoint.

    Parameters
    ----------
    directory : str or Path
        A checkpoint folder.

    Returns
    -------
    dict

    Raises
    ------
    CheckpointError
        No such folder, no or invalid ``config.json``, another format, a missing key
        or another ``format_version``.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise CheckpointError(f"checkpoint {str(directory)!r} does not exist (a directory with config.json and "
                              "*.safetensors)")
    path = directory / "config.json"
    if not path.is_file():
        raise CheckpointError(f"{directory}: no config.json: not a checkpoint")
    return read_format_config(path, FORMAT, FORMAT_VERSION, REQUIRED)


def read_format_config(path: Path, fmt: str, version: int, required, prefix: str = "") -> dict:
    """A ``config.json`` of one of neural_gen's folder formats, checked: valid JSON, its
    ``format``, every required key, its ``format_version``.

    Parameters
    ----------
    path : Path
        The file.
    fmt : str
        The ``format`` it must name.
    version : int
        The ``format_version`` this neural_gen reads.
    required : sequence of str
        Keys it must hold.
    prefix : str
        Put before each error (the parameter the folder came in, e.g. ``"denoiser: "``).

    Returns
    -------
    dict

    Raises
    ------
    CheckpointError
        Invalid JSON, another format, a missing key or another version.
    """
    try:
        config = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{prefix}{path}: not valid JSON ({exc})") from None
    if not isinstance(config, dict) or config.get("format") != fmt:
        raise CheckpointError(f"{prefix}{path}: not a {fmt} configuration")
    missing = [k for k in required if k not in config]
    if missing:
        raise CheckpointError(f"{prefix}{path}: lacks {', '.join(missing)}")
    if config["format_version"] != version:
        raise CheckpointError(f"{prefix}{path}: format_version {config['format_version']!r}; this neural_gen reads "
                              f"version {version}")
    return config


def chain_totals(config: dict) -> tuple[int, float]:
    """A checkpoint's training iterations and seconds, with those of the runs it was
    fine-tuned from (``total_*``, written since 0.7.1; a checkpoint without them: its
    own run's).

    Parameters
    ----------
    config : dict
        A checkpoint's config (`load_config`).

    Returns
    -------
    iterations : int
    seconds : float
        Training wall-clock seconds (s).
    """
    return (int(config.get("total_iterations", config["iteration"])),
            float(config.get("total_train_seconds", config.get("train_seconds", 0.0))))


def load_weights(directory: str | Path, name: str, net: torch.nn.Module) -> None:
    """Load ``name``.safetensors into ``net`` (strict: every tensor, the right shapes).

    Parameters
    ----------
    directory : str or Path
        A checkpoint folder.
    name : str
        ``"generator"``, ``"discriminator"`` or ``"predictor"``.
    net : torch.nn.Module
        A network built with the checkpoint's configuration; loaded in place.

    Raises
    ------
    CheckpointError
        The file is missing, is a pickle (refused: it could run code), is not
        safetensors, or does not fit ``net``.
    """
    path = Path(directory) / f"{name}.safetensors"
    if not path.is_file():
        raise CheckpointError(f"{path.parent}: {path.name} is missing")
    if _pickle_magic(path):
        raise CheckpointError(f"{path}: holds a pickle or torch archive, not safetensors: refused (a pickle "
                              "can run code when loaded)")
    try:
        state = load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: not a readable safetensors file ({exc})") from None
    try:
        net.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise CheckpointError(f"{path}: does not fit the configured network ({str(exc).splitlines()[0]})") from None


def load_training(directory: str | Path) -> dict | None:
    """The optimiser states and loss history, or None when the checkpoint has none.

    Parameters
    ----------
    directory : str or Path
        A checkpoint folder.

    Returns
    -------
    dict or None
        ``optimizers`` (state dicts by network) and ``losses`` (a float64 tensor
        (iterations, 4)).

    Raises
    ------
    CheckpointError
        ``training.pt`` holds anything but tensors and plain containers.
    """
    path = Path(directory) / "training.pt"
    if not path.is_file():
        return None
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # weights_only refuses pickled objects: UnpicklingError and kin
        raise CheckpointError(f"{path}: refused ({type(exc).__name__}: {str(exc).splitlines()[0][:200]}); "
                              "training state holds tensors and plain containers only") from None
