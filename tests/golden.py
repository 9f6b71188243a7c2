"""Golden checksums: the arrays that fixed seeds render must not change by accident.

The cases were recorded before the dataset-contract refactor (issue 9) and must
stay byte-identical after it: a refactor that moves code changes no number.

Byte identity holds for the same numpy and BLAS build on the same kind of CPU
(OpenBLAS picks its kernels by CPU, and a different summation order changes the
last bits). ``platform_key()`` records that; on another platform the test checks
each array against stored summary statistics to 1e-6 relative instead.

Regenerate (only when a change of numbers is intended, and say so in the commit)::

    python tests/golden.py --write [CASE ...]
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "data" / "golden_checksums.json"

#: an override key that sets every pedestrian's and cyclist's rcs_model
RCS = "targets.rcs_model"
#: the isotropic antennas the presets had until 0.7.0 (cases recorded before keep them)
ISO = {"radar": {"antenna_pattern": "isotropic", "azimuth_beamwidth_deg": None, "elevation_beamwidth_deg": None}}
#: (name, scene file, overrides); every case renders to a dataset file through the public API
SCENE_CASES = [
    ("points_rd_direct", "scenes/point_targets.yaml", {**ISO, "frames": 2, "fidelity": "rd-direct"}),
    ("points_frame", "scenes/point_targets.yaml", {**ISO, "frames": 2, "fidelity": "frame"}),
    ("points_chirp", "scenes/point_targets.yaml", {**ISO, "frames": 2, "fidelity": "chirp"}),
    ("points_sample", "scenes/point_targets.yaml", {**ISO, "frames": 1, "fidelity": "sample"}),
    ("points_chirp_f32", "scenes/point_targets.yaml",
     {**ISO, "frames": 1, "fidelity": "chirp", "precision": "float32"}),
    # the parts' own RCS (rcs_model: chen-ellipsoid), as recorded before the refactor
    ("pedestrian_chirp", "scenes/pedestrian_towards.yaml",
     {**ISO, "frames": 2, "fidelity": "chirp", RCS: "chen-ellipsoid"}),
    ("pedestrian_rd_direct", "scenes/pedestrian_towards.yaml", {**ISO, "frames": 2, "fidelity": "rd-direct",
                                                                RCS: "chen-ellipsoid"}),
    ("cyclist_chirp", "scenes/cyclist_towards.yaml",
     {**ISO, "frames": 1, "fidelity": "chirp", RCS: "chen-ellipsoid"}),
    ("cyclist_frame", "scenes/cyclist_towards.yaml",
     {**ISO, "frames": 1, "fidelity": "frame", RCS: "chen-ellipsoid"}),
    # the calibrated default (issue 11), recorded when it became the default
    ("pedestrian_chirp_calibrated", "scenes/pedestrian_towards.yaml", {**ISO, "frames": 2, "fidelity": "chirp"}),
    ("cyclist_chirp_calibrated", "scenes/cyclist_towards.yaml", {**ISO, "frames": 1, "fidelity": "chirp"}),
    # the presets' Gaussian antenna patterns (0.7.0), recorded when they became the default
    ("points_chirp_preset_pattern", "scenes/point_targets.yaml", {"frames": 1, "fidelity": "chirp"}),
    ("pedestrian_chirp_preset_pattern", "scenes/pedestrian_towards.yaml", {"frames": 1, "fidelity": "chirp"}),
    ("cyclist_rd_direct_preset_pattern", "scenes/cyclist_towards.yaml", {"frames": 1, "fidelity": "rd-direct"}),
]
#: ray traced at every chirp, re-traced every 32 chirps (set explicitly: defaults may change)
RAYTRACE_CASE = ("pedestrian_over_ground_raytrace", "scenes/pedestrian_over_ground.yaml",
                 {**ISO, "frames": 1, "fidelity": "chirp", "raytrace": {"retrace_every_chirps": 32},
                  RCS: "chen-ellipsoid"})
DATASET_CASE = ("paper_dataset_3x2", "scenes/paper_dataset.yaml",
                {**ISO, "n_sequences": 3, "frames": 2, "pedestrian": {"rcs_model": "chen-ellipsoid"},
                 "cyclist": {"rcs_model": "chen-ellipsoid"}})
ARRAYS = ("rd_db", "rd_clean_db", "boxes", "targets")
#: Sionna RT on the CPU is not bit-reproducible (float32 traces, thread order): two runs of
#: the same ray-traced frame differ by up to 1e-4 dB. Its maps are stored whole and
#: compared to RAYTRACE_TOLERANCE_DB; its labels (from the analytic geometry) exactly.
RAYTRACE_MAPS = GOLDEN.with_name("golden_raytrace_maps.npz")
RAYTRACE_TOLERANCE_DB = 1e-3
#: ... on the bins within this many dB of the map's peak: a float32 trace's rounding
#: (2^-24 relative per operation, -144 dB) sets the bins further down, and they change
#: with the CPU's vector unit (0.04 dB at -295 dB between two x86-64 machines)
RAYTRACE_SPAN_DB = 100.0
#: relative tolerance, on another platform, of the sum and sum of squares of the dB maps
#: of a scene computed in float32 (``precision: float32``): its maps hold bins 200+ dB
#: below their peak whose dB values are float32 rounding (5.6e-4 apart between an
#: OpenBLAS Haswell core and the recording machine's, 2026-12-18); float64 scenes' maps
#: agree to 1e-6
FLOAT32_SCENE_RTOL = 2e-3


def platform_key() -> str:
    return (f"{platform.machine()}|{platform.processor() or '?'}|numpy {np.__version__}|{_blas()}"
            f"|core {_blas_core()}|simd {_numpy_simd()}")


def _numpy_simd() -> str:
    """The widest of numpy's run-time dispatch targets this CPU has (X86_V3: AVX2, X86_V4:
    AVX-512): numpy's own loops (sin, cos, exp, ...) take other code paths on another one
    and give other last bits with the same numpy and OpenBLAS (the chirp-level scenes differed
    on an AVX-512 machine whose OpenBLAS core and key were the recording machine's)."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # a numpy without the introspection: the key says so
        return "?"
    have = [t for t in __cpu_dispatch__ if __cpu_features__.get(t)]
    return have[-1] if have else "baseline"


def _blas_core() -> str:
    """The kernel set OpenBLAS picked for this CPU (DYNAMIC_ARCH builds choose at load
    time: Haswell, SkylakeX, Zen, ...): the same numpy and OpenBLAS give other last bits
    on another core type, so byte-identity is only asked on the same one."""
    import ctypes
    import glob
    import os

    libs = glob.glob(os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs", "*openblas*"))
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                return fn().decode()
    return "?"


def _blas() -> str:
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return f"{cfg.get('name')} {cfg.get('version')}"
    except Exception:  # pragma: no cover - older numpy
        return "?"


def digest(arrays: dict[str, np.ndarray]) -> dict:
    out = {}
    for name in ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        out[name] = {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape),
                     "dtype": str(a.dtype), "sum": float(np.sum(a, dtype=np.float64)),
                     "sumsq": float(np.sum(np.square(a, dtype=np.float64)))}
    return out


def blas_threads() -> int:
    """OpenBLAS's default thread count here, one per core of the process's affinity: the
    count the records were made with. A matrix product's last bits depend on it, so every
    render of a case runs with it, whatever the caller set (a parallel test run gives its
    workers one thread each)."""
    import os

    return len(os.sched_getaffinity(0))


def render_case(case, tmp: Path, *, write_maps: bool = False) -> dict:
    """Render one case with the BLAS thread count of the records (:func:`blas_threads`)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=blas_threads(), user_api="blas"):
        return _render_case(case, tmp, write_maps=write_maps)


def _render_case(case, tmp: Path, *, write_maps: bool = False) -> dict:
    import fmcw_sim as fs

    name, path, overrides = case
    if case is DATASET_CASE:
        base = fs.load_dataset_config(ROOT / path).model_dump(mode="json")
        for k, v in overrides.items():
            base[k] = {**base[k], **v} if isinstance(v, dict) else v
        cfg = fs.dataset_config_from_dict(base)
        out = fs.render_dataset_to_file(cfg, tmp / f"{name}.h5")
    else:
        scene = fs.load_scene(ROOT / path)
        d = scene.to_dict()
        for k, v in overrides.items():
            if k == RCS:
                d["targets"] = [{**t, "rcs_model": v} if t["type"] != "point" else t for t in d["targets"]]
            else:
                d[k] = {**d.get(k, {}), **v} if isinstance(v, dict) else v
        scene = fs.scene_from_dict(d)
        out = fs.render_to_file(scene, tmp / f"{name}.h5")
    ds = fs.read_dataset(out)
    if case is RAYTRACE_CASE:
        maps = {"rd_db": ds.rd_db, "rd_clean_db": ds.rd_clean_db}
        if write_maps:
            np.savez_compressed(RAYTRACE_MAPS, **maps)
        return {**digest({"rd_db": ds.rd_db, "rd_clean_db": ds.rd_clean_db, "boxes": ds.boxes,
                          "targets": ds.targets}), "maps": maps}
    return digest({"rd_db": ds.rd_db, "rd_clean_db": ds.rd_clean_db, "boxes": ds.boxes, "targets": ds.targets})


def all_cases():
    return SCENE_CASES + [RAYTRACE_CASE, DATASET_CASE]


if __name__ == "__main__":
    # python tests/golden.py --write [CASE ...]: all cases, or only the named ones (the
    # others keep their recorded values)
    if "--write" not in sys.argv:
        sys.exit("usage: python tests/golden.py --write [CASE ...]")
    names = [a for a in sys.argv[1:] if a != "--write"]
    known = {c[0] for c in all_cases()}
    if set(names) - known:
        sys.exit(f"unknown case(s) {sorted(set(names) - known)}; known: {sorted(known)}")
    chosen = [c for c in all_cases() if not names or c[0] in names]
    data = json.loads(GOLDEN.read_text()) if names else {"cases": {}}
    if names and data["platform"] != platform_key():
        sys.exit("the recorded checksums come from another platform: rewrite them all (--write alone)")
    with tempfile.TemporaryDirectory() as tmp:
        cases = {c[0]: render_case(c, Path(tmp), write_maps=c is RAYTRACE_CASE) for c in chosen}
    cases.get(RAYTRACE_CASE[0], {}).pop("maps", None)
    data = {"platform": platform_key(), "cases": {**data["cases"], **cases}}
    GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}: {', '.join(cases)}")
