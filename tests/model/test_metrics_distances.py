"""Fréchet distance and KID: behaviour against closed forms and simple distributions."""

import numpy as np
import pytest

from bb_usd.errors import InputError
from bb_usd.metrics.distances import (
    frechet_distance,
    frechet_from_stats,
    kernel_inception_distance,
    mmd2_unbiased,
    trace_sqrt_product,
)


def _random_spd(rng, d):
    a = rng.normal(size=(d, d))
    return a @ a.T / d + 0.1 * np.eye(d)


def test_fd_of_a_set_with_itself_is_zero():
    x = np.random.default_rng(0).normal(size=(300, 16))
    assert frechet_distance(x, x) == pytest.approx(0.0, abs=1e-8)


def test_fd_rank_deficient_covariance_itself_is_zero():
    # Fewer samples than dimensions: singular covariances, as with 1280-d image features.
    x = np.random.default_rng(1).normal(size=(20, 64))
    assert frechet_distance(x, x) == pytest.approx(0.0, abs=1e-6)


def test_fd_few_samples_path_matches_the_covariance_path():
    from bb_usd.metrics.distances import gaussian_stats

    rng = np.random.default_rng(7)
    a = rng.normal(size=(30, 80)) * rng.uniform(0.2, 2.0, 80)
    b = rng.normal(size=(45, 80)) + 0.3
    via_cov = frechet_from_stats(*gaussian_stats(a), *gaussian_stats(b))
    assert frechet_distance(a, b) == pytest.approx(via_cov, rel=1e-6)  # the d x d path adds sqrt(round-off)
    assert frechet_distance(b, a) == pytest.approx(via_cov, rel=1e-6)


def test_fd_closed_form_diagonal_gaussians():
    # N(mu_a, diag(sa^2)) vs N(mu_b, diag(sb^2)): FD = |mu_a - mu_b|^2 + sum (sa - sb)^2.
    mu_a, mu_b = np.array([0.0, 1.0, -2.0]), np.array([1.0, 1.0, 0.0])
    sa, sb = np.array([1.0, 2.0, 0.5]), np.array([2.0, 1.0, 0.5])
    expected = np.sum((mu_a - mu_b) ** 2) + np.sum((sa - sb) ** 2)
    assert frechet_from_stats(mu_a, np.diag(sa**2), mu_b, np.diag(sb**2)) == pytest.approx(expected)


def test_fd_closed_form_non_commuting_covariances():
    # tr sqrt(A B) equals the sum of square roots of the (real, >= 0) eigenvalues of A B.
    rng = np.random.default_rng(2)
    a, b = _random_spd(rng, 6), _random_spd(rng, 6)
    expected = float(np.sum(np.sqrt(np.linalg.eigvals(a @ b).real)))
    assert trace_sqrt_product(a, b) == pytest.approx(expected, rel=1e-9)
    mu_a, mu_b = rng.normal(size=6), rng.normal(size=6)
    fd = frechet_from_stats(mu_a, a, mu_b, b)
    assert fd == pytest.approx(np.sum((mu_a - mu_b) ** 2) + np.trace(a) + np.trace(b) - 2 * expected)


def test_fd_from_samples_matches_the_gaussians():
    rng = np.random.default_rng(3)
    a, b = _random_spd(rng, 4), _random_spd(rng, 4)
    mu_a, mu_b = np.zeros(4), np.array([0.5, 0.0, -0.5, 1.0])
    xa = rng.multivariate_normal(mu_a, a, size=200_000)
    xb = rng.multivariate_normal(mu_b, b, size=200_000)
    assert frechet_distance(xa, xb) == pytest.approx(frechet_from_stats(mu_a, a, mu_b, b), rel=0.03)


def test_fd_matches_scipy_sqrtm():
    from scipy import linalg  # the test extra's reference implementation

    rng = np.random.default_rng(4)
    a, b = _random_spd(rng, 8), _random_spd(rng, 8)
    expected = float(np.trace(linalg.sqrtm(a @ b)).real)
    assert trace_sqrt_product(a, b) == pytest.approx(expected, rel=1e-7)


def test_kid_same_distribution_near_zero_and_shifted_positive():
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(500, 32)), rng.normal(size=(500, 32))
    same_mean, same_std = kernel_inception_distance(x, y, subsets=20, subset_size=200)
    shifted = y + 0.5
    shift_mean, shift_std = kernel_inception_distance(x, shifted, subsets=20, subset_size=200)
    assert abs(same_mean) < 0.02
    assert shift_mean > 0.1
    assert shift_mean > 10 * max(abs(same_mean), same_std)


def test_kid_is_seeded_and_subset_size_is_capped():
    rng = np.random.default_rng(6)
    x, y = rng.normal(size=(50, 8)), rng.normal(size=(40, 8)) + 1.0
    a = kernel_inception_distance(x, y, subsets=5, seed=3)
    assert a == kernel_inception_distance(x, y, subsets=5, seed=3)
    # subset size min(1000, 50, 40) = 40 draws every row of y: with one subset of x equal to the
    # whole set as well, the estimate is the full-sample unbiased MMD^2.
    full = mmd2_unbiased(x[:40], y)
    assert np.isfinite(a[0]) and a[0] > 0
    assert kernel_inception_distance(x[:40], y, subsets=3)[0] == pytest.approx(full)


def test_kid_cached_kernels_match_per_subset_computation(monkeypatch):
    from bb_usd.metrics import distances

    rng = np.random.default_rng(8)
    x, y = rng.normal(size=(60, 10)), rng.normal(size=(50, 10)) + 0.2
    cached = kernel_inception_distance(x, y, subsets=7, subset_size=30, seed=2)
    monkeypatch.setattr(distances, "_FULL_KERNEL_ENTRIES", 0)
    direct = kernel_inception_distance(x, y, subsets=7, subset_size=30, seed=2)
    assert cached == pytest.approx(direct, rel=1e-10)


def test_bad_inputs_are_one_line_errors():
    with pytest.raises(InputError, match="different widths"):
        frechet_distance(np.zeros((5, 3)), np.zeros((5, 4)))
    with pytest.raises(InputError, match="at least 2 samples"):
        frechet_distance(np.zeros((1, 3)), np.zeros((5, 3)))
    with pytest.raises(InputError, match="NaN"):
        kernel_inception_distance(np.full((5, 3), np.nan), np.zeros((5, 3)))
