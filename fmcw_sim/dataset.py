"""The dataset format of the project: one layout for simulated, neural and measured maps.

Write with :class:`DatasetWriter` (atomic, resumable; it owns every table), read
lazily with :func:`open_dataset` or eagerly with :func:`read_dataset`. The file
attributes are a :class:`DatasetAttrs`. See :mod:`fmcw_sim._src.dataset` for the
layout.
"""

from ._src.dataset import (BACKENDS, FIDELITIES, FORMAT_VERSION, PRECISIONS, SOURCES, Dataset, DatasetAttrs,
                           DatasetReader, DatasetWriter, LazyArray, cost_device, open_dataset, partial_path,
                           read_dataset, sequence_table)
from ._src.errors import DatasetError

__all__ = ["BACKENDS", "FIDELITIES", "FORMAT_VERSION", "PRECISIONS", "SOURCES", "Dataset", "DatasetAttrs",
           "DatasetError", "DatasetReader", "DatasetWriter", "LazyArray", "cost_device", "open_dataset",
           "partial_path", "read_dataset", "sequence_table"]
