r"""Boulic-Thalmann walking model, vectorised over time. Pure numpy/scipy.

Implemented from the published model: R. Boulic, N. Magnenat-Thalmann, D. Thalmann,
"A global human walking model with real-time kinematic personification", The Visual
Computer 6(6), 1990, as used for radar by V. C. Chen, *The Micro-Doppler Effect in
Radar*, Artech House 2011, ch. 4 (NOTES.md §3).

Normalised quantities (Boulic): leg length :math:`H_t = 0.245 H + 0.246 H` (thigh +
shank), relative velocity :math:`RV = V / H_t` (valid for :math:`0 \le RV \le 3`),
relative cycle length :math:`RL_c = 1.346 \sqrt{RV}`, cycle duration
:math:`D_c = RL_c / RV` (s), support duration :math:`D_s = 0.752 D_c - 0.143` (s),
relative support :math:`RD_s = D_s / D_c`. Within a cycle, normalised time t in
[0, 1) starts at the right heel strike; the left limbs run half a cycle later.

Trajectories (angles in degrees, translations in units of :math:`H_t`):

- vertical translation :math:`-a_v + a_v \sin 2\pi(2t - 0.35)`, :math:`a_v = 0.015 RV`;
- lateral :math:`a_l \sin 2\pi(t - 0.1)`, :math:`a_l = -0.128 RV^2 + 0.128 RV`
  (:math:`-0.032` above RV = 0.5); forward/backward :math:`a_f \sin 2\pi(2t + 2\phi_f)`,
  :math:`a_f = -0.084 RV^2 + 0.084 RV` (:math:`-0.021` above 0.5),
  :math:`\phi_f = 0.625 - RD_s`;
- pelvis tilt :math:`-a + a \sin 2\pi(2t - 0.1)`, :math:`a = -8 RV^2 + 8 RV` (2 above
  0.5); list: four cosine arcs of amplitude :math:`1.66 RV`; torsion
  :math:`4 RV \cos 2\pi t`;
- hip, knee, ankle and elbow flexion: Boulic's control points for the three gait
  regimes (RV < 0.5, < 1.3, <= 3), interpolated periodically with PCHIP; shoulder
  flexion :math:`3 - a_s/2 - a_s \cos 2\pi t`,
  :math:`a_s = 9.88 RV`; thorax torsion from four control points of amplitude
  about :math:`1.4 RV`.

Body: 16 segments (head, torso, 2 shoulders, 2 hips, 2 upper arms, 2 lower arms,
2 thighs, 2 shanks, 2 feet) with Boulic's lengths as fractions of the height and
Chen's ellipsoid semi-axes. Each segment is an ellipsoid whose RCS depends on the
aspect (Mahafza, *Radar Systems Analysis and Design Using MATLAB*, eq. 2.37):

.. math:: \sigma = \frac{\pi a^2 b^2 c^2}{(a^2 \sin^2\theta \cos^2\phi
          + b^2 \sin^2\theta \sin^2\phi + c^2 \cos^2\theta)^2}

with c the half length along the segment and a = b the radius.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: segment lengths as fractions of the body height (NOTES.md §3, Boulic 1990)
LENGTH_FRACTION = {
    "head": 0.130, "torso": 0.288, "shoulder": 0.259 / 2, "hip": 0.191 / 2, "upper_arm": 0.188,
    "lower_arm": 0.152, "thigh": 0.245, "shank": 0.246, "foot": 0.143,
}
#: ankle height above the sole as a fraction of the height (Winter, *Biomechanics and
#: Motor Control of Human Movement*, 4th ed., Fig. 4.1: 0.039 H)
ANKLE_HEIGHT_FRACTION = 0.039
#: ellipsoid radii a = b of each segment (m), V. C. Chen 2011, ch. 4
SEGMENT_RADIUS_M = {
    "head": 0.10, "torso": 0.15, "shoulder": 0.06, "hip": 0.07, "upper_arm": 0.06,
    "lower_arm": 0.05, "thigh": 0.07, "shank": 0.06, "foot": 0.05,
}
#: the 16 segments: (name, kind, start joint, end joint)
SEGMENTS = (
    ("head", "head", "neck", "head_top"),
    ("torso", "torso", "pelvis", "neck"),
    ("l_shoulder", "shoulder", "neck", "l_shoulder"),
    ("r_shoulder", "shoulder", "neck", "r_shoulder"),
    ("l_hip", "hip", "pelvis", "l_hip"),
    ("r_hip", "hip", "pelvis", "r_hip"),
    ("l_upper_arm", "upper_arm", "l_shoulder", "l_elbow"),
    ("r_upper_arm", "upper_arm", "r_shoulder", "r_elbow"),
    ("l_lower_arm", "lower_arm", "l_elbow", "l_hand"),
    ("r_lower_arm", "lower_arm", "r_elbow", "r_hand"),
    ("l_thigh", "thigh", "l_hip", "l_knee"),
    ("r_thigh", "thigh", "r_hip", "r_knee"),
    ("l_shank", "shank", "l_knee", "l_ankle"),
    ("r_shank", "shank", "r_knee", "r_ankle"),
    ("l_foot", "foot", "l_ankle", "l_toe"),
    ("r_foot", "foot", "r_ankle", "r_toe"),
)
JOINTS = ("pelvis", "neck", "head_top", "l_shoulder", "r_shoulder", "l_hip", "r_hip", "l_elbow", "r_elbow",
          "l_hand", "r_hand", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_toe", "r_toe")
_J = {name: i for i, name in enumerate(JOINTS)}
MAX_RELATIVE_VELOCITY = 3.0


def leg_length_m(height_m: float) -> float:
    """H_t = thigh + shank = 0.491 H (m)."""
    return (LENGTH_FRACTION["thigh"] + LENGTH_FRACTION["shank"]) * height_m


def gait_cycle(height_m: float, speed_mps: float) -> dict[str, float]:
    """Boulic's cycle quantities: rv, relative cycle length, cycle and support durations (s).

    ``cycle_s`` is infinite for speed 0 (standing still).
    """
    ht = leg_length_m(height_m)
    rv = speed_mps / ht
    if rv <= 0:
        return {"leg_length_m": ht, "rv": 0.0, "relative_cycle_length": 0.0, "cycle_s": np.inf,
                "support_s": np.inf, "relative_support": 0.6}
    rlc = 1.346 * np.sqrt(rv)
    dc = rlc / rv
    ds = 0.752 * dc - 0.143
    return {"leg_length_m": ht, "rv": rv, "relative_cycle_length": rlc, "cycle_s": dc, "support_s": ds,
            "relative_support": ds / dc}


def _periodic_pchip(x, y):
    """PCHIP through periodic control points (period 1), evaluated on [0, 1).

    Control points are taken modulo 1; a point given twice (Boulic lists the hip's
    at -0.1 and 0.9, the same instant) counts once. Three copies of the period make
    the curve smooth across the cycle boundary.
    """
    x = np.mod(np.asarray(x, float), 1.0)
    y = np.asarray(y, float)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    keep = np.concatenate([[True], np.diff(x) > 1e-9])
    x, y = x[keep], y[keep]
    from scipy.interpolate import PchipInterpolator  # 30 MB resident: only when a walker moves

    return PchipInterpolator(np.concatenate([x - 1, x, x + 1]), np.concatenate([y, y, y]))


@lru_cache(maxsize=256)
def _flexion_curves(rv: float, rds: float, arms_swing: bool):
    """PCHIP curves (deg) over normalised time for hip, knee, ankle, elbow, thorax torsion."""
    if rv < 0.5:  # gait regime A
        hip = ([-0.1, 0.5, 0.9], [50 * rv, -30 * rv, 50 * rv])
        knee = ([0.17, 0.4, 0.75, 1.0], [3, 3, 140 * rv, 3])
        ankle = ([0, 0.08, 0.5, rds, 0.85], [-3, -30 * rv - 3, 22 * rv - 3, -34 * rv - 3, -3])
        elbow = ([0.05, 0.5, 0.9], [6 * rv + 3, 34 * rv + 3, 10 * rv + 3])
    elif rv < 1.3:  # regime B
        hip = ([-0.1, 0.5, 0.9], [25, -15, 25])
        knee = ([0.17, 0.4, 0.75, 1.0], [3, 3, 70, 3])
        ankle = ([0, 0.08, 0.5, rds, 0.85], [-3, -18, 8, -20, -3])
        e = (rv - 0.5) / 0.8
        elbow = ([0.05, 0.5 + 0.01 * e, 0.9], [6 + 8 * e, 20 + 24 * e, 8 + 9 * e])
    else:  # regime C, up to RV = 3
        e = (rv - 1.3) / 1.7
        hip = ([0.2 * e - 0.1, 0.5, 0.9], [25 + 5 * e, -15, 25 + 6 * e])
        knee = ([0.17 - 0.05 * e, 0.4, 0.75 - 0.05 * e, 1.0 - 0.03 * e], [3 + 22 * e, 3, 70 - 5 * e, 3 + 3 * e])
        ankle = ([0, 0.08, 0.5 - 0.1 * e, rds, 0.85], [-3 + 5 * e, -18 + 4 * e, 8 - 3 * e, -20 - 8 * e, -3 + 5 * e])
        elbow = ([0.05, 0.51 + 0.04 * e, 0.9 - 0.1 * e], [14 - 6 * e, 44 + 26 * e, 17 - 6 * e])
    thorax = ([0.1, 0.4, 0.6, 0.9], [4 / 3 * rv, -4.5 / 3 * rv, -4 / 3 * rv, 4.5 / 3 * rv])
    curves = {
        "hip": _periodic_pchip(*hip),
        "knee": _periodic_pchip(*knee),
        "ankle": _periodic_pchip(*ankle),
        "thorax": _periodic_pchip(*thorax),
    }
    if arms_swing:
        curves["elbow"] = _periodic_pchip(*elbow)
    return curves


def _sagittal(phi: np.ndarray, vx, vz) -> np.ndarray:
    """Rotate (vx, 0, vz) forward by phi (rad) about the lateral axis: (0,0,-1) -> (sin, 0, -cos)."""
    c, s = np.cos(phi), np.sin(phi)
    out = np.zeros(phi.shape + (3,))
    out[..., 0] = vx * c - vz * s
    out[..., 2] = vx * s + vz * c
    return out


def _rz_rx(psi: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Rotation matrices Rz(psi) Rx(alpha), shape (..., 3, 3)."""
    cp, sp, ca, sa = np.cos(psi), np.sin(psi), np.cos(alpha), np.sin(alpha)
    r = np.zeros(psi.shape + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 0, 2] = cp, -sp * ca, sp * sa
    r[..., 1, 0], r[..., 1, 1], r[..., 1, 2] = sp, cp * ca, -cp * sa
    r[..., 2, 1], r[..., 2, 2] = sa, ca
    return r


