"""Micro-Doppler spectrogram: range-summed slow-time STFT. Pure numpy."""

from __future__ import annotations

import numpy as np

from .processing import window


def slow_time_stft(range_profiles: np.ndarray, *, window_name: str, segment: int, hop: int, n_fft: int
                   ) -> np.ndarray:
    """Short-time Fourier transform along slow time, power summed over range and channels.

    Parameters
    ----------
    range_profiles : ndarray, shape (n_channels, n_chirps, n_range), complex
        Range-FFT output of one frame, restricted to the range bins to sum.
    window_name : str
    segment, hop : int
        STFT segment length and hop, in chirps.
    n_fft : int
        FFT length (>= segment; zero padding interpolates the velocity axis).

    Returns
    -------
    ndarray, shape (n_segments, n_fft), float64
        Power per segment and Doppler bin, fftshifted (index n_fft // 2 is zero
        velocity), normalised so a tone reads its power.
    """
    n_chirps = range_profiles.shape[1]
    starts = np.arange(0, n_chirps - segment + 1, hop)
    w = window(window_name, segment)
    idx = starts[:, None] + np.arange(segment)  # (n_segments, segment)
    seg = range_profiles[:, idx, :] * w[None, None, :, None]  # (n_ch, n_seg, segment, n_range)
    spec = np.fft.fftshift(np.fft.fft(seg, n=n_fft, axis=2), axes=2) / w.sum()  # (n_ch, n_seg, n_fft, n_range)
    return np.sum(np.abs(spec) ** 2, axis=(0, 3)) / range_profiles.shape[0]  # (n_seg, n_fft)
