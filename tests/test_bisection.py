"""The recursive coordinate bisection (gsph/bisection.py): equal counts,
parts near cubes, every position owned by the part of the tree it falls in,
and the halo test across periodic sides."""
import numpy as np
import pytest

from gsph.bisection import bisect, boxes, near_box, owners


def lattice(nx, ny, nz=None):
    axes = [np.arange(nx), np.arange(ny)] + ([] if nz is None else [np.arange(nz)])
    return np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1) + 0.5


@pytest.mark.parametrize("parts", [1, 2, 3, 5, 7, 8, 64])
def test_parts_hold_equal_counts(parts):
    x = np.random.default_rng(1).random((3001, 3)) * [3.0, 1.0, 0.5]
    part = owners(bisect(x, parts), x)
    counts = np.bincount(part, minlength=parts)
    assert len(counts) == parts and counts.max() - counts.min() <= parts.bit_length()
    assert counts.sum() == len(x)


def test_the_first_cut_is_across_the_longest_extent():
    x = lattice(10, 40)                       # a column four times as tall as wide
    tree = bisect(x, 2)
    assert tree[0][0] == 1 and tree[0][1] == pytest.approx(20.0)
    x = lattice(40, 10)
    assert bisect(x, 2)[0][0] == 0


def test_parts_of_a_cube_are_cubes():
    """A 16^3 lattice into 8 parts: eight 8^3 cubes."""
    x = lattice(16, 16, 16)
    part = owners(bisect(x, 8), x)
    lo, hi = boxes(x, part, 8)
    np.testing.assert_array_equal(hi - lo, np.full((8, 3), 7.0))


def test_the_tree_is_deterministic_and_owners_follow_it():
    x = np.random.default_rng(2).random((500, 2))
    t1, t2 = bisect(x, 6), bisect(x.copy(), 6)
    assert t1 == t2
    part = owners(t1, x)
    lo, hi = boxes(x, part, 6)
    for q in range(6):                         # the boxes of the parts do not overlap
        for r in range(q + 1, 6):
            assert np.any((hi[q] < lo[r]) | (hi[r] < lo[q])), (q, r)


def test_an_empty_set_gives_empty_parts():
    x = np.zeros((0, 2))
    assert len(owners(bisect(x, 4), x)) == 0
    y = np.random.default_rng(3).random((5, 2))
    assert set(owners(bisect(x, 4), y)) <= set(range(4))


def test_near_box_measures_along_every_axis_and_across_periodic_sides():
    x = np.array([[0.5, 0.5], [1.25, 0.5], [1.35, 0.5], [0.5, 1.2], [1.2, 1.2],
                  [0.05, 0.5], [0.5, 0.95]])
    lo, hi = [0.2, 0.2], [1.0, 1.0]
    got = near_box(x, lo, hi, 0.3)
    np.testing.assert_array_equal(got, [1, 1, 0, 1, 1, 1, 1])
    # periodic along x with length 1.3: 1.35 is 0.05 past the box's low side
    got = near_box(x[[2]], lo, hi, 0.3, periods=[1.3, 0.0])
    assert got[0]
    # an empty box is near nothing
    assert not near_box(x, [np.inf, np.inf], [-np.inf, -np.inf], 10.0).any()
