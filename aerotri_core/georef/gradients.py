"""Matching that survives another season and another sensor: correlation of gradient directions.

Two images of the same ground taken decades apart differ in grey values by a monotonic,
smoothly varying transfer (film and sensor response, exposure, sun, season: a gamma, a
contrast, a shading); the *directions* of their grey-value gradients stay. So both images are
turned into gradient fields, each gradient divided by a soft norm (g / √(|g|² + c²), c the
median gradient length: strong and weak edges count alike, flat noise little), and matched by
the normalised cross-correlation of the two-component fields — the vector form of NCC, as
in the gradient-orientation matching of Fitch, Kadyrov, Christmas & Kittler (2002,
"Orientation correlation", BMVC) and the gradient correlation of Argyriou & Vlachos (2003).

``vector_ncc(search, template, mask)`` correlates a masked template field at every position of
a search field by FFT (``scipy.signal.fftconvolve``), the masked normalisation of Padfield
(2012, "Masked object registration in the Fourier domain", IEEE TIP 21(5)): only the
template's valid pixels count, in both the numerator and the search window's variance.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.signal import fftconvolve

SMOOTH_PX = 1.0  # Gaussian before the gradients: the noise of one pixel out, the edges kept
EDGE_PX = 2  # gradients within this many pixels of invalid data are left out


def gradient_field(image: np.ndarray, valid: np.ndarray | None = None,
                   smooth_px: float = SMOOTH_PX) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gx, gy, mask): soft-normalised gradients of ``image`` along columns and rows (h × w
    each) and where they are valid. Invalid pixels are filled with the mean first and their
    neighbourhood is masked."""
    img = np.asarray(image, float)
    ok = np.isfinite(img) if valid is None else (np.asarray(valid, bool) & np.isfinite(img))
    if not ok.any():
        z = np.zeros(img.shape)
        return z, z.copy(), np.zeros(img.shape, bool)
    fill = np.where(ok, img, float(img[ok].mean()))
    if smooth_px > 0:
        fill = ndimage.gaussian_filter(fill, smooth_px, mode="nearest")
    gy, gx = np.gradient(fill)
    mask = ndimage.binary_erosion(ok, iterations=EDGE_PX, border_value=0) if EDGE_PX else ok
    mag2 = gx * gx + gy * gy
    c2 = float(np.median(mag2[mask])) if mask.any() else 1.0
    norm = np.sqrt(mag2 + max(c2, 1e-12))
    gx, gy = gx / norm, gy / norm
    gx[~mask] = 0.0
    gy[~mask] = 0.0
    return gx, gy, mask


def _corr(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Correlation (not convolution) over the valid positions."""
    return fftconvolve(image, kernel[::-1, ::-1], mode="valid")


def vector_ncc(search: tuple[np.ndarray, ...], template: tuple[np.ndarray, ...],
               mask: np.ndarray | None = None) -> np.ndarray:
    """Normalised cross-correlation of a vector template field at every position where it lies
    inside the search field: an (H − h + 1) × (W − w + 1) array in [−1, 1]; element (r, c) has
    the template's top-left corner at search pixel (c, r). Positions where the search window is
    flat give 0.

    :param search: the components (each H × W) of the search field.
    :param template: the components (each h × w) of the template field.
    :param mask: the template's valid pixels (h × w bool; None: all).
    """
    h, w = template[0].shape
    m = np.ones((h, w)) if mask is None else np.asarray(mask, float)
    n = float(m.sum())
    if n < 4:
        return np.zeros((search[0].shape[0] - h + 1, search[0].shape[1] - w + 1))
    num = 0.0
    var_t = 0.0
    var_s = 0.0
    for s, t in zip(search, template):
        mean_t = float((t * m).sum()) / n
        t0 = (t - mean_t) * m
        var_t += float((t0 * t0).sum())
        num = num + _corr(s, t0)
        s1 = _corr(s, m)
        s2 = _corr(s * s, m)
        var_s = var_s + np.maximum(s2 - s1 * s1 / n, 0.0)
    den = np.sqrt(var_t * var_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(den > 1e-9 * n, num / den, 0.0)
    return np.clip(out, -1.0, 1.0)


def best_peak(surface: np.ndarray, exclusion_px: int) -> tuple[float, float, float, float]:
    """(column, row) of the best maximum with a parabola's sub-pixel offset, its value, and the
    value of the best other local maximum farther than ``exclusion_px`` (−1: none)."""
    from ..measure.correlate import subpixel_peak

    s = np.where(np.isfinite(surface), surface, -np.inf)
    k = int(np.argmax(s))
    r, c = divmod(k, s.shape[1])
    v = float(s[r, c])
    dc, dr = subpixel_peak(s, r, c)
    rest = s.copy()
    rest[max(0, r - exclusion_px):r + exclusion_px + 1, max(0, c - exclusion_px):c + exclusion_px + 1] = -np.inf
    # the second peak must be a local maximum (a slope of the first peak is not a rival)
    local = rest == ndimage.maximum_filter(rest, size=3, mode="nearest")
    rivals = rest[local & np.isfinite(rest)]
    second = float(rivals.max()) if rivals.size else -1.0
    return c + dc, r + dr, v, second
