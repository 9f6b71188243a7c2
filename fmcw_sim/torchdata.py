"""PyTorch datasets over the project's format (imports torch; ``import fmcw_sim`` does not).

``RDFrames(paths, frames=1)`` reads HDF5 files and Zarr stores of any source lazily;
``collate_frames`` batches its items. See :mod:`fmcw_sim._src.torchdata`.
"""

from ._src.torchdata import FIELDS, RDFrames, collate_frames

__all__ = ["FIELDS", "RDFrames", "collate_frames"]
