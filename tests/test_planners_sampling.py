"""k-means sampling of the Mission Zone (Eq. 1-3) and projection of mission points to free space."""

import numpy as np
import pytest
from swarmzoo.planners.sampling import kmeans, project_to_free, sample_zone


def test_sample_zone_in_bounds_and_outside_inflated_obstacles():
    obs = np.array([[5.0, 5.0, 1.0], [2.0, 8.0, 0.5]])
    pts = sample_zone((10.0, 12.0), 4000, np.random.default_rng(0), obs, clearance=0.3)
    assert pts.shape == (4000, 2)
    assert pts.min() >= 0.0 and np.all(pts.max(axis=0) <= (10.0, 12.0))
    d = np.linalg.norm(pts[:, None, :] - obs[None, :, :2], axis=2)
    assert np.all(d >= obs[:, 2] + 0.3)
    # Uniform: each half of the zone gets about half the points.
    assert abs(np.mean(pts[:, 0] < 5.0) - 0.5) < 0.05


def test_sample_zone_is_seeded():
    a = sample_zone((4, 4), 50, np.random.default_rng(7))
    b = sample_zone((4, 4), 50, np.random.default_rng(7))
    c = sample_zone((4, 4), 50, np.random.default_rng(8))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_kmeans_recovers_separated_blobs():
    rng = np.random.default_rng(1)
    centres = np.array([[2.0, 2.0], [8.0, 2.0], [5.0, 9.0]])
    pts = np.vstack([c + 0.3 * rng.standard_normal((200, 2)) for c in centres])
    cent, labels = kmeans(pts, 3, np.random.default_rng(2))
    match = np.linalg.norm(cent[:, None, :] - centres[None, :, :], axis=2).argmin(axis=1)
    assert sorted(match.tolist()) == [0, 1, 2]
    assert np.all(np.linalg.norm(cent - centres[match], axis=1) < 0.1)
    # Every blob's members share one label (and labels agree with the nearest centroid, Eq. 1).
    for b in range(3):
        assert len(set(labels[b * 200 : (b + 1) * 200].tolist())) == 1
    nearest = np.linalg.norm(pts[:, None, :] - cent[None, :, :], axis=2).argmin(axis=1)
    assert np.array_equal(nearest, labels)


def test_kmeans_converged_centroids_are_member_means():
    pts = sample_zone((10, 10), 3000, np.random.default_rng(3))
    cent, labels = kmeans(pts, 25, np.random.default_rng(4), max_iter=500)
    for i in range(25):  # Eq. 2 holds at the fixed point, and no cluster is empty
        assert np.any(labels == i)
        assert np.allclose(cent[i], pts[labels == i].mean(axis=0))


def test_kmeans_seed_deterministic():
    pts = sample_zone((10, 10), 2000, np.random.default_rng(5))
    a = kmeans(pts, 40, np.random.default_rng(9))
    b = kmeans(pts, 40, np.random.default_rng(9))
    c = kmeans(pts, 40, np.random.default_rng(10))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_kmeans_large_uses_every_cluster():
    pts = sample_zone((100, 100), 20000, np.random.default_rng(6))
    cent, labels = kmeans(pts, 4000, np.random.default_rng(6))
    assert cent.shape == (4000, 2)
    assert np.bincount(labels, minlength=4000).min() >= 1


def test_kmeans_rejects_bad_input():
    with pytest.raises(ValueError, match="k"):
        kmeans(np.zeros((3, 2)), 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="points"):
        kmeans(np.zeros((3, 3)), 1, np.random.default_rng(0))


def test_project_to_free_moves_points_to_nearest_free_spot():
    obs = np.array([[5.0, 5.0, 0.2]])
    pts = np.array([[5.1, 5.0], [3.0, 3.0], [0.1, 7.0], [5.0, 9.95]])
    out = project_to_free(pts, obs, clearance=0.5, zone_size=(10, 10), drone_radius=0.3)
    # Inside the inflated disc (radius 0.7): pushed radially to its boundary.
    assert np.allclose(out[0], [5.7, 5.0], atol=1e-6)
    assert np.array_equal(out[1], pts[1])  # free: unchanged
    assert np.allclose(out[2], [0.5, 7.0])  # too near the left wall: clamped to the 0.5 gap
    assert np.allclose(out[3], [5.0, 9.5])


def test_project_to_free_corner_between_two_discs():
    # Two overlapping inflated discs; a point in their overlap goes to the nearest free corner,
    # which is an intersection point of the two circles.
    obs = np.array([[4.0, 5.0, 0.5], [6.0, 5.0, 0.5]])
    out = project_to_free(np.array([[5.0, 5.2]]), obs, 0.7, (10, 10), 0.0)[0]
    r = 1.2
    assert np.allclose(out, [5.0, 5.0 + np.sqrt(r**2 - 1.0)], atol=1e-6)
    assert np.all(np.linalg.norm(obs[:, :2] - out, axis=1) >= r)


def test_project_to_free_is_nearest_against_dense_grid():
    rng = np.random.default_rng(11)
    obs = np.column_stack([rng.uniform(0, 6, 25), rng.uniform(0, 6, 25), rng.uniform(0.1, 0.5, 25)])
    gap = 0.3
    g = np.linspace(0, 6, 601)
    grid = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    dist = np.linalg.norm(grid[:, None] - obs[None, :, :2], axis=2)
    grid = grid[np.all(dist >= obs[:, 2] + gap, axis=1)]
    grid = grid[np.all((grid >= gap) & (grid <= 6 - gap), axis=1)]
    pts = rng.uniform(0, 6, (40, 2))
    out = project_to_free(pts, obs, gap, (6, 6), 0.0)
    for p, q in zip(pts, out):
        assert np.all(np.linalg.norm(obs[:, :2] - q, axis=1) >= obs[:, 2] + gap)
        best = np.min(np.linalg.norm(grid - p, axis=1))
        assert np.hypot(*(q - p)) <= best + 1e-9  # no free grid point is nearer
        assert np.hypot(*(q - p)) >= best - 0.01 * np.sqrt(2)  # within grid resolution
