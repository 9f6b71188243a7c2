"""Behaviour is unchanged where nothing was asked to change: fixed seeds render the
arrays recorded in ``tests/data/golden_checksums.json`` (see ``tests/golden.py``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import golden

RECORDED = json.loads(golden.GOLDEN.read_text())


@pytest.mark.parametrize("case", golden.all_cases(), ids=lambda c: c[0])
def test_fixed_seed_renders_the_recorded_arrays(case, tmp_path):
    got = golden.render_case(case, tmp_path)
    want = RECORDED["cases"][case[0]]
    same_platform = RECORDED["platform"] == golden.platform_key()
    traced = case is golden.RAYTRACE_CASE
    if traced:  # not bit-reproducible (see golden.RAYTRACE_MAPS): the maps within a stated tolerance
        stored = np.load(golden.RAYTRACE_MAPS)
        for name, m in got["maps"].items():
            ref = stored[name].astype(np.float64)
            strong = ref >= ref.max() - golden.RAYTRACE_SPAN_DB  # below: float32 rounding
            assert np.abs(m.astype(np.float64) - ref)[strong].max() <= golden.RAYTRACE_TOLERANCE_DB, name
    for name in golden.ARRAYS:
        g, w = got[name], want[name]
        if traced and name in ("rd_db", "rd_clean_db"):
            continue
        assert (g["shape"], g["dtype"]) == (w["shape"], w["dtype"]), name
        if same_platform:
            assert g["sha256"] == w["sha256"], f"{case[0]}: {name} is no longer byte-identical"
        else:  # another BLAS kernel or CPU: last-bit differences only
            rtol = golden.FLOAT32_SCENE_RTOL if case[2].get("precision") == "float32" else 1e-6
            np.testing.assert_allclose([g["sum"], g["sumsq"]], [w["sum"], w["sumsq"]], rtol=rtol, err_msg=name)
