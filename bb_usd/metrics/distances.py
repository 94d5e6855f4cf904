"""Distribution distances between feature sets: Fréchet distance (FD/FID) and KID.

Both take two arrays of shape (n, d), one row per sample, and are computed in float64.

**Fréchet distance** between Gaussians fitted to the two sets,

    FD = |mu_a - mu_b|^2 + tr(S_a) + tr(S_b) - 2 tr((S_a S_b)^(1/2)).

scipy is not a dependency, so the trace of the matrix square root is computed with numpy
eigen-decompositions of *symmetric* matrices only (no complex `sqrtm`): with R = S_a^(1/2)
(from `eigh(S_a)`, negative round-off eigenvalues clipped to 0), S_a S_b is similar to the
symmetric positive semi-definite R S_b R, so

    tr((S_a S_b)^(1/2)) = sum_i sqrt(lambda_i(R S_b R)),   lambda_i clipped to >= 0.

This is exact for PSD covariances, including the rank-deficient ones that appear when there are
fewer samples than feature dimensions, and it never produces an imaginary part. With fewer
samples than dimensions, `frechet_distance` computes the same quantity from the n x n product
of the centred data matrices (see there), which is much cheaper than d x d eigen-decompositions.

**KID** (Binkowski et al. 2018) is the unbiased estimate of the squared MMD under the cubic
polynomial kernel k(x, y) = (x.y / d + 1)^3, averaged over `subsets` random subsets of
m = min(subset_size, n_a, n_b) rows drawn without replacement from each set; the mean and the
standard deviation over subsets are returned. The unbiased estimate can be slightly negative
for two samples of one distribution.
"""

from __future__ import annotations

import numpy as np

from bb_usd.errors import InputError

_FULL_KERNEL_ENTRIES = 16_000_000  # 4000 x 4000 float64 = 128 MB per kernel matrix


def _as_features(feats: object, name: str) -> np.ndarray:
    x = np.asarray(feats, dtype=np.float64)
    if x.ndim != 2:
        raise InputError(f"{name}: expected a 2-D array (samples, features), got shape {x.shape}")
    if len(x) < 2:
        raise InputError(f"{name}: need at least 2 samples, got {len(x)}")
    if not np.all(np.isfinite(x)):
        raise InputError(f"{name}: features contain NaN or inf")
    return x


def _check_pair(a: np.ndarray, b: np.ndarray) -> None:
    if a.shape[1] != b.shape[1]:
        raise InputError(f"feature sets have different widths: {a.shape[1]} and {b.shape[1]}")


def gaussian_stats(feats: object) -> tuple[np.ndarray, np.ndarray]:
    """Mean and (unbiased, n - 1) covariance of a feature set."""
    x = _as_features(feats, "features")
    return x.mean(axis=0), np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])


