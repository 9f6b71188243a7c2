"""Implementation of fmcw_sim; the public API is re-exported by ``fmcw_sim``."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("fmcw-synth")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
