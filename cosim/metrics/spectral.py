"""The internal model's components of an error signal: exact DFT bins at 0, sigma_p and 2 sigma_p (eq. 14-16).

Over a whole number of periods each removed frequency omega is the exact bin ``j = omega N H / 2 pi`` of the N
samples; its amplitude is the signed mean for j = 0 and ``2 |X_j| / N`` otherwise. :func:`dft_bins` and
:func:`bin_amplitude` are those two rules, used by the reference (:func:`spectral_components`, one FFT) and by the
streamed evaluation (``cosim.metrics.online``, the bins summed chunk by chunk).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bin_amplitude", "dft_bins", "spectral_components"]


def dft_bins(omegas: list[float], N: int, H: float) -> list[int]:
    """The DFT bin of each angular frequency [rad/s] over ``N`` samples every ``H`` [s]; ValueError if one is off a bin."""
    bins = []
    for w in omegas:
        j_float = w * N * H / (2 * math.pi)
        j = round(j_float)
        if abs(j_float - j) > 1e-6 or j > N // 2:
            raise ValueError(f"omega = {w} rad/s is not on a DFT bin of {N} samples at H = {H} s (bin {j_float:.6f})")
        bins.append(j)
    return bins


def bin_amplitude(X: complex, j: int, N: int) -> float:
    """The amplitude bin ``j``'s coefficient ``X`` stands for: the mean (signed) for j = 0, else ``2 |X| / N``."""
    return float(X.real / N) if j == 0 else float(2 * abs(X) / N)


def spectral_components(x: np.ndarray, H: float, omegas: list[float]) -> tuple[list[float], float]:
    """Amplitudes of ``x`` at the angular frequencies ``omegas`` [rad/s] and the RMS of the rest.

    ``x`` must span whole periods of every omega (its length N H a multiple of 2 pi / omega). The residual is the
    RMS of ``x`` with those bins removed (inverse real FFT).
    """
    x = np.asarray(x, dtype=float)
    N = x.size
    X = np.fft.rfft(x)
    amps = []
    for j in dft_bins(omegas, N, H):
        amps.append(bin_amplitude(complex(X[j]), j, N))
        X[j] = 0.0
    residual = np.fft.irfft(X, n=N)
    return amps, float(np.sqrt(np.mean(residual**2)))
