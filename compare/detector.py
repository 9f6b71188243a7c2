"""The paper's detector (denoiser + foreground detector) and the CFAR baselines.

The paper's system (its Fig. 6, and the authors' earlier denoiser, its Fig. 3):

1. `Denoiser` (`neural_gen.denoiser`, which also makes the generator's clean
   targets from labelled maps without clean twins): three convolutional autoencoders
   in parallel, one on each of three consecutive noisy frames (t-1, t, t+1), whose
   outputs a 1 x 1 convolution fuses into one clean frame t, trained on one source's
   (noisy, clean) pairs.
2. `ForegroundDetector`: OpenCV contrib's ``bgsegm`` MOG (KaewTraKulPong &
   Bowden 2001, the algorithm of MATLAB's ``vision.ForegroundDetector`` that the paper
   used) with three Gaussian modes and background ratio 0.7, on 8-bit frames
   quantised from the same dynamic range. Its background model is learnt from
   ``history`` denoised training frames, then each test frame is judged with learning
   off (so a frame's result does not depend on the order of the test set).
3. Boxes: 8-connected components of the foreground mask
   (``cv2.connectedComponentsWithStats``) of at least ``min_area`` bins, after an
   optional morphological closing (``close_bins``) that joins a blob's fragments.

`Cfar`: cell-averaging and ordered-statistic CFAR on the noisy maps' linear
power, the classical baseline that needs no training; thresholds from the closed
forms for square-law detected Gaussian noise (exponential power):
CA: ``alpha = N (Pfa^(-1/N) - 1)`` (Richards, Fundamentals of Radar Signal
Processing, 2nd ed., eq. 6.21); OS (Rohling 1983): ``Pfa = prod_{i=0}^{k-1} (N - i) /
(N - i + T)``, solved for T. Training cells wrap in Doppler (the axis is periodic)
and reflect at the range edges.

torch and cv2 load with this module, never with ``import compare``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cv2
import numpy as np
from fmcw_sim.db import DynamicRange
# the denoiser has one implementation, shared with the generator's path from labelled maps
# without clean twins; its names stay importable from here
from neural_gen.denoiser import Denoiser, DenoiserSettings, denoise, train_denoiser, triplets  # noqa: F401

if not hasattr(cv2, "bgsegm"):  # pragma: no cover - the dependency is opencv-contrib
    raise ImportError("compare's foreground detector needs OpenCV's contrib modules (cv2.bgsegm): "
                      "pip install opencv-contrib-python-headless (not opencv-python)")


# ------------------------------------------------------------------ foreground detector
class ForegroundDetector:
    """Mixture-of-Gaussians foreground detection (``cv2.bgsegm`` MOG, 3 modes) on
    8-bit frames, then boxes of the connected components.

    `fit` learns the background from a stack of frames (in order, learning
    rate 1/history as MOG's default); `apply` judges frames with learning off.
    """

    def __init__(self, *, history: int = 200, n_mixtures: int = 3, background_ratio: float = 0.7,
                 noise_sigma: float = 0.0, min_area: int = 2, close_bins: int = 0):
        self.close_bins = int(close_bins)
        self.history, self.n_mixtures = int(history), int(n_mixtures)
        self.background_ratio, self.noise_sigma, self.min_area = background_ratio, noise_sigma, int(min_area)
        self._mog = cv2.bgsegm.createBackgroundSubtractorMOG(history=self.history, nmixtures=self.n_mixtures,
                                                             backgroundRatio=self.background_ratio,
                                                             noiseSigma=self.noise_sigma)
        self.fitted = False

    def fit(self, frames_u8: np.ndarray) -> ForegroundDetector:
        """Learn the background from a stack of frames, in order.

        Parameters
        ----------
        frames_u8 : ndarray of uint8, shape (n, H, W)
            Frames as 8-bit images (``DynamicRange.to_uint8``), n >= 1.

        Returns
        -------
        ForegroundDetector
            This detector, fitted.

        Raises
        ------
        ValueError
            ``frames_u8`` is not a non-empty (n, H, W) uint8 stack.
        """
        frames = np.asarray(frames_u8)
        if frames.dtype != np.uint8 or frames.ndim != 3 or not len(frames):
            raise ValueError(f"fit takes a non-empty (n, H, W) uint8 stack, got {frames.dtype} {frames.shape}")
        for f in frames:
            self._mog.apply(np.ascontiguousarray(f))
        self.fitted = True
        return self

    def mask(self, frame_u8: np.ndarray) -> np.ndarray:
        """Foreground bins of one frame, with learning off.

        Parameters
        ----------
        frame_u8 : ndarray of uint8, shape (H, W)
            One frame as an 8-bit image.

        Returns
        -------
        ndarray of bool, shape (H, W)
            True where MOG judges the bin foreground (after the closing of
            ``close_bins``, if any).

        Raises
        ------
        RuntimeError
            Before `fit`.
        ValueError
            ``frame_u8`` is not an (H, W) uint8 image.
        """
        if not self.fitted:
            raise RuntimeError("ForegroundDetector.fit first: MOG needs a background to compare with")
        f = np.ascontiguousarray(frame_u8)
        if f.dtype != np.uint8 or f.ndim != 2:
            raise ValueError(f"a frame is an (H, W) uint8 image, got {f.dtype} {f.shape}")
        m = self._mog.apply(f, learningRate=0.0)
        if self.close_bins > 1:  # join the fragments of one blob (a morphological closing)
            m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, np.ones((self.close_bins, self.close_bins), np.uint8))
        return m > 0

    def apply(self, frame_u8: np.ndarray) -> np.ndarray:
        """Boxes (n, 4) (doppler_lo, doppler_hi, range_lo, range_hi) of one frame's foreground.

        Parameters
        ----------
        frame_u8 : ndarray of uint8, shape (H, W)
            One frame as an 8-bit image.

        Returns
        -------
        ndarray of int64, shape (n, 4)
            Inclusive bins of the connected components of `mask` of at least
            ``min_area`` bins.
        """
        return mask_boxes(self.mask(frame_u8), self.min_area)


def mask_boxes(mask: np.ndarray, min_area: int = 1) -> np.ndarray:
    """Boxes (n, 4) (doppler_lo, doppler_hi, range_lo, range_hi), inclusive, of the
    8-connected components of a boolean (D, R) mask with at least ``min_area`` bins.

    Parameters
    ----------
    mask : ndarray of bool, shape (D, R)
    min_area : int
        Smallest component kept, in bins.

    Returns
    -------
    ndarray of int64, shape (n, 4)
    """
    return mask_boxes_scored(mask, None, min_area)[0]


def mask_boxes_scored(mask: np.ndarray, values: np.ndarray | None, min_area: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The boxes of `mask_boxes`, each with the peak of ``values`` over its component's bins.

    Parameters
    ----------
    mask : ndarray of bool, shape (D, R)
    values : ndarray, shape (D, R), or None
        What a box's score is the maximum of, over the bins of its component (not of
        its bounding box); None gives NaN scores.
    min_area : int
        Smallest component kept, in bins.

    Returns
    -------
    boxes : ndarray of int64, shape (n, 4)
    scores : ndarray of float64, shape (n,)
    """
    n, labels, stats, _ = cv2.connectedComponentsWithStats(np.asarray(mask).astype(np.uint8), connectivity=8)
    keep = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_area]  # label 0 is the background
    boxes = np.asarray([(stats[i, cv2.CC_STAT_TOP], stats[i, cv2.CC_STAT_TOP] + stats[i, cv2.CC_STAT_HEIGHT] - 1,
                         stats[i, cv2.CC_STAT_LEFT], stats[i, cv2.CC_STAT_LEFT] + stats[i, cv2.CC_STAT_WIDTH] - 1)
                        for i in keep], np.int64).reshape(-1, 4)
    if values is None or not keep:
        return boxes, np.full(len(boxes), np.nan)
    from scipy import ndimage

    peaks = ndimage.maximum(np.asarray(values, np.float64), labels, index=keep)
    return boxes, np.asarray(peaks, np.float64).reshape(-1)