def _psd_sqrt(m: np.ndarray) -> np.ndarray:
    """The symmetric PSD square root of a symmetric matrix (eigenvalues clipped to >= 0)."""
    m = (m + m.T) / 2
    w, v = np.linalg.eigh(m)
    return (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T


def trace_sqrt_product(cov_a: np.ndarray, cov_b: np.ndarray) -> float:
    """tr((cov_a cov_b)^(1/2)) via the symmetric product cov_a^(1/2) cov_b cov_a^(1/2)."""
    root = _psd_sqrt(np.asarray(cov_a, dtype=np.float64))
    inner = root @ np.asarray(cov_b, dtype=np.float64) @ root
    w = np.linalg.eigvalsh((inner + inner.T) / 2)
    return float(np.sum(np.sqrt(np.clip(w, 0.0, None))))


def frechet_from_stats(mu_a: np.ndarray, cov_a: np.ndarray, mu_b: np.ndarray, cov_b: np.ndarray) -> float:
    """The Fréchet distance between N(mu_a, cov_a) and N(mu_b, cov_b)."""
    mu_a, mu_b = np.asarray(mu_a, dtype=np.float64), np.asarray(mu_b, dtype=np.float64)
    cov_a, cov_b = np.asarray(cov_a, dtype=np.float64), np.asarray(cov_b, dtype=np.float64)
    diff = mu_a - mu_b
    fd = float(diff @ diff + np.trace(cov_a) + np.trace(cov_b) - 2.0 * trace_sqrt_product(cov_a, cov_b))
    # Round-off can leave a tiny negative number for identical sets.
    return max(fd, 0.0)


def frechet_distance(feats_a: object, feats_b: object) -> float:
    """The Fréchet distance between Gaussians fitted to two feature sets (n, d).

    With at least d samples in each set it goes through the d x d covariances
    (`frechet_from_stats`). With fewer (the usual case for 1280-d image features) it uses the
    centred data matrices A (n_a x d), B (n_b x d) instead: S_a = A'A / (n_a - 1), and the
    non-zero eigenvalues of S_a S_b are those of the symmetric PSD (M M') / ((n_a - 1)(n_b - 1))
    with M = A B' (n_a x n_b), so tr((S_a S_b)^(1/2)) comes from `eigvalsh` of an n x n matrix.
    Both give the same number (a test checks it); the second is far cheaper when n << d.
    """
    a, b = _as_features(feats_a, "feats_a"), _as_features(feats_b, "feats_b")
    _check_pair(a, b)
    d = a.shape[1]
    if min(len(a), len(b)) >= d:
        return frechet_from_stats(*gaussian_stats(a), *gaussian_stats(b))
    return _frechet_from_samples(a, b)


def _frechet_from_samples(a: np.ndarray, b: np.ndarray) -> float:
    mu_a, mu_b = a.mean(axis=0), b.mean(axis=0)
    ca, cb = a - mu_a, b - mu_b
    na, nb = len(a) - 1, len(b) - 1
    m = ca @ cb.T
    small = m @ m.T if m.shape[0] <= m.shape[1] else m.T @ m
    w = np.linalg.eigvalsh((small + small.T) / 2)
    trace_sqrt = float(np.sum(np.sqrt(np.clip(w, 0.0, None)))) / np.sqrt(na * nb)
    diff = mu_a - mu_b
    fd = float(diff @ diff + np.sum(ca * ca) / na + np.sum(cb * cb) / nb - 2.0 * trace_sqrt)
    return max(fd, 0.0)


def polynomial_kernel(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """k(x, y) = (x.y / d + 1)^3, the KID kernel."""
    d = x.shape[1]
    return (x @ y.T / d + 1.0) ** 3


def mmd2_unbiased(x: np.ndarray, y: np.ndarray) -> float:
    """The unbiased squared MMD between two equally sized samples under the KID kernel."""
    m = len(x)
    kxx, kyy, kxy = polynomial_kernel(x, x), polynomial_kernel(y, y), polynomial_kernel(x, y)
    off = m * (m - 1)
    return float((kxx.sum() - np.trace(kxx)) / off + (kyy.sum() - np.trace(kyy)) / off - 2.0 * kxy.mean())


def kernel_inception_distance(
    a: object, b: object, subsets: int = 100, subset_size: int = 1000, seed: int = 0
) -> tuple[float, float]:
    """KID between two feature sets: (mean, std) of the unbiased MMD^2 over random subsets.

    The subset size is min(subset_size, len(a), len(b)); each subset draws that many rows of
    each set without replacement, from numpy default_rng(seed). When both sets are no larger
    than the subset size, every subset is the whole of both sets, so the std is 0: it measures
    subset variation, not the sampling error of the sets.
    """
    x, y = _as_features(a, "a"), _as_features(b, "b")
    _check_pair(x, y)
    if subsets < 1 or subset_size < 2:
        raise InputError(f"kid: subsets must be >= 1 and subset_size >= 2, got {subsets}, {subset_size}")
    m = min(subset_size, len(x), len(y))
    rng = np.random.default_rng(seed)
    values = np.empty(subsets)
    # Small enough sets: the kernel matrices are computed once and each subset indexes them.
    full = (
        len(x) * len(y) <= _FULL_KERNEL_ENTRIES
        and len(x) ** 2 <= _FULL_KERNEL_ENTRIES
        and len(y) ** 2 <= _FULL_KERNEL_ENTRIES
    )
    if full:
        kxx, kyy, kxy = polynomial_kernel(x, x), polynomial_kernel(y, y), polynomial_kernel(x, y)
    off = m * (m - 1)
    for i in range(subsets):
        ix = rng.choice(len(x), m, replace=False)
        iy = rng.choice(len(y), m, replace=False)
        if full:
            sxx, syy = kxx[np.ix_(ix, ix)], kyy[np.ix_(iy, iy)]
            values[i] = (
                (sxx.sum() - np.trace(sxx)) / off + (syy.sum() - np.trace(syy)) / off - 2.0 * kxy[np.ix_(ix, iy)].mean()
            )
        else:
            values[i] = mmd2_unbiased(x[ix], y[iy])
    return float(values.mean()), float(values.std())
