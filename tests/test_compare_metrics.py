"""compare's metrics against values computed by hand on small arrays, the matching rule
on constructed boxes, MOG on moving and static blobs, CFAR's false-alarm rate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmcw_sim.boxes import Box
from fmcw_sim.db import DynamicRange

from compare import metrics as M

DR = DynamicRange(-100.0, -50.0)


def row(target, d0, d1, r0, r1, cls=1):
    r = np.zeros(8, np.int64)
    r[Box.TARGET], r[Box.CLASS_ID] = target, cls
    r[Box.DOPPLER_LO], r[Box.DOPPLER_HI], r[Box.RANGE_LO], r[Box.RANGE_HI] = d0, d1, r0, r1
    return r


# ------------------------------------------------------------------ image quality
def test_psnr_by_hand_and_needs_a_stated_range():
    """Maps 0.1 apart everywhere in [0, 1] of a 50 dB range (5 dB apart): MSE 0.01 ->
    PSNR 20 dB exactly; a map against itself is infinite; no range, no number."""
    a = np.full((4, 4), -80.0)
    assert M.psnr_db(a + 5.0, a, DR) == pytest.approx(20.0, abs=1e-12)
    assert M.psnr_db(a, a, DR) == math.inf
    # clipping at the stated range: -120 dB and -100 dB are both 0
    assert M.psnr_db(a * 0 - 120.0, a * 0 - 100.0, DR) == math.inf
    with pytest.raises(TypeError, match="DynamicRange"):
        M.psnr_db(a, a, None)


def test_ssim_identity_and_inversion():
    rng = np.random.default_rng(0)
    a = rng.uniform(-100, -50, (16, 16))
    assert M.ssim(a, a, DR) == pytest.approx(1.0)
    assert M.ssim(a, -150.0 - a, DR) < 0  # the negative image is anti-correlated


# ------------------------------------------------------------------ detection
def test_iou_by_hand():
    """Inclusive bins: [0, 1] x [0, 1] (4 bins) against [1, 2] x [1, 2] (4 bins) share
    one bin: IoU 1 / 7."""
    assert M.box_iou([[0, 1, 0, 1]], [[1, 2, 1, 2]])[0, 0] == pytest.approx(1 / 7)
    assert M.box_iou([[0, 1, 0, 1]], [[5, 6, 5, 6]])[0, 0] == 0.0
    assert M.box_iou([[3, 5, 2, 9]], [[3, 5, 2, 9]])[0, 0] == 1.0


def test_matching_rule_hits_misses_false_alarms():
    truth = np.stack([row(0, 10, 14, 20, 24), row(1, 40, 44, 60, 64)])
    # a hit on object 0, nothing on object 1, and a false alarm elsewhere
    m = M.match_frame([[10, 14, 20, 23], [100, 101, 5, 6]], truth, 0.3)
    assert (m.objects, m.detected, m.detections, m.true_positives, m.false_alarms) == (2, 1, 2, 1, 1)
    # two detections on one object: one matches, the other (centred inside) is a duplicate
    m = M.match_frame([[10, 14, 20, 24], [10, 14, 20, 23]], truth[:1], 0.3)
    assert (m.detected, m.true_positives, m.duplicates, m.false_alarms) == (1, 1, 1, 0)
    # below the threshold with the centre outside: a miss and a false alarm
    m = M.match_frame([[10, 14, 24, 28]], truth[:1], 0.3)   # IoU 5 / 45, centre at range 26
    assert (m.detected, m.false_alarms) == (0, 1)


def test_centre_rule_detects_a_body_blob_in_a_tall_box():
    """A cyclist's box spans its spokes' Doppler extent (100 rows); the detector finds
    the body (5 rows): IoU 0.05, but its centre is inside: a hit by the default rule,
    a miss (and a false alarm) by the strict IoU rule."""
    truth = row(0, 10, 109, 20, 24)[None]
    det = [[58, 62, 20, 24]]
    assert M.match_frame(det, truth, 0.25).detected == 1
    m = M.match_frame(det, truth, 0.25, rule="iou")
    assert (m.detected, m.false_alarms) == (0, 1)


def test_one_detection_on_two_objects_detects_one():
    truth = np.stack([row(0, 10, 14, 20, 24), row(1, 10, 14, 26, 30)])
    m = M.match_frame([[10, 14, 20, 30]], truth, 0.3)       # IoU 25 / 55 with each
    assert (m.objects, m.detected, m.false_alarms) == (2, 1, 0)


def test_wrapped_object_is_one_object():
    """A target past +-v_max has a box at each edge of the map (same target id): it is
    one object, detected when either box is."""
    truth = np.stack([row(3, 0, 2, 20, 24), row(3, 125, 127, 20, 24)])
    m = M.match_frame([[0, 2, 20, 24]], truth, 0.5)
    assert (m.objects, m.detected, m.false_alarms) == (1, 1, 0)


def test_detection_counts_scores():
    c = M.DetectionCounts()
    c.add(M.FrameMatch(objects=2, detected=1, detections=4, true_positives=1, duplicates=1))
    c.add(M.FrameMatch(objects=2, detected=2, detections=2, true_positives=2))
    s = c.scores()
    assert s["detection_rate"] == pytest.approx(3 / 4)
    assert s["false_alarms_per_frame"] == pytest.approx(2 / 2)
    assert s["duplicates_per_frame"] == pytest.approx(1 / 2)
    assert s["precision"] == pytest.approx(3 / 5)
    assert s["f1"] == pytest.approx(2 * 0.6 * 0.75 / 1.35)


# ------------------------------------------------------------------ radar statistics
def test_marginal_profiles_average_power():
    """Two bins of 1 mW and 0 (in power) average to 0.5 mW: -3.01 dBm."""
    m = np.array([[0.0, -300.0], [0.0, -300.0]])  # (D, R)
    assert M.range_profile_db(m) == pytest.approx([0.0, -300.0 + 0.0], abs=1e-9)
    assert M.doppler_profile_db(m) == pytest.approx([10 * np.log10(0.5)] * 2, abs=1e-9)
    assert M.profile_distance_db([0.0, 0.0], [3.0, 4.0]) == pytest.approx(math.sqrt(12.5))


def test_floor_distance_is_the_shift_of_the_histogram():
    rng = np.random.default_rng(1)
    a = rng.normal(-100, 3, 5000)
    assert M.floor_distance_db(a, a + 2.0) == pytest.approx(2.0, abs=1e-9)


def test_envelope_curve_by_hand():
    """A body at 2 m/s with a limb line at 4 m/s, 20 dB down: within 10 dB of the
    peak the envelope is the body (1.0); within 25 dB it reaches the limb (2.0)."""
    v = np.linspace(-5, 5, 11)            # 1 m/s bins
    m = np.full((11, 4), -300.0)
    m[7, 1] = 0.0                         # 2 m/s
    m[9, 1] = -20.0                       # 4 m/s
    env = M.envelope_curve(m, row(0, 0, 10, 0, 3), v, 2.0, levels_db=(10, 25))
    assert env == pytest.approx([1.0, 2.0])


def test_frechet_distance_of_shifted_and_scaled_gaussians():
    """Closed form for diagonal covariances: |dmu|^2 + sum (s_a - s_b)^2."""
    rng = np.random.default_rng(2)
    a = rng.normal(0, 1, (20000, 2))
    b = a * np.array([2.0, 1.0]) + np.array([3.0, 0.0])
    assert M.frechet_distance(a, b) == pytest.approx(9.0 + 1.0, rel=0.03)
    assert M.frechet_distance(a, a) == pytest.approx(0.0, abs=1e-8)


def test_kid_by_hand_on_two_points():
    """One subset of all points, d = 1: k(x, y) = (x y + 1)^3. a = {0, 1}, b = {0, 2}:
    k_aa(0,1) = 1, k_bb(0,2) = 1, k_ab = [1, 1, 1, 27] -> mean 7.5.
    MMD^2 = 1 + 1 - 2 * 7.5 = -13."""
    a, b = np.array([[0.0], [1.0]]), np.array([[0.0], [2.0]])
    assert M.kid(a, b, subsets=1, subset_size=2) == pytest.approx(-13.0)


def test_bracketed_relative():
    b = M.Bracketed(value=3.0, floor=1.0, ceiling=5.0)
    assert b.relative == pytest.approx(0.5)
    assert math.isnan(M.Bracketed(1.0, 2.0, 2.0).relative)
    # results.json's form of a bracketed distance (read by the report and by users)
    assert M.Bracketed(value=3.0, floor=1.0, ceiling=5.0).to_dict() == {"value": 3.0, "floor": 1.0, "ceiling": 5.0,
                                                                        "relative": 0.5}


# ------------------------------------------------------------------ detectors
def test_mog_finds_a_moving_blob_not_a_static_one():
    from compare.detector import ForegroundDetector

    frames = np.zeros((60, 32, 32), np.uint8)
    for i in range(60):
        frames[i, 5:8, 5:8] = 200                      # static blob
        x = (3 * i) % 28
        frames[i, 20:23, x:x + 3] = 200                # a blob moving in range
    fg = ForegroundDetector(history=60).fit(frames)
    test = np.zeros((32, 32), np.uint8)
    test[5:8, 5:8] = 200
    test[20:23, 10:13] = 200
    boxes = fg.apply(test)
    assert boxes.tolist() == [[20, 22, 10, 12]]


def test_foreground_detector_needs_a_background():
    from compare.detector import ForegroundDetector

    with pytest.raises(RuntimeError, match="fit first"):
        ForegroundDetector().apply(np.zeros((8, 8), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        ForegroundDetector().fit(np.zeros((2, 8, 8)))


@pytest.mark.parametrize("kind", ["ca", "os"])
def test_cfar_holds_its_false_alarm_rate_on_noise(kind):
    """Square-law detected complex Gaussian noise has exponential power; the CA
    threshold N (Pfa^(-1/N) - 1) (Richards, eq. 6.21) and Rohling's OS threshold give
    Pfa exactly for independent cells. 40 maps of 128 x 128 at Pfa 1e-3: about 655
    false alarms expected, sd 26; tolerance 15 % (3.8 sd)."""
    from compare.detector import Cfar

    rng = np.random.default_rng(11)
    maps = 10 * np.log10(rng.exponential(1.0, (40, 128, 128)))
    c = Cfar(kind=kind, pfa=1e-3)
    rate = np.mean([c.mask(m).mean() for m in maps])
    assert rate == pytest.approx(1e-3, rel=0.15)


def test_cfar_detects_a_target_over_its_threshold():
    from compare.detector import Cfar

    rng = np.random.default_rng(12)
    m = 10 * np.log10(rng.exponential(1.0, (64, 64)))
    m[30, 40] = 10 * np.log10(200.0)  # 23 dB over the mean noise
    boxes = Cfar(kind="ca", pfa=1e-4).apply(m)
    assert [30, 30, 40, 40] in boxes.tolist()


def test_os_cfar_factor_closed_form_for_k_equals_one():
    """k = 1: Pfa = N / (N + T) -> T = N (1 / Pfa - 1)."""
    from compare.detector import os_cfar_factor

    assert os_cfar_factor(16, 1, 1e-2) == pytest.approx(16 * 99.0, rel=1e-9)


# ---------------------------------------------------------------------------------------
# pinned by hand (survivors of the 2026-12-15 mutation sample, docs/mutation.md)


def test_kid_is_the_unbiased_mmd_of_the_cubic_kernel_by_hand():
    """KID (Binkowski et al. 2018, eq. 2 with k(x, y) = (x.y / d + 1)^3) on 3 + 3 features,
    one subset of all of them: the off-diagonal means of k(x, x') and k(y, y') minus twice
    the mean of k(x, y), written out term by term."""
    x = np.array([[0.0, 1.0], [1.0, 0.5], [2.0, -1.0]])
    y = np.array([[0.5, 0.5], [-1.0, 2.0], [1.5, 1.0]])
    d, m = 2, 3

    def k(u, v):
        return (np.dot(u, v) / d + 1.0) ** 3

    xx = sum(k(x[i], x[j]) for i in range(m) for j in range(m) if i != j) / (m * (m - 1))
    yy = sum(k(y[i], y[j]) for i in range(m) for j in range(m) if i != j) / (m * (m - 1))
    xy = sum(k(x[i], y[j]) for i in range(m) for j in range(m)) / (m * m)
    assert M.kid(x, y, subsets=1, subset_size=3) == pytest.approx(xx + yy - 2 * xy, rel=1e-12)


def test_kid_subsets_draw_without_replacement():
    """Each subset holds distinct features (the unbiased estimator's assumption): with
    the subset as large as the set, every subset is the whole set and KID is exact."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(40, 3)), rng.normal(size=(40, 3)) + 0.3
    whole = M.kid(a, b, subsets=1, subset_size=40)
    assert M.kid(a, b, subsets=5, subset_size=40, seed=3) == pytest.approx(whole, rel=1e-12)


@pytest.mark.parametrize("fn", [M.frechet_distance, M.kid])
def test_feature_distances_refuse_a_set_that_is_not_a_matrix(fn):
    good = np.zeros((5, 3))
    for bad in (np.zeros(5), np.zeros((5, 3, 1))):
        with pytest.raises(ValueError, match="feature sets"):
            fn(bad, good)
        with pytest.raises(ValueError, match="feature sets"):
            fn(good, bad)


def test_floor_distance_needs_pixels_on_both_sides():
    with pytest.raises(ValueError, match="both sides"):
        M.floor_distance_db(np.zeros(0), np.zeros(10))
    with pytest.raises(ValueError, match="both sides"):
        M.floor_distance_db(np.zeros(10), np.zeros(0))


def test_range_profile_is_the_mean_power_per_range_bin_by_hand():
    """Two frames of 2 x 3 maps: the range profile averages power over frames and Doppler
    rows, per range bin (in dB); the Doppler profile over frames and range bins."""
    p = np.array([[[1.0, 2.0, 4.0], [3.0, 2.0, 0.0]], [[1.0, 0.0, 4.0], [3.0, 4.0, 8.0]]])  # W
    maps = 10 * np.log10(np.maximum(p, 1e-300))
    np.testing.assert_allclose(M.range_profile_db(maps), 10 * np.log10([2.0, 2.0, 4.0]), atol=1e-9)
    np.testing.assert_allclose(M.doppler_profile_db(maps), 10 * np.log10([2.0, 20.0 / 6.0]), atol=1e-9)


def test_matching_edges_threshold_and_frames_without_objects():
    """A detection centred on a box's first or last bin is inside it (boxes are inclusive);
    an IoU exactly at the threshold matches; with no object every detection is a false
    alarm; a threshold of 0 (everything matches) is refused."""
    truth = np.array([row(0, 10, 19, 20, 29)])  # doppler 10..19, range 20..29 (100 bins)
    for det in ([[8, 12, 18, 22]], [[17, 21, 27, 31]]):  # centres (10, 20) and (19, 29): the corners
        m = M.match_frame(np.array(det), truth, 0.9)
        assert (m.detected, m.true_positives, m.false_alarms) == (1, 1, 0)
    quarter = np.array([[10, 19, 20, 44]])  # 250 bins holding the 100 of the truth box: IoU 0.4
    assert M.box_iou(quarter, np.array([[10, 19, 20, 29]]))[0, 0] == pytest.approx(0.4)
    assert M.match_frame(quarter, truth, 0.4, rule="iou").true_positives == 1
    none = M.match_frame(np.array([[0, 1, 0, 1], [5, 6, 5, 6], [9, 9, 9, 9]]), np.zeros((0, 8)), 0.25)
    assert (none.objects, none.detected, none.true_positives, none.duplicates, none.false_alarms) == (0, 0, 0, 0, 3)
    with pytest.raises(ValueError):
        M.match_frame(quarter, truth, 0.0)


def test_detection_scores_use_the_documented_names():
    """results.json's keys (read by the report and by users)."""
    c = M.DetectionCounts()
    c.add(M.match_frame(np.array([[10, 19, 20, 29]]), np.array([row(0, 10, 19, 20, 29)]), 0.25))
    assert {"detection_rate", "false_alarms_per_frame", "precision", "f1", "objects", "frames"} <= set(c.scores())
    assert c.scores()["frames"] == 1 and c.scores()["objects"] == 1


def test_matching_takes_candidates_by_decreasing_iou():
    """Greedy by IoU, as documented: d1 overlaps B with IoU 90/100 = 0.9 and A with
    50/140 = 0.357; d2 overlaps only B, 40/100 = 0.4 (inclusive bins, threshold 0.3,
    rule iou). d1 takes B first; d2's only candidate is then taken and d1 cannot take
    A: one object of two detected, one false alarm, whatever order the detections come
    in (listed d2 first here, so that taking pairs in index order would differ). A
    threshold of exactly 1 is allowed (identical boxes match); above 1 it is refused."""
    from compare.metrics import match_frame

    truth = np.array([[0, 0, 0, 1, 0, 9, 4, 13],   # A
                      [0, 0, 1, 1, 0, 9, 0, 9]])   # B
    d1, d2 = [0, 9, 0, 8], [0, 9, 0, 3]
    for det in (np.array([d2, d1]), np.array([d1, d2])):
        m = match_frame(det, truth, 0.3, rule="iou")
        assert (m.objects, m.detected, m.detections, m.true_positives, m.false_alarms) == (2, 1, 2, 1, 1)
    exact = match_frame(np.array([[0, 9, 0, 9]]), truth[1:], 1.0, rule="iou")
    assert (exact.detected, exact.true_positives) == (1, 1)
    with pytest.raises(ValueError, match=r"iou_threshold must lie in \(0, 1\], got 1.5"):
        match_frame(np.array([d1]), truth, 1.5)


def test_envelope_curve_edges_of_the_levels_and_the_box():
    """The profile sums the box's range bins up to and including range_hi, and a
    velocity counts when its power is at least 10^(-X/10) of the peak, equality
    included: body at 1 m/s (0 dB, in the box's last range bin), lines at 2 m/s
    exactly -10 dB, 3 m/s -20 dB, 4 m/s exactly -30 dB and 5 m/s -30.46 dB. Envelope
    at X = 10, 20, 30: 2, 3, 4 (the 5 m/s line is 0.46 dB past the last level)."""
    v = np.linspace(-5, 5, 11)            # 1 m/s bins; index 6 is +1 m/s
    m = np.full((11, 6), -300.0)
    box = row(0, 0, 10, 1, 3)             # range bins 1..3
    for k, db in ((6, 0.0), (7, -10.0), (8, -20.0), (9, -30.0), (10, 10 * np.log10(9e-4))):
        m[k, 3] = db                      # the box's last range bin
    m[5, 4] = 20.0                        # outside the box: ignored
    env = M.envelope_curve(m, box, v, 1.0, levels_db=(10, 20, 30))
    assert env == pytest.approx([2.0, 3.0, 4.0])
    assert np.isnan(M.envelope_curve(m, box, v, 0.0, levels_db=(10,))).all()  # a body at rest


@pytest.mark.parametrize("fn", [M.frechet_distance, M.kid])
def test_feature_distances_need_two_features_on_each_side(fn):
    """A covariance (Frechet) and an unbiased MMD (KID) need two samples per set: one
    on either side is refused, two on each are enough. Two identical sets of two:
    Frechet 0 (one feature, 0 and 1: a covariance of 0.5, up to its 1e-10
    regularisation); KID with x1 = (0, 1), x2 = (1, 0), d = 2: the unbiased MMD^2 with
    k = (x.y / 2 + 1)^3 (k(x, x) = 3.375, k(x1, x2) = 1) is
    1 + 1 - 2 (2 * 3.375 + 2 * 1) / 4 = -2.375 (an unbiased estimate can be negative)."""
    two = np.array([[0.0], [1.0]]) if fn is M.frechet_distance else np.array([[0.0, 1.0], [1.0, 0.0]])
    for a, b in ((two[:1], two), (two, two[:1])):
        with pytest.raises(ValueError, match="2"):
            fn(a, b)
    want = 0.0 if fn is M.frechet_distance else -2.375
    assert fn(two, two) == pytest.approx(want, abs=1e-8)


# ------------------------------------------------------------------ survivors of the full mutation run
def test_iou_of_boxes_apart_on_one_axis_only_and_of_single_bins():
    """Inclusive bins: boxes that share their range bins but lie apart in Doppler (or
    the other way round) do not overlap, IoU 0, as do boxes apart on both axes (where
    the two negative overlaps must not multiply to a positive area); a single-bin box
    against itself has IoU 1 (union 1 bin). Floats are truncated to bins, boxes may come
    as one flat row."""
    assert M.box_iou([[0, 1, 0, 9]], [[5, 6, 0, 9]])[0, 0] == 0.0       # apart in Doppler only
    assert M.box_iou([[0, 9, 0, 1]], [[0, 9, 5, 6]])[0, 0] == 0.0       # apart in range only
    assert M.box_iou([[0, 0, 0, 0]], [[2, 2, 2, 2]])[0, 0] == 0.0       # apart on both: (-1) x (-1) bins
    assert M.box_iou([[4, 4, 7, 7]], [[4, 4, 7, 7]])[0, 0] == 1.0       # one bin, union 1
    assert M.box_iou([[3, 3, 2, 2]], [[3, 3, 2, 3]])[0, 0] == pytest.approx(0.5)  # 1 bin of a 2-bin union
    flt, ints = np.array([0.9, 1.9, 0.2, 1.7]), np.array([0, 1, 0, 1])
    np.testing.assert_array_equal(M.box_iou(flt, ints), [[1.0]])
    np.testing.assert_array_equal(M.box_iou(ints, flt), [[1.0]])


def test_matching_goes_on_past_a_taken_pair_and_counts_every_object_and_duplicate():
    """Greedy matching skips a pair whose detection or box is taken and goes on to the
    next candidate: d0 is box A itself (IoU 1) and overlaps B (80/120 = 0.667); d1
    overlaps B (60/100 = 0.6) and A (40/120 = 0.333): d0 takes A, (d0, B) is skipped,
    d1 takes B: both objects detected. Objects detected are counted per target (two
    here, not one); two unmatched fragments centred inside boxes are two duplicates."""
    truth = np.stack([row(0, 0, 9, 0, 9), row(1, 0, 9, 2, 11)])     # A, B
    d0, d1 = [0, 9, 0, 9], [0, 9, 6, 11]
    np.testing.assert_allclose(M.box_iou([d0, d1], truth[:, 4:]), [[1.0, 80 / 120], [40 / 120, 0.6]])
    m = M.match_frame(np.array([d0, d1]), truth, 0.1, rule="iou")
    assert (m.objects, m.detected, m.true_positives, m.false_alarms) == (2, 2, 2, 0)
    truth = np.stack([row(0, 0, 9, 0, 9), row(1, 0, 9, 8, 17)])
    frags = [[0, 9, 0, 9], [0, 9, 8, 17], [4, 5, 4, 5], [4, 5, 13, 14]]  # two hits, one fragment in each box
    m = M.match_frame(np.array(frags), truth, 0.5)
    assert (m.detected, m.true_positives, m.duplicates, m.false_alarms) == (2, 2, 2, 0)


def test_duplicates_per_frame_of_no_frames_is_nan():
    """No frames scored: the duplicate rate is undefined (nan), not a division error."""
    s = M.DetectionCounts().scores()
    assert math.isnan(s["duplicates_per_frame"]) and s["frames"] == 0


def test_psnr_of_maps_at_the_two_ends_of_the_range_and_of_identical_maps_without_warnings():
    """Maps at the floor and at the ceiling of the stated range differ by 1 on the unit
    scale: MSE 1, PSNR 0 dB exactly (not the infinity of identical maps); identical maps
    give infinity without a divide-by-zero warning."""
    import warnings

    lo, hi = np.full((4, 4), DR.floor_db), np.full((4, 4), DR.ceiling_db)
    assert M.psnr_db(lo, hi, DR) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert M.psnr_db(hi, hi, DR) == math.inf


def test_profile_distance_is_the_rms_of_the_difference():
    """Equal non-zero profiles are 0 dB apart (the RMS of a - b, not of a + b); profiles
    of different lengths are refused with both shapes named."""
    assert M.profile_distance_db([-40.0, -70.0], [-40.0, -70.0]) == 0.0
    assert M.profile_distance_db([1.0, 2.0], [2.0, 4.0]) == pytest.approx(math.sqrt(2.5))
    with pytest.raises(ValueError, match=r"profiles differ in length: \(2,\) vs \(3,\)"):
        M.profile_distance_db([1.0, 2.0], [1.0, 2.0, 3.0])


def test_envelope_curve_of_a_box_row_and_of_a_box_without_power():
    """A box given as a (1, 8) row (one frame's boxes table) works as a flat row; a box
    whose range bins hold no power at all (-inf dB) has no envelope (nan), not the
    whole velocity axis."""
    v = np.linspace(-5, 5, 11)
    m = np.full((11, 4), -300.0)
    m[7, 1], m[9, 1] = 0.0, -20.0
    env = M.envelope_curve(m, row(0, 0, 10, 0, 3)[None], v, 2.0, levels_db=(10, 25))
    assert env == pytest.approx([1.0, 2.0])
    dead = np.full((11, 4), -np.inf)
    assert np.isnan(M.envelope_curve(dead, row(0, 0, 10, 0, 3), v, 2.0, levels_db=(10,))).all()


def test_refusals_name_what_is_allowed():
    """The matching rule's refusal lists the rules; the PSNR's names both shapes."""
    with pytest.raises(ValueError, match=r"rule 'area' is not known \(allowed: iou-or-centre, iou\)"):
        M.match_frame(np.zeros((1, 4)), np.zeros((1, 8)), 0.5, rule="area")
    with pytest.raises(ValueError, match=r"psnr_db: shapes differ, \(2, 2\) vs \(3, 3\)"):
        M.psnr_db(np.zeros((2, 2)), np.zeros((3, 3)), DR)


def test_matching_breaks_ties_of_iou_in_detection_order():
    """Greedy matching with equal IoUs is decided by order (stable): per group, detection
    A straddles boxes t0 and t1 (IoU 50/150 = 1/3 with each) and detection B overlaps
    t0 alone (also 1/3). In detection order A takes t0 first, then neither (A, t1) nor
    (B, t0) can be taken: one object per group. 4 groups (16 x 8 pairs, where numpy's
    default quicksort is not stable and matched 5 of 8): 4 of 8 objects, every time."""
    truth, det = [], []
    for g in range(4):
        o = 100 * g + 10
        truth += [row(2 * g, 0, 9, o, o + 9), row(2 * g + 1, 0, 9, o + 10, o + 19)]
        det += [[0, 9, o + 5, o + 14], [0, 9, o - 5, o + 4]]
    truth, det = np.array(truth), np.array(det)
    assert M.box_iou(det[:2], truth[:2, 4:]) == pytest.approx(np.array([[1 / 3, 1 / 3], [1 / 3, 0.0]]))
    m = M.match_frame(det, truth, 0.3, rule="iou")
    assert (m.objects, m.detected, m.true_positives, m.false_alarms) == (8, 4, 4, 4)


def test_ssim_of_flat_maps_is_the_luminance_term_with_a_unit_data_range():
    """Two flat maps (no variance: only the luminance term is left) at 0.2 and 0.4 of the
    stated range: SSIM = (2 mu_x mu_y + C1) / (mu_x^2 + mu_y^2 + C1) with
    C1 = (K1 L)^2, K1 = 0.01 and L = 1, the unit scale's data range (Wang et al., IEEE
    TIP 2004, eq. 13): 0.1601 / 0.2001. (L = 2 would give 0.1604 / 0.2004.)"""
    a, b = np.full((16, 16), -90.0), np.full((16, 16), -80.0)   # 0.2 and 0.4 of [-100, -50] dB
    assert M.ssim(a, b, DR) == pytest.approx(0.1601 / 0.2001, abs=1e-9)


def test_kid_is_reproducible_for_a_seed_and_frechet_scales_as_the_square():
    """KID draws its subsets from a seeded generator: the same inputs give the same
    value, another seed another one. The Frechet distance of features scaled by s is s^2
    times theirs (every term is quadratic), down to features of 1e-4 (the ridge that
    keeps the square root defined is relative to the covariances' trace, not absolute)."""
    rng = np.random.default_rng(4)
    a, b = rng.normal(0, 1, (60, 3)), rng.normal(0.5, 1.5, (60, 3))
    k = M.kid(a, b, subsets=5, subset_size=10)
    assert M.kid(a, b, subsets=5, subset_size=10) == k
    assert M.kid(a, b, subsets=5, subset_size=10, seed=1) != k
    fd = M.frechet_distance(a, b)
    assert fd > 0.5
    assert M.frechet_distance(1e-4 * a, 1e-4 * b) == pytest.approx(1e-8 * fd, rel=1e-6)


# ------------------------------------------------------------------ precision
# Features come out of torch, and maps out of datasets, as float32. Every distance is
# computed in double precision whatever its inputs' dtype: float32 carries a relative
# error of 2^-24 = 6e-8 per operation (IEEE 754 binary32), which a difference of two
# close sums (a Frechet or KID of near sets, an RMS of close profiles) amplifies by
# orders of magnitude. Each case below: the float32 input's answer equals that of the
# same numbers widened to float64, to 1e-12 relative; computing in float32 misses by
# more than 1e-8.
def _f32_features(n, d, seed):
    rng = np.random.default_rng(seed)
    # a large common offset: a float32 mean of 1000 + N(0, 1) errs by ~1e-4 absolute
    return (1000.0 + rng.normal(size=(n, d))).astype(np.float32)


@pytest.mark.parametrize("side", ["a", "b"])
@pytest.mark.parametrize("fn", [M.frechet_distance, lambda a, b: M.kid(a, b, subsets=3, subset_size=40)],
                         ids=["frechet", "kid"])
def test_feature_distances_are_computed_in_double_precision_for_float32_features(fn, side):
    a32, b32 = _f32_features(60, 6, 1), _f32_features(60, 6, 2)
    want = fn(a32.astype(np.float64), b32.astype(np.float64))
    got = fn(a32, b32.astype(np.float64)) if side == "a" else fn(a32.astype(np.float64), b32)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert fn(a32, b32) == pytest.approx(want, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("side", ["a", "b"])
def test_profile_distance_is_computed_in_double_precision_for_float32_profiles(side):
    rng = np.random.default_rng(3)
    a32 = (-60.0 + rng.normal(0, 1e-3, 64)).astype(np.float32)
    b32 = (a32 + np.float32(1e-3)).astype(np.float32)
    want = M.profile_distance_db(a32.astype(np.float64), b32.astype(np.float64))
    got = (M.profile_distance_db(a32, b32.astype(np.float64)) if side == "a"
           else M.profile_distance_db(a32.astype(np.float64), b32))
    assert got == pytest.approx(want, rel=1e-12)
    assert M.profile_distance_db(a32, b32) == pytest.approx(want, rel=1e-12)


def test_marginal_profiles_are_computed_in_double_precision_for_float32_maps():
    """range_profile_db / doppler_profile_db sum 10^(x/10) in float64: a float32 power
    of a -60 dBm pixel is 1e-6 to 7 digits, and its mean over a map drifts by more."""
    rng = np.random.default_rng(4)
    m32 = rng.uniform(-100.0, -40.0, (3, 2, 16, 24)).astype(np.float32)
    for fn in (M.range_profile_db, M.doppler_profile_db):
        np.testing.assert_allclose(fn(m32), fn(m32.astype(np.float64)), rtol=1e-13, atol=0)


def test_envelope_curve_is_double_precision_for_a_float32_velocity_axis():
    """A float32 velocity axis (as a dataset stores it) gives the float64 curve: the
    ratio |v_max| / |v_body| is not rounded to float32 (NumPy 2 keeps float32 when a
    float32 scalar meets a Python float)."""
    rng = np.random.default_rng(5)
    m = rng.uniform(-100.0, -40.0, (32, 16))
    v32 = np.linspace(-3.3, 3.3, 32, dtype=np.float32) + np.float32(0.0123)
    box = row(1, 4, 20, 3, 9)
    want = M.envelope_curve(m, box, v32.astype(np.float64), 1.2345678901)
    got = M.envelope_curve(m, box, v32, 1.2345678901)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