def _rz_lean(theta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Rz(theta) times a forward lean by beta ((0,0,1) -> (sin, 0, cos)), shape (..., 3, 3)."""
    ct, st, cb, sb = np.cos(theta), np.sin(theta), np.cos(beta), np.sin(beta)
    r = np.zeros(theta.shape + (3, 3))
    r[..., 0, 0], r[..., 0, 1], r[..., 0, 2] = ct * cb, -st, ct * sb
    r[..., 1, 0], r[..., 1, 1], r[..., 1, 2] = st * cb, ct, st * sb
    r[..., 2, 0], r[..., 2, 2] = -sb, cb
    return r


def walker_joints(height_m: float, speed_mps: float, cycle_phase: np.ndarray, *, arms_swing: bool = True
                  ) -> np.ndarray:
    """Joint positions in the body frame at given normalised cycle phases.

    Parameters
    ----------
    height_m, speed_mps : float
        Body height and walking speed (sets RV and the curves' amplitudes).
    cycle_phase : ndarray, any shape
        Normalised time within the gait cycle (0 = right heel strike); any real value,
        taken modulo 1.
    arms_swing : bool
        Swing the arms (shoulder and elbow curves) or hold them still (3 deg shoulder,
        10 deg elbow).

    Returns
    -------
    ndarray, shape (*cycle_phase.shape, len(JOINTS), 3)
        Body frame: x forward, y left, z up; origin on the ground below the mean
        pelvis position (the forward progression V t is *not* included). The pelvis
        height puts the lowest point of the feet over a cycle on z = 0.
    """
    joints = _joints_raw(height_m, speed_mps, np.asarray(cycle_phase, dtype=np.float64), arms_swing)
    joints[..., 2] += _pelvis_height(height_m, speed_mps, arms_swing)
    return joints


@lru_cache(maxsize=256)
def _pelvis_height(height_m: float, speed_mps: float, arms_swing: bool) -> float:
    grid = np.linspace(0.0, 1.0, 257)[:-1]
    raw = _joints_raw(height_m, speed_mps, grid, arms_swing)
    ha = ANKLE_HEIGHT_FRACTION * height_m
    lowest = min(raw[:, [_J["l_toe"], _J["r_toe"]], 2].min(), (raw[:, [_J["l_ankle"], _J["r_ankle"]], 2] - ha).min())
    return float(-lowest)


def _trunk(rv: float, rds: float, ht: float, t: np.ndarray, curves) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis centre (..., 3) and the pelvis and upper-body rotations (..., 3, 3) at phase t."""
    deg = np.pi / 180.0
    av = 0.015 * rv  # translations in units of H_t
    # Boulic (1990) prints A_L = -0.032 and A_F = -0.021 above rv = 0.5 and, below it,
    # -0.128 rv^2 + 0.128 rv and -0.084 rv^2 + 0.084 rv: equal magnitudes at rv = 0.5 but
    # opposite signs, which would flip the sway at that speed and, below it, sway the
    # pelvis over the swinging leg instead of the stance leg. Interpreted as a sign slip:
    # the slow-walk amplitudes are negated, so that both are continuous at rv = 0.5 (as
    # the tilt's 2.0 and -8 rv^2 + 8 rv are) and the pelvis sways over the stance leg.
    al = -0.032 if rv > 0.5 else -(-0.128 * rv**2 + 0.128 * rv)
    af = -0.021 if rv > 0.5 else -(-0.084 * rv**2 + 0.084 * rv)
    pelvis = np.zeros(t.shape + (3,))
    pelvis[..., 0] = af * np.sin(2 * np.pi * (2 * t + 2 * (0.625 - rds))) * ht
    pelvis[..., 1] = al * np.sin(2 * np.pi * (t - 0.1)) * ht
    pelvis[..., 2] = (-av + av * np.sin(2 * np.pi * (2 * t - 0.35))) * ht
    a_tilt = 2.0 if rv > 0.5 else -8 * rv**2 + 8 * rv
    lean = (a_tilt - a_tilt * np.sin(2 * np.pi * (2 * t - 0.1))) * deg  # forward lean of the upper body
    a_list = 1.66 * rv
    lst = np.where(t < 0.15, -a_list + a_list * np.cos(2 * np.pi * 10 / 3 * t),
          np.where(t < 0.5, -a_list - a_list * np.cos(2 * np.pi * 10 / 7 * (t - 0.15)),
          np.where(t < 0.65, a_list - a_list * np.cos(2 * np.pi * 10 / 3 * (t - 0.5)),
                   a_list + a_list * np.cos(2 * np.pi * 10 / 7 * (t - 0.65))))) * deg
    torsion = 4 * rv * np.cos(2 * np.pi * t) * deg  # right hip forward at right heel strike
    thorax = -curves["thorax"](t) * deg  # the shoulders counter-rotate
    return pelvis, _rz_rx(torsion, lst), _rz_lean(thorax, lean)


def torso_centre(height_m: float, speed_mps: float, cycle_phase: np.ndarray, *, arms_swing: bool = True
                 ) -> np.ndarray:
    """Centre of the torso segment in the body frame (as :func:`walker_joints`), (..., 3).

    The trunk alone: cheaper than all joints, for the label reference point.
    """
    cyc = gait_cycle(height_m, speed_mps)
    curves = _flexion_curves(round(cyc["rv"], 12), round(cyc["relative_support"], 12), arms_swing)
    t = np.mod(np.asarray(cycle_phase, dtype=np.float64), 1.0)
    pelvis, _, r_upper = _trunk(cyc["rv"], cyc["relative_support"], cyc["leg_length_m"], t, curves)
    out = pelvis + 0.5 * LENGTH_FRACTION["torso"] * height_m * r_upper[..., :, 2]
    out[..., 2] += _pelvis_height(height_m, speed_mps, arms_swing)
    return out


def _joints_raw(height_m: float, speed_mps: float, phase: np.ndarray, arms_swing: bool) -> np.ndarray:
    h = height_m
    cyc = gait_cycle(h, speed_mps)
    rv, rds, ht = cyc["rv"], cyc["relative_support"], cyc["leg_length_m"]
    curves = _flexion_curves(round(rv, 12), round(rds, 12), arms_swing)
    deg = np.pi / 180.0
    t = np.mod(phase, 1.0)
    shape = t.shape
    out = np.zeros(shape + (len(JOINTS), 3))

    pelvis, r_pelvis, r_upper = _trunk(rv, rds, ht, t, curves)

    L = {k: v * h for k, v in LENGTH_FRACTION.items()}
    ha = ANKLE_HEIGHT_FRACTION * h
    # both sides at once: axis 0 is (right, left); the left runs half a cycle later
    tt = np.stack([t, np.mod(t + 0.5, 1.0)])
    sgn = np.array([-1.0, 1.0]).reshape((2,) + (1,) * t.ndim)
    hip_a, knee_a, ankle_a = (curves[k](tt) * deg for k in ("hip", "knee", "ankle"))
    shank_phi = hip_a - knee_a
    leg = np.zeros((2,) + shape + (4, 3))  # hip, knee, ankle, toe relative to the pelvis centre
    leg[..., 0, 1] = sgn * L["hip"]
    leg[..., 1, :] = leg[..., 0, :] + _sagittal(hip_a, 0.0, -L["thigh"])
    leg[..., 2, :] = leg[..., 1, :] + _sagittal(shank_phi, 0.0, -L["shank"])
    leg[..., 3, :] = leg[..., 2, :] + _sagittal(shank_phi + ankle_a, L["foot"], -ha)
    if arms_swing:
        a_s = 9.88 * rv
        sh_a = (3.0 - a_s / 2 - a_s * np.cos(2 * np.pi * tt)) * deg
        el_a = curves["elbow"](tt) * deg
    else:
        sh_a = np.full(tt.shape, 3.0 * deg)
        el_a = np.full(tt.shape, 10.0 * deg)
    arm = np.zeros((2,) + shape + (3, 3))  # shoulder, elbow, hand
    arm[..., 0, 1] = sgn * L["shoulder"]
    arm[..., 0, 2] = L["torso"]
    arm[..., 1, :] = arm[..., 0, :] + _sagittal(sh_a, 0.0, -L["upper_arm"])
    arm[..., 2, :] = arm[..., 1, :] + _sagittal(sh_a + el_a, 0.0, -L["lower_arm"])
    leg = np.einsum("...ij,s...kj->s...ki", r_pelvis, leg) + pelvis[..., None, :]
    arm = np.einsum("...ij,s...kj->s...ki", r_upper, arm) + pelvis[..., None, :]
    out[..., _J["pelvis"], :] = pelvis
    for i, side in enumerate("rl"):
        for k, name in enumerate(("hip", "knee", "ankle", "toe")):
            out[..., _J[f"{side}_{name}"], :] = leg[i, ..., k, :]
        for k, name in enumerate(("shoulder", "elbow", "hand")):
            out[..., _J[f"{side}_{name}"], :] = arm[i, ..., k, :]
    out[..., _J["neck"], :] = pelvis + L["torso"] * r_upper[..., :, 2]
    out[..., _J["head_top"], :] = pelvis + (L["torso"] + L["head"]) * r_upper[..., :, 2]
    return out


def segment_geometry(joints: np.ndarray, height_m: float):
    """Segment centres, unit axes, half lengths and radii from joint positions.

    Parameters
    ----------
    joints : ndarray, shape (..., len(JOINTS), 3)

    Returns
    -------
    centres : ndarray, shape (..., 16, 3)
    axes : ndarray, shape (..., 16, 3)
        Unit vectors along each segment.
    half_lengths : ndarray, shape (16,)
        From the nominal lengths (Boulic's fractions of the height), m.
    radii : ndarray, shape (16,)
    """
    a = joints[..., [_J[s[2]] for s in SEGMENTS], :]
    b = joints[..., [_J[s[3]] for s in SEGMENTS], :]
    d = b - a
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    axes = d / np.where(n > 0, n, 1.0)
    kinds = [s[1] for s in SEGMENTS]
    half = np.array([LENGTH_FRACTION[k] * height_m / 2 for k in kinds])
    half[kinds.index("foot")] = np.hypot(LENGTH_FRACTION["foot"] * height_m, ANKLE_HEIGHT_FRACTION * height_m) / 2
    half[kinds.index("foot") + 1] = half[kinds.index("foot")]
    radii = np.array([SEGMENT_RADIUS_M[k] for k in kinds])
    return (a + b) / 2, axes, half, radii


def ellipsoid_rcs_m2(axis: np.ndarray, line_of_sight: np.ndarray, radius_m: np.ndarray, half_length_m: np.ndarray
                     ) -> np.ndarray:
    r"""RCS of spheroids (a = b = radius, c = half length along ``axis``) seen along ``line_of_sight``.

    Mahafza's ellipsoid formula with a = b, so :math:`\phi` drops out:
    :math:`\sigma = \pi a^4 c^2 / (a^2 \sin^2\theta + c^2 \cos^2\theta)^2`. Broadside
    (:math:`\theta = 90°`) gives :math:`\pi c^2`, end-on :math:`\pi a^4 / c^2`.

    Parameters
    ----------
    axis, line_of_sight : ndarray, shape (..., 3)
        Unit vectors (any sign).
    radius_m, half_length_m : ndarray, broadcastable to axis.shape[:-1]
    """
    cos2 = np.clip(np.einsum("...i,...i->...", axis, line_of_sight) ** 2, 0.0, 1.0)
    sin2 = 1.0 - cos2
    a2 = np.asarray(radius_m) ** 2
    c2 = np.asarray(half_length_m) ** 2
    return np.pi * a2 * a2 * c2 / (a2 * sin2 + c2 * cos2) ** 2