# ------------------------------------------------------------------ CFAR
def ca_cfar_alpha(n_cells: int, pfa: float) -> float:
    """CA-CFAR threshold multiplier for N training cells of exponential noise.

    Parameters
    ----------
    n_cells : int
        Training cells N.
    pfa : float
        False-alarm probability per cell, in (0, 1).

    Returns
    -------
    float
        alpha = N (pfa^(-1/N) - 1): the threshold is alpha times the cells' mean power.

    References
    ----------
    M. A. Richards, *Fundamentals of Radar Signal Processing*, 2nd ed., McGraw-Hill,
    2014, eq. (6.21).
    """
    return n_cells * (pfa ** (-1.0 / n_cells) - 1.0)


def os_cfar_factor(n_cells: int, k: int, pfa: float) -> float:
    """OS-CFAR scale T on the k-th smallest of N cells for a false-alarm rate ``pfa``
    (Rohling 1983): solves prod_{i=0}^{k-1} (N - i) / (N - i + T) = pfa.

    Parameters
    ----------
    n_cells : int
        Training cells N.
    k : int
        Rank of the ordered statistic, 1 <= k <= N.
    pfa : float
        False-alarm probability per cell, in (0, 1).

    Returns
    -------
    float
        T: the threshold is T times the k-th smallest cell's power.

    Raises
    ------
    ValueError
        ``k`` outside 1..N.

    References
    ----------
    H. Rohling, "Radar CFAR thresholding in clutter and multiple target
    situations", IEEE Trans. Aerospace and Electronic Systems 19 (4), 1983.
    """
    from scipy.optimize import brentq

    if not 1 <= k <= n_cells:
        raise ValueError(f"OS-CFAR rank k must lie in 1..{n_cells}, got {k}")

    def log_pfa(t):
        i = np.arange(k)
        return float(np.sum(np.log(n_cells - i) - np.log(n_cells - i + t))) - math.log(pfa)

    hi = 1.0
    while log_pfa(hi) > 0:
        hi *= 2.0
    return float(brentq(log_pfa, 0.0, hi, xtol=1e-12))


