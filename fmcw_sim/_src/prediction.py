"""Predicted error of each fidelity level, from a scene's kinematics only.

Used by ``fidelity: auto`` (and by the ray tracer's default re-tracing interval,
which takes what the level leaves of the error budget). Evaluates the direct paths
at two instants per frame, never a synthesis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import constants

from .backend import AnalyticBackend
from .scene import Scene

#: levels in order of cost (cheapest first); ``auto`` resolves to one of them
LEVELS = ("rd-direct", "frame", "chirp", "sample")
"""Fidelity levels in order of cost, cheapest first; ``auto`` resolves to one of them."""


# Error model: mean |dB error| on the target region against ``sample`` as a function
# of what each approximation neglects, fitted on point targets (single scatterers
# swept in speed 0.3-6 m/s and acceleration 2-50 m/s^2 on the paper preset) so that
# every measured point lies below the curve, then checked on the pedestrian and
# cyclist scenes of benchmarks/fidelity_tradeoff.py:
#   range migration m (bins per frame):  0.60 m^2 + 0.25 m^4   (frame, rd-direct)
#   Doppler drift d (bins per frame):    0.07 d^0.8 (frame: its beat frequency keeps
#                                        the mid-frame Doppler term),
#                                        0.12 d^2 + 0.09 d^4 (rd-direct)
#   quadratic phase inside a chirp q = S (2 v / c) T_adc^2 (cycles): 15 q + 0.005 (chirp)
MIGRATION_DB = (0.60, 0.25)
DRIFT_FRAME_DB = (0.07, 0.8)
DRIFT_RD_DB = (0.12, 0.09)
CHIRP_DB = (15.0, 0.005)
#: instants per frame at which the paths' power is looked at (their weights)
_WEIGHT_INSTANTS = 5
#: floor for float32 (rounding of complex64 products and FFTs)
FLOAT32_DB = 0.002


@dataclass(frozen=True)
class Prediction:
    """Predicted error of each level against ``sample`` and the scene figures behind it.

    Attributes
    ----------
    errors_db : dict of str to float
        Predicted mean error on the target region (dB), by level.
    migration_bins : float
        Range migration over a frame, in range bins (the worst target's and frame's).
    drift_bins : float
        Doppler drift over a frame, in Doppler bins (the worst).
    chirp_phase_cycles : float
        The intra-chirp phase term ``S 2 v T_adc^2 / c`` in cycles (the worst).
    """

    errors_db: dict[str, float]
    migration_bins: float  # worst target's
    drift_bins: float
    chirp_phase_cycles: float

    def pick(self, tolerance_db: float, levels: tuple[str, ...] = LEVELS) -> tuple[str, str]:
        """The cheapest of ``levels`` within tolerance, and why.

        Parameters
        ----------
        tolerance_db : float
            The largest predicted mean error allowed (dB).
        levels : tuple of str
            Candidate levels, cheapest first.

        Returns
        -------
        level : str
            The level picked; ``"sample"`` (the reference) when none is within tolerance.
        why : str
            A sentence giving the predicted errors and the motion behind them.
        """
        for level in levels:
            if self.errors_db[level] <= tolerance_db:
                cheaper = [f"{lv} {self.errors_db[lv]:.2f} dB" for lv in levels[:levels.index(level)]]
                why = (f"predicted error {self.errors_db[level]:.3f} dB <= tolerance {tolerance_db:.3g} dB "
                       f"(range migration {self.migration_bins:.2f} bins, Doppler drift {self.drift_bins:.2f} "
                       f"bins per frame)")
                if cheaper:
                    why += "; cheaper levels predicted over tolerance: " + ", ".join(cheaper)
                return level, why
        return "sample", "every approximation is predicted over tolerance: the reference"


def _level_errors(mig: float, drift: float, q: float) -> dict[str, float]:
    migration = MIGRATION_DB[0] * mig**2 + MIGRATION_DB[1] * mig**4
    return {
        "rd-direct": migration + DRIFT_RD_DB[0] * drift**2 + DRIFT_RD_DB[1] * drift**4,
        "frame": migration + DRIFT_FRAME_DB[0] * drift ** DRIFT_FRAME_DB[1],
        "chirp": CHIRP_DB[0] * q + CHIRP_DB[1],
        "sample": 0.0,
    }


def predict_errors(scene: Scene, *, n_frames: int = 5, relevance_db: float = 20.0) -> Prediction:
    """Predict each level's mean error on the target region from the scene's motion.

    For up to ``n_frames`` frames spread over the scene, every scatterer's range and
    radial velocity at the first and last chirp give its range migration and Doppler
    drift in bins over the frame. Per target they are combined as a power-weighted
    RMS over its scatterers within ``relevance_db`` of its strongest one (the region
    the error is measured on) and turned into errors by the model above; targets are
    averaged weighted by their number of relevant scatterers (their share of the
    region), and the worst frame counts. Only kinematics at two instants per frame
    are evaluated, never a synthesis.

    Parameters
    ----------
    scene : Scene
    n_frames : int
        Frames evaluated, spread over the scene.
    relevance_db : float
        Scatterers within this many dB of a target's strongest one count (dB).

    Returns
    -------
    Prediction
        Each level's predicted mean error on the target region (dB);
        ``Prediction.pick`` chooses the cheapest level within a tolerance.
    """
    radar = scene.radar
    backend = AnalyticBackend(environment=False)  # the targets' own kinematics
    last = (radar.chirps_per_frame - 1) * radar.chirp_interval_s
    frames = np.unique(np.linspace(0, scene.frames - 1, min(n_frames, scene.frames)).round().astype(int))
    worst = dict.fromkeys(LEVELS, 0.0)
    mig_all = drift_all = q_all = 0.0
    for f in frames if scene.targets else []:
        # first and last chirp for the motion; the weights from the strongest of five
        # instants, so that parts that glint inside the frame (spokes) count
        ps = backend.paths(scene, f * radar.frame_period_s,
                           np.tile(np.linspace(0.0, last, _WEIGHT_INSTANTS), (radar.n_tx, 1)))
        p, owners = ps.paths, ps.owners
        per_target, weights = [], []
        for sl in owners:
            pw = np.abs(p.amplitude[0, :, sl]).max(axis=0) ** 2  # (n_paths,); complex with multipath
            if pw.size == 0 or pw.max() == 0:
                continue
            w = np.where(pw >= pw.max() * 10 ** (-relevance_db / 10), pw, 0.0)
            r = p.delay_s[0, ::_WEIGHT_INSTANTS - 1, sl] * constants.c / 2.0  # (2, n_paths): first, last
            v = -p.doppler_hz[0, ::_WEIGHT_INSTANTS - 1, sl] * radar.wavelength_m / 2.0
            m = np.abs(r[1] - r[0]) / radar.range_resolution_m
            d = np.abs(v[1] - v[0]) / radar.velocity_resolution_mps
            mig = float(np.sqrt(np.sum(w * m * m) / w.sum()))
            drift = float(np.sqrt(np.sum(w * d * d) / w.sum()))
            vr = float(np.sqrt(np.sum(w * v[0] ** 2) / w.sum()))
            q = radar.slope_hz_per_s * 2.0 * vr / constants.c * radar.adc_duration_s**2
            per_target.append(_level_errors(mig, drift, q))
            weights.append(float(np.count_nonzero(w)))
            mig_all, drift_all, q_all = max(mig_all, mig), max(drift_all, drift), max(q_all, q)
        if per_target:
            wsum = sum(weights)
            for level in LEVELS:
                mean = sum(wt * e[level] for wt, e in zip(weights, per_target)) / wsum
                worst[level] = max(worst[level], mean)
    f32 = FLOAT32_DB if scene.precision == "float32" else 0.0
    return Prediction({lv: e + f32 for lv, e in worst.items()}, mig_all, drift_all, q_all)


