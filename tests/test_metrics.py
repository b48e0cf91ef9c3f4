import numpy as np
import pytest

from sb3_skewfit.metrics import discrete_entropy, final_distance, grid_entropy, histogram_2d


def cell_centres(low, high, bins):
    c = low + (np.arange(bins) + 0.5) * (high - low) / bins
    gx, gy = np.meshgrid(c, c, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def test_histogram_2d_counts_and_indexing():
    pts = np.array([[-9.5, -9.5], [9.5, -9.5], [9.5, -9.5], [0.5, 9.9]])
    counts = histogram_2d(pts, -10, 10, 20)
    assert counts.shape == (20, 20)
    assert counts.sum() == 4
    # Indexed [x_bin, y_bin], like numpy.histogram2d.
    assert counts[0, 0] == 1 and counts[19, 0] == 2 and counts[10, 19] == 1
    ref, _, _ = np.histogram2d(pts[:, 0], pts[:, 1], bins=20, range=[[-10, 10], [-10, 10]])
    np.testing.assert_array_equal(counts, ref)


def test_histogram_2d_clips_outside_points_into_edge_cells():
    pts = np.array([[-50.0, 0.1], [10.0, 10.0], [11.0, -11.0]])
    counts = histogram_2d(pts, -10, 10, 4)
    assert counts[0, 2] == 1  # x clipped to the left column
    assert counts[3, 3] == 1  # the upper boundary belongs to the last cell
    assert counts[3, 0] == 1


def test_histogram_2d_per_dimension_bounds():
    counts = histogram_2d(np.array([[0.5, 5.0]]), [0, 0], [1, 10], 2)
    assert counts[1, 1] == 1


def test_discrete_entropy_uniform_point_mass_and_counts():
    assert discrete_entropy(np.ones(7)) == pytest.approx(np.log(7))
    assert discrete_entropy(np.full((4, 5), 3.0)) == pytest.approx(np.log(20))
    assert discrete_entropy([0, 0, 5, 0]) == 0.0
    # 0 log 0 = 0: zeros do not change the entropy.
    assert discrete_entropy([1, 1, 0, 0]) == pytest.approx(np.log(2))
    # Counts are normalised first.
    assert discrete_entropy([2, 6]) == pytest.approx(discrete_entropy([0.25, 0.75]))
    assert discrete_entropy([0.25, 0.75]) == pytest.approx(-(0.25 * np.log(0.25) + 0.75 * np.log(0.75)))


@pytest.mark.parametrize("bad", [[], [-1.0, 2.0], [0.0, 0.0], [np.nan, 1.0]])
def test_discrete_entropy_bad_input(bad):
    with pytest.raises(ValueError, match="p must"):
        discrete_entropy(bad)


def test_grid_entropy_uniform_is_one_and_log_n():
    pts = cell_centres(-10, 10, 20)
    assert grid_entropy(pts, -10, 10, 20) == pytest.approx(1.0)
    assert grid_entropy(pts, -10, 10, 20, normalise=False) == pytest.approx(np.log(400))


def test_grid_entropy_point_mass_is_zero():
    pts = np.tile([[3.3, -4.4]], (100, 1))
    assert grid_entropy(pts, -10, 10, 20) == 0.0
    assert grid_entropy(pts, -10, 10, 20, normalise=False) == 0.0


def test_grid_entropy_valid_mask_restricts_support():
    bins = 4
    mask = np.zeros((bins, bins), dtype=bool)
    mask[:2, :] = True  # the left half: 8 valid cells
    centres = cell_centres(-10, 10, bins)
    left = centres[centres[:, 0] < 0]
    assert grid_entropy(left, -10, 10, bins, valid_mask=mask) == pytest.approx(1.0)
    # Points in invalid cells are dropped, so they do not change the result.
    both = np.concatenate([left, centres[centres[:, 0] > 0][:3]])
    assert grid_entropy(both, -10, 10, bins, valid_mask=mask) == pytest.approx(1.0)
    # Without the mask the same points cover only half the grid.
    assert grid_entropy(left, -10, 10, bins) == pytest.approx(np.log(8) / np.log(16))


def test_grid_entropy_bad_input():
    pts = np.zeros((3, 2))
    with pytest.raises(ValueError, match="valid_mask"):
        grid_entropy(pts, -10, 10, 4, valid_mask=np.ones((3, 3), dtype=bool))
    with pytest.raises(ValueError, match="bins"):
        grid_entropy(pts, -10, 10, 0)
    with pytest.raises(ValueError, match="points"):
        grid_entropy(np.zeros((0, 2)), -10, 10, 4)
    with pytest.raises(ValueError, match="points"):
        grid_entropy(np.zeros((3, 3)), -10, 10, 4)
    with pytest.raises(ValueError, match="low"):
        grid_entropy(pts, 10, -10, 4)


def test_final_distance_vectorised():
    assert final_distance([0, 0], [3, 4]) == pytest.approx(5.0)
    a = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, -1.0]])
    d = np.array([[3.0, 4.0], [1.0, 1.0], [-1.0, 3.0]])
    np.testing.assert_allclose(final_distance(a, d), [5.0, 0.0, 5.0])
    # Broadcasting a single goal over a batch.
    np.testing.assert_allclose(final_distance(a, [0.0, 0.0]), np.linalg.norm(a, axis=1))
    with pytest.raises(ValueError, match="achieved and desired"):
        final_distance(np.zeros((3, 2)), np.zeros((4, 2)))
