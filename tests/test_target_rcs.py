"""Calibrated target RCS (issue 11, part 1): the rendered total matches the published
77 GHz figures; the parts keep their aspect dependence and micro-Doppler."""

from __future__ import annotations

import numpy as np
import pytest

import fmcw_sim as fs
from fmcw_sim._src.calibration import aspect_averaged_rcs_dbsm, rendered_rcs_dbsm
from fmcw_sim._src.targets import BICYCLIST_RCS_DBSM, PEDESTRIAN_RCS_DBSM

PED = {"type": "pedestrian", "speed_mps": 1.4, "height_m": 1.75}
CYC = {"type": "cyclist", "speed_mps": 4.0, "n_spokes": 32}


def test_pedestrian_aspect_average_meets_the_published_figure():
    """-8.1 dBsm averaged over azimuth (Fortuny-Guasch & Chareau 2013; Yamada 2004, as
    MATLAB's backscatterPedestrian uses it): within 1 dB (the issue), 0.05 dB measured."""
    assert PEDESTRIAN_RCS_DBSM == -8.1
    assert aspect_averaged_rcs_dbsm(PED) == pytest.approx(-8.1, abs=1.0)
    # the unscaled models, as measured when the calibration was set (targets.py)
    assert aspect_averaged_rcs_dbsm({**PED, "rcs_model": "physical-optics"}) == pytest.approx(0.67, abs=0.05)
    assert aspect_averaged_rcs_dbsm({**PED, "rcs_model": "chen-ellipsoid"}) == pytest.approx(-0.36, abs=0.05)


@pytest.mark.parametrize("aspect, published", BICYCLIST_RCS_DBSM)
def test_cyclist_sectors_meet_the_published_figures(aspect, published):
    """Belgiovane & Chen (EuCAP 2016), as MATLAB's backscatterBicyclist uses them:
    front/rear -11.6, oblique -13.2, side -8.1 dBsm; within 1 dB per sector."""
    assert rendered_rcs_dbsm(CYC, aspect_deg=aspect) == pytest.approx(published, abs=1.0)


def test_calibration_keeps_the_parts_and_their_micro_doppler():
    """At a fixed aspect the calibrated map is the unscaled one plus a constant: every
    part keeps its share of the power (the micro-Doppler envelope is unchanged)."""
    def frame(model):
        sc = fs.scene_from_dict({"radar": {"preset": "tef810x-paper", "position_m": [0, 0, 1]}, "frames": 1,
                                 "noise": {"thermal": False}, "targets": [{**PED, "position_m": [8.0, 0.0, 0.0],
                                                                           "heading_deg": 180.0, "rcs_model": model}]})
        return fs.render_frame(sc, 0).rd_clean_db.astype(np.float64)
    cal, po = frame("calibrated"), frame("physical-optics")
    shown = po > po.max() - 60.0
    diff = (cal - po)[shown]
    assert np.ptp(diff) < 0.01 and np.mean(diff) == pytest.approx(-8.1 - 0.67, abs=0.01)


def test_unknown_rcs_model_names_the_field():
    with pytest.raises(fs.ConfigError) as info:
        fs.scene_from_dict({"radar": {"preset": "tef810x-paper"}, "frames": 1,
                            "targets": [{**PED, "position_m": [5.0, 0.0, 0.0], "rcs_model": "measured"}]})
    assert info.value.field == "targets[0].rcs_model"
    with pytest.raises(fs.ConfigError) as info:
        fs.dataset_config_from_dict({"radar": {"preset": "tef810x-paper"}, "cyclist": {"rcs_model": "x"}})
    assert info.value.field == "cyclist.rcs_model"