def ca_cfar_pfa(n_cells: int, alpha: float) -> float:
    """The false-alarm probability of a CA-CFAR multiplier: ``(1 + alpha / N)^(-N)``,
    the inverse of `ca_cfar_alpha` (Richards, eq. 6.21).

    Parameters
    ----------
    n_cells : int
        Training cells N.
    alpha : float
        Threshold multiplier, >= 0.

    Returns
    -------
    float
    """
    return float((1.0 + alpha / n_cells) ** (-n_cells))


def os_cfar_pfa(n_cells: int, k: int, factor: float) -> float:
    """The false-alarm probability of an OS-CFAR scale T on the k-th of N cells (Rohling
    1983): ``prod_{i=0}^{k-1} (N - i) / (N - i + T)``, the inverse of `os_cfar_factor`.

    Parameters
    ----------
    n_cells : int
        Training cells N.
    k : int
        Rank of the ordered statistic, 1 <= k <= N.
    factor : float
        The scale T, >= 0.

    Returns
    -------
    float
    """
    i = np.arange(k)
    return float(np.exp(np.sum(np.log(n_cells - i) - np.log(n_cells - i + factor))))


@dataclass(frozen=True)
class Cfar:
    """2-D CFAR on a (D, R) map of linear power.

    ``kind``: ``"ca"`` (mean of the training cells) or ``"os"`` (their ``rank``-th
    ordered value, default 3/4 of N, Rohling's usual choice). ``guard`` and ``train``
    are half-widths in bins on both axes: the window is (2 (guard + train) + 1)^2
    minus the (2 guard + 1)^2 guard square around the cell under test.

    Examples
    --------
    Exponential noise with one 4-bin target 40 dB up:

    >>> import numpy as np
    >>> from compare.detector import Cfar
    >>> power = np.random.default_rng(0).exponential(1e-12, (64, 64))
    >>> power[40:42, 20:22] *= 1e4
    >>> Cfar(kind="os", pfa=1e-4).apply(10 * np.log10(power))   # (doppler_lo, doppler_hi, range_lo, range_hi)
    array([[40, 41, 20, 21]])
    """

    kind: str = "ca"
    pfa: float = 1e-3
    guard: int = 2
    train: int = 4
    rank: int | None = None
    min_area: int = 1
    #: Doppler bins on each side of zero velocity left out (0: none): a moving-target
    #: detector ignores the static clutter line, as MTI processing would
    notch_bins: int = 0
    #: dB added to the threshold of ``pfa`` (`raised`): thresholds far above the noise (a
    #: false-alarm probability below what a float can hold) stay exact
    raise_db: float = 0.0

    def __post_init__(self):
        if self.kind not in ("ca", "os"):
            raise ValueError(f"Cfar.kind must be 'ca' or 'os', got {self.kind!r}")
        if not 0.0 < self.pfa < 1.0:
            raise ValueError(f"Cfar.pfa must lie in (0, 1), got {self.pfa}")
        if self.guard < 0 or self.train < 1:
            raise ValueError(f"Cfar needs guard >= 0 and train >= 1, got {self.guard}, {self.train}")

    @property
    def footprint(self) -> np.ndarray:
        """The training cells around the cell under test: a bool array of shape
        (2 (guard + train) + 1,) * 2, False on the guard square."""
        n = 2 * (self.guard + self.train) + 1
        fp = np.ones((n, n), bool)
        c = self.guard + self.train
        fp[c - self.guard:c + self.guard + 1, c - self.guard:c + self.guard + 1] = False
        return fp

    @property
    def n_cells(self) -> int:
        """Number of training cells N (True cells of `footprint`)."""
        return int(self.footprint.sum())

    @property
    def k(self) -> int:
        """OS-CFAR rank: ``rank``, or round(3/4 N) (Rohling 1983's usual choice)."""
        return self.rank if self.rank is not None else max(1, round(0.75 * self.n_cells))

    def threshold(self, power: np.ndarray) -> np.ndarray:
        """The CFAR threshold of every cell.

        The noise level is the training cells' mean (CA) or their k-th smallest value
        (OS), times the factor that gives a false-alarm rate ``pfa`` on exponentially
        distributed noise power. The window wraps on the Doppler axis (axis 0, periodic)
        and reflects at the range edges.

        Parameters
        ----------
        power : ndarray, shape (D, R)
            Linear power (not dB).

        Returns
        -------
        ndarray of float64, shape (D, R)
            The threshold in the unit of ``power``.

        References
        ----------
        H. Rohling, "Radar CFAR thresholding in clutter and multiple target
        situations", IEEE Trans. Aerospace and Electronic Systems 19 (4), 1983.
        """
        from scipy import ndimage

        p = np.asarray(power, np.float64)
        pad = self.guard + self.train
        # Doppler (axis 0) is periodic: wrap; range: reflect at the edges
        padded = np.pad(np.pad(p, ((pad, pad), (0, 0)), mode="wrap"), ((0, 0), (pad, pad)), mode="reflect")
        fp = self.footprint
        if self.kind == "ca":
            level = ndimage.correlate(padded, fp.astype(np.float64), mode="constant") / self.n_cells
        else:
            level = ndimage.rank_filter(padded, rank=self.k - 1, footprint=fp, mode="constant")
        return self.factor * level[pad:-pad, pad:-pad]

    def mask(self, map_db: np.ndarray) -> np.ndarray:
        """The cells above the CFAR threshold.

        Parameters
        ----------
        map_db : ndarray, shape (D, R)
            One map in dB (fftshifted Doppler axis first).

        Returns
        -------
        ndarray of bool, shape (D, R)
            True above `threshold`; False on the ``notch_bins`` Doppler rows each
            side of zero velocity.
        """
        p = 10.0 ** (np.asarray(map_db, np.float64) / 10.0)
        return self._hits(p, self.threshold(p))

    def _hits(self, power: np.ndarray, threshold: np.ndarray) -> np.ndarray:
        hit = power > threshold
        if self.notch_bins > 0:  # the fftshifted axis: zero velocity at row n // 2
            z = power.shape[0] // 2
            hit[max(0, z - self.notch_bins + 1):z + self.notch_bins] = False
        return hit

    @property
    def factor(self) -> float:
        """The threshold's multiplier of the noise level: alpha (CA) or T (OS) of ``pfa``,
        times ``10^(raise_db / 10)``."""
        f = ca_cfar_alpha(self.n_cells, self.pfa) if self.kind == "ca" else os_cfar_factor(self.n_cells, self.k,
                                                                                            self.pfa)
        return f * 10.0 ** (self.raise_db / 10.0)

    @property
    def log10_pfa(self) -> float:
        """log10 of the false-alarm probability of the threshold in use (``pfa`` raised by
        ``raise_db``) on exponential noise; a log, so that thresholds far above the noise
        keep a number (Richards eq. 6.21; Rohling 1983)."""
        n, f = self.n_cells, self.factor
        if self.kind == "ca":
            return float(-n * np.log10(1.0 + f / n))
        i = np.arange(self.k)
        return float(np.sum(np.log10(n - i) - np.log10(n - i + f)))

    def raised(self, by_db: float) -> Cfar:
        """This CFAR with its threshold ``by_db`` dB higher (lower for a negative value).

        Parameters
        ----------
        by_db : float
            dB added to the threshold.

        Returns
        -------
        Cfar
            The same window and ``pfa``, ``raise_db`` increased by ``by_db``.
        """
        from dataclasses import replace

        return replace(self, raise_db=self.raise_db + float(by_db))

    def detect(self, map_db: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Boxes of `apply`, each scored by its component's peak of power over threshold (dB).

        A score s means the box's strongest cell is s dB above this CFAR's threshold: a
        CFAR whose threshold is s dB higher would still detect that cell (the score is the
        cell's test statistic over its threshold, on the scale that `raised` moves).

        Parameters
        ----------
        map_db : ndarray, shape (D, R)
            One noisy map in dB.

        Returns
        -------
        boxes : ndarray of int64, shape (n, 4)
        scores : ndarray of float64, shape (n,)
            dB above the threshold, > 0.
        """
        p = 10.0 ** (np.asarray(map_db, np.float64) / 10.0)
        thr = self.threshold(p)
        with np.errstate(divide="ignore"):
            ratio_db = 10.0 * np.log10(p / thr)
        return mask_boxes_scored(self._hits(p, thr), ratio_db, self.min_area)

    def apply(self, map_db: np.ndarray) -> np.ndarray:
        """Boxes (n, 4) of the connected detections of one noisy dB map.

        Parameters
        ----------
        map_db : ndarray, shape (D, R)
            One noisy map in dB.

        Returns
        -------
        ndarray of int64, shape (n, 4)
            (doppler_lo, doppler_hi, range_lo, range_hi), inclusive, of the components
            of `mask` of at least ``min_area`` bins.
        """
        return mask_boxes(self.mask(map_db), self.min_area)


# ------------------------------------------------------------------ the paper's system
@dataclass
class PaperDetector:
    """A trained denoiser + a fitted foreground detector, on one dynamic range."""

    denoiser: Denoiser
    foreground: ForegroundDetector
    dynamic_range: DynamicRange
    train_seconds: float
    device: str = "cpu"

    def denoise_db(self, noisy_db: np.ndarray) -> np.ndarray:
        """Denoised sequences in [0, 1] (S, F, H, W) from noisy dB sequences.

        Parameters
        ----------
        noisy_db : ndarray, shape (S, F, H, W)
            Noisy maps in dB, mapped to [0, 1] by the detector's dynamic range.

        Returns
        -------
        ndarray of float32, shape (S, F, H, W)
        """
        return denoise(self.denoiser, self.dynamic_range.to_unit(noisy_db), device=self.device)

    def detect(self, denoised_unit: np.ndarray) -> list[list[np.ndarray]]:
        """Boxes per sequence and frame from denoised sequences in [0, 1].

        Parameters
        ----------
        denoised_unit : ndarray, shape (S, F, H, W)
            What `denoise_db` gives.

        Returns
        -------
        list of S lists of F ndarrays, each shape (n, 4)
            The foreground detector's boxes.
        """
        return [[b for b, _ in seq] for seq in self.detect_scored(denoised_unit)]

    def detect_scored(self, denoised_unit: np.ndarray) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """Boxes per sequence and frame, each scored by the denoised map's peak in its blob.

        The score is the highest denoised value over the bins of the blob (the connected
        component of the foreground mask, after the closing): the denoiser is trained
        with cross-entropy towards the clean map on [0, 1], so its output is its
        estimate of the clean level, and the blob's peak is the strongest evidence of an
        object in it. The peak, not the mean or the sum, so that a blob's score does not
        fall with the weak bins at its rim or rise with its size (a large blob of
        clutter); MOG's mask itself is binary and gives no order.

        Parameters
        ----------
        denoised_unit : ndarray, shape (S, F, H, W)
            What `denoise_db` gives.

        Returns
        -------
        list of S lists of F (boxes, scores)
            Boxes (n, 4) of `detect` and their scores (n,) in [0, 1].
        """
        den = np.clip(denoised_unit, 0, 1)
        u8 = np.rint(den * 255).astype(np.uint8)
        fg = self.foreground
        return [[mask_boxes_scored(fg.mask(f8), f, fg.min_area) for f8, f in zip(s8, s)] for s8, s in zip(u8, den)]


def train_paper_detector(noisy_db: np.ndarray, clean_db: np.ndarray, dynamic_range: DynamicRange,
                         settings: DenoiserSettings, *, seed: int, history: int = 200, min_area: int = 2,
                         close_bins: int = 0, device: str = "cpu", log=None) -> PaperDetector:
    """Train the denoiser on (noisy, clean) dB sequences (S, F, H, W) and fit the MOG
    background on ``history`` of its denoised training frames (in a seeded random order).

    Parameters
    ----------
    noisy_db, clean_db : ndarray, shape (S, F, H, W)
        Training sequences in dB.
    dynamic_range : fmcw_sim.db.DynamicRange
        Maps dB to [0, 1] for the denoiser and to 8 bits for MOG; required.
    settings : DenoiserSettings
    seed : int
        Seeds the training and the frames MOG learns from.
    history : int
        Denoised training frames the MOG background is learnt from.
    min_area : int
        Smallest blob kept, in bins.
    close_bins : int
        Side of the morphological closing that joins a blob's fragments (0: none).
    device : str
    log : callable, optional

    Returns
    -------
    PaperDetector
        The trained system, with its training seconds.

    References
    ----------
    P. KaewTraKulPong and R. Bowden, "An improved adaptive background mixture model
    for real-time tracking with shadow detection", AVBS 2001 (the MOG algorithm).
    """
    net, seconds = train_denoiser(dynamic_range.to_unit(noisy_db), dynamic_range.to_unit(clean_db), settings,
                                  seed=seed, device=device, log=log)
    t0 = time.perf_counter()
    n_seq, n_fr = noisy_db.shape[:2]
    pick = np.random.default_rng(seed).permutation(n_seq * n_fr)[:history]
    seqs = np.unique(pick // n_fr)  # denoise only the sequences that hold the picked frames
    den = denoise(net, dynamic_range.to_unit(noisy_db[seqs]), device=device)
    where = {int(s): i for i, s in enumerate(seqs)}
    frames = np.stack([den[where[int(k // n_fr)], int(k % n_fr)] for k in pick])
    fg = ForegroundDetector(history=history, min_area=min_area, close_bins=close_bins)
    fg.fit(np.rint(frames * 255).astype(np.uint8))
    return PaperDetector(net, fg, dynamic_range, seconds + time.perf_counter() - t0, str(device))
