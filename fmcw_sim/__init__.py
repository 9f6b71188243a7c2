"""fmcw_sim: a physics-backed FMCW radar simulator for range-Doppler data.

Importing this package loads numpy, scipy and pydantic only: no plotting, torch,
sionna or mitsuba (those load where a feature needs them: Sionna RT when a
``RaytraceBackend`` is made, i.e. for ``fidelity: raytrace``).

Typical use::

    import fmcw_sim as fs
    scene = fs.load_scene("scenes/point_targets.yaml")
    frame = fs.render_frame(scene, 0)          # frame.rd_db: (n_doppler, n_range) dBm
    fs.render_to_file(scene, "out.h5", preview="out.png")
"""

from ._src import __version__
from ._src.core.labels import rd_boxes
from ._src.core.paths import Paths, point_scatterer_paths
from ._src.core.processing import power_db, range_doppler_map, range_doppler_spectrum
from ._src.core.synthesis import synthesize_if, thermal_noise
from ._src.dataset import Dataset, DatasetWriter, read_dataset
from ._src.errors import ConfigError, DatasetError, FmcwSimError
from ._src.jobs import import_adc_to_file, render_dataset_to_file, render_to_file, write_preview
from ._src.measured import load_adc
from ._src.radar import PRESETS, RadarConfig, load_preset, radar_from_dict
from ._src.environment import Environment
from ._src.raytrace.backend import RaytraceBackend
from ._src.render import ALL_BACKENDS, AnalyticBackend, Frame, backend_for, render_frame
from ._src.scene import RaytraceConfig, Scene, load_radar, load_scene, scene_from_dict, scene_warnings
from ._src.randomize import DatasetConfig, dataset_config_from_dict, load_dataset_config
from ._src.spectrogram import Spectrogram, compute_spectrogram, save_spectrogram
from ._src.targets import CLASSES, CyclistTarget, PedestrianTarget, PointTarget

__all__ = [
    "ALL_BACKENDS", "AnalyticBackend", "CLASSES", "Environment", "RaytraceBackend", "RaytraceConfig", "backend_for", "ConfigError", "CyclistTarget", "Dataset", "DatasetConfig",
    "DatasetError", "DatasetWriter", "FmcwSimError", "Frame", "PRESETS", "Paths", "PedestrianTarget",
    "PointTarget", "RadarConfig", "Scene", "Spectrogram", "__version__", "compute_spectrogram",
    "dataset_config_from_dict", "load_dataset_config", "render_dataset_to_file", "save_spectrogram",
    "import_adc_to_file", "load_adc", "load_preset", "load_radar", "load_scene", "point_scatterer_paths",
    "power_db", "radar_from_dict", "range_doppler_map", "range_doppler_spectrum", "rd_boxes", "read_dataset",
    "render_frame", "render_to_file", "scene_from_dict", "scene_warnings", "synthesize_if", "thermal_noise",
    "write_preview",
]
