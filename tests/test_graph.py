"""The ground-floor graph module: graphs of known meshes, pieces, rings, regions by area, sampling.

Truths from outside the code: the edge and face graphs of hand-written meshes, the column structure
of a triangulated strip (one vertex ring = one column), areas summed by hand. The reference vertex
lists marked "before graph.py" were printed by the functions this module replaced
(``scores.random_connected_region``, ``evaluation.corrupt_gt``, ``models.geometry.farthest_point_sample``)
on the same inputs before the move, so they pin the behaviour the move had to keep.
"""
import numpy as np
import pytest

from mmpartial import graph as g
from mmpartial.data.corrupt import corrupt_gt
from mmpartial.models.geometry import farthest_point_sample
from mmpartial.operators import lumped_mass
from mmpartial.primitives import grid, icosphere
from mmpartial.scores import random_connected_region

SQUARE = np.array([[0, 1, 2], [0, 2, 3]])  # two triangles sharing edge 0-2
TWO_TRIANGLES = np.array([[0, 1, 2], [3, 4, 5]])  # disjoint


def _strip(columns=6):
    """grid(columns, 1): column i holds vertices 2i (y = 0) and 2i + 1 (y = 1)."""
    return grid(columns, 1)


def _columns(mask):
    return sorted(set(np.flatnonzero(mask) // 2))


def _is_connected(F, mask):
    return g.components(g.adjacency(F, mask.size), mask).max() == 0


# ----------------------------------------------------------------------------- graphs

def test_adjacency_of_a_square():
    A = g.adjacency(SQUARE, 5).toarray()  # vertex 4 unreferenced
    expected = np.zeros((5, 5))
    for i, j in [(0, 1), (1, 2), (0, 2), (2, 3), (0, 3)]:
        expected[i, j] = expected[j, i] = 1
    np.testing.assert_array_equal(A, expected)


def test_adjacency_ignores_repeated_faces_and_orientation_and_self_loops():
    F = np.array([[0, 1, 2], [0, 2, 1], [0, 1, 2], [2, 2, 3]])
    A = g.adjacency(F, 4).toarray()
    assert set(np.unique(A)) == {0.0, 1.0}
    assert not A.diagonal().any()
    np.testing.assert_array_equal(A, A.T)
    assert A.sum() == 2 * 4  # edges 01, 12, 02, 23


def test_face_adjacency_is_the_dual_graph():
    np.testing.assert_array_equal(g.face_adjacency(SQUARE).toarray(), [[0, 1], [1, 0]])
    bowtie = np.array([[0, 1, 2], [0, 3, 4]])  # faces share vertex 0 only
    np.testing.assert_array_equal(g.face_adjacency(bowtie).toarray(), np.zeros((2, 2)))
    V, F = icosphere(1)
    A = g.face_adjacency(F)
    np.testing.assert_array_equal(np.asarray(A.sum(axis=1)).ravel(), 3)  # closed: 3 neighbours per face


def test_edge_graph_holds_edge_lengths():
    V = np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0], [0, 4, 0.0]])
    G = g.edge_graph(V, SQUARE)
    assert G[0, 2] == G[2, 0] == pytest.approx(5.0)
    assert G[0, 1] == pytest.approx(3.0) and G[2, 3] == pytest.approx(3.0) and G[0, 3] == pytest.approx(4.0)
    assert G[1, 3] == 0  # no edge


def test_half_edge_graph_equals_ball_graph_unless_orientations_disagree():
    V, F = grid(4, 3)
    n = len(V)
    for VV in (V, None):
        np.testing.assert_array_equal(g.half_edge_graph(F, n, VV).toarray(), g.ball_graph(F, n, VV).toarray())
    flipped = F.copy()
    flipped[0] = flipped[0, [0, 2, 1]]
    H = g.half_edge_graph(flipped, n).toarray()
    B = g.ball_graph(flipped, n).toarray()
    assert H.max() == 2 and B.max() == 1  # an edge run along twice in one direction counts twice
    np.testing.assert_array_equal(H > 0, B > 0)


# ----------------------------------------------------------------------------- pieces

def test_components_of_two_disjoint_triangles():
    A = g.adjacency(TWO_TRIANGLES, 7)  # vertex 6 isolated
    np.testing.assert_array_equal(g.components(A), [0, 0, 0, 1, 1, 1, 2])
    keep = np.array([1, 0, 1, 1, 1, 0, 0], bool)
    np.testing.assert_array_equal(g.components(A, keep), [0, -1, 0, 1, 1, -1, -1])
    np.testing.assert_array_equal(g.components(A, np.zeros(7, bool)), -1)


def test_components_of_a_restricted_strip():
    V, F = _strip(6)
    keep = np.isin(np.arange(len(V)) // 2, [0, 1, 4, 5, 6])  # columns 0-1 and 4-6: two pieces
    lab = g.components(g.adjacency(F, len(V)), keep)
    assert lab.max() == 1
    assert set(lab[:4]) == {0} and set(lab[8:]) == {1}


# ----------------------------------------------------------------------------- rings

def test_dilate_and_erode_move_one_column_per_ring_on_a_strip():
    V, F = _strip(6)
    A = g.adjacency(F, len(V))
    cols = np.arange(len(V)) // 2
    m = cols <= 1
    assert _columns(g.dilate(m, A, 1)) == [0, 1, 2]
    assert _columns(g.dilate(m, F, 3)) == [0, 1, 2, 3, 4]  # faces work as well as the adjacency
    assert _columns(g.dilate(m, A, 10)) == list(range(7))
    m = cols <= 3
    assert _columns(g.erode(m, A, 1)) == [0, 1, 2]
    assert _columns(g.erode(m, F, 2)) == [0, 1]
    np.testing.assert_array_equal(g.dilate(m, A, 0), m)
    np.testing.assert_array_equal(g.erode(m, A, 0), m)


def test_erode_never_empties_the_mask():
    V, F = _strip(6)
    m = np.arange(len(V)) // 2 <= 2
    out = g.erode(m, F, 20)
    assert out.any() and not (out & ~m).any()
    assert g.erode(np.zeros(len(V), bool), F, 1).sum() == 0


def test_touching_and_boundary_band():
    V, F = _strip(6)
    cols = np.arange(len(V)) // 2
    m = cols <= 2
    assert _columns(g.touching(m, F)) == [0, 1, 2, 3]
    # the cut runs between columns 2 and 3 (column spacing 1/6): within 0.1 only they, within 0.2 one more each side
    assert _columns(g.boundary_band(V, F, m, 0.1)) == [2, 3]
    assert _columns(g.boundary_band(V, F, m, 0.2)) == [1, 2, 3, 4]
    assert not g.boundary_band(V, F, np.ones(len(V), bool), 1.0).any()


# ----------------------------------------------------------------------------- regions by area

def test_area_cut_holds_the_fraction():
    V, F = grid(8, 6)
    mass = lumped_mass(V, F)
    score = -np.linalg.norm(V - [0.3, 0.4, 0.0], axis=1)
    for fraction in (0.05, 0.3, 0.7):
        mask = g.area_cut(score, mass, fraction)
        got = mass[mask].sum() / mass.sum()
        assert got >= fraction
        smallest_in = np.flatnonzero(mask)[np.argmin(score[mask])]
        assert (mass[mask].sum() - mass[smallest_in]) / mass.sum() < fraction  # no vertex more than needed
        assert score[mask].min() >= score[~mask].max()
    assert g.area_cut(score, mass, 0.0).sum() == 1
    assert g.area_cut(score, mass, 1.0).all()


def test_grow_by_score_is_connected_and_area_matched():
    V, F = grid(8, 6)
    mass = lumped_mass(V, F)
    score = np.cos(6 * V[:, 0]) + np.cos(6 * V[:, 1])  # two separate peaks: a threshold would give two pieces
    for fraction in (0.1, 0.25, 0.5):
        mask = g.grow_by_score(F, score, mass, fraction)
        assert _is_connected(F, mask)
        got = mass[mask].sum() / mass.sum()
        assert got >= fraction and got - mass[mask].max() / mass.sum() < fraction
        assert mask[np.argmax(score)]


def test_random_vertex_is_drawn_by_mass_inside_allowed():
    mass = np.array([0.0, 1.0, 0.0, 3.0])
    rng = np.random.default_rng(0)
    draws = [g.random_vertex(mass, rng) for _ in range(400)]
    assert set(draws) == {1, 3} and 0.65 < np.mean(np.array(draws) == 3) < 0.85
    allowed = np.array([True, True, True, False])
    assert {g.random_vertex(mass, rng, allowed) for _ in range(50)} == {1}


def test_grow_ball_equals_the_random_region_before_graph_py():
    V, F = grid(8, 6)
    mass = lumped_mass(V, F)
    area = 0.25 * mass.sum()
    # before graph.py: scores.random_connected_region(F, mass, area, seed=3, V=V) and without V
    ref_length = [0, 1, 2, 7, 8, 9, 10, 14, 15, 16, 17, 22, 23, 24, 29]
    ref_hops = [0, 1, 2, 3, 7, 8, 9, 10, 11, 14, 15, 16, 17, 22, 23, 24]
    assert np.flatnonzero(random_connected_region(F, mass, area, seed=3, V=V)).tolist() == ref_length
    assert np.flatnonzero(random_connected_region(F, mass, area, seed=3)).tolist() == ref_hops
    start = g.random_vertex(mass, np.random.default_rng(3))
    assert np.flatnonzero(g.grow_ball(F, mass, area, start, V=V)).tolist() == ref_length
    assert np.flatnonzero(g.grow_ball(F, mass, area, start)).tolist() == ref_hops


def test_grow_ball_is_a_connected_ball_inside_allowed():
    V, F = grid(8, 6)
    mass = lumped_mass(V, F)
    allowed = V[:, 0] > 0.45
    start = int(np.flatnonzero(allowed)[10])
    area = 0.2 * mass.sum()
    ball = g.grow_ball(F, mass, area, start, V=V, allowed=allowed)
    assert ball[start] and not (ball & ~allowed).any() and _is_connected(F, ball)
    assert mass[ball].sum() >= area
    d = np.linalg.norm(V - V[start], axis=1)
    assert d[ball].max() < d[allowed & ~ball].max()  # nearer vertices first
    whole = g.grow_ball(F, mass, 10 * mass.sum(), start, V=V, allowed=allowed)
    np.testing.assert_array_equal(whole, allowed)  # the piece is exhausted


def test_corruptions_equal_the_evaluation_before_graph_py():
    V, F = grid(8, 6)
    mass = lumped_mass(V, F)
    gt = V[:, 0] < 0.5
    # before graph.py: evaluation.corrupt_gt(gt, V, F, mass, "blob", fraction=0.2, seed=4) and "erode", rings=2
    ref_blob = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 20, 21, 22, 23, 24, 37, 43, 44, 45, 51]
    assert np.flatnonzero(corrupt_gt(gt, V, F, mass, "blob", fraction=0.2, seed=4)).tolist() == ref_blob
    assert np.flatnonzero(corrupt_gt(gt, V, F, mass, "erode", rings=2)).tolist() == list(range(14))
    np.testing.assert_array_equal(corrupt_gt(gt, V, F, mass, "dilate", rings=1), g.dilate(gt, F, 1))


# ----------------------------------------------------------------------------- sampling

def test_farthest_points_on_a_line():
    x = np.array([0.0, 1.0, 2.0, 3.0, 10.0])
    picks = g.farthest_points(lambda i: np.abs(x - x[i]), 4, first=1)
    assert picks.tolist() == [1, 4, 3, 0]  # 0 and 2 tie at distance 1: the first index
    assert picks.dtype == np.int64


def test_farthest_point_sample_before_graph_py():
    V, _ = grid(8, 6)
    # before graph.py: models.geometry.farthest_point_sample(V, 6, seed=2)
    assert farthest_point_sample(V, 6, seed=2).tolist() == [52, 0, 6, 17, 35, 41]
    assert farthest_point_sample(V, 1000).size == len(V)


def test_expected_iou_cut():
    from mmpartial.graph import expected_iou_cut

    rng = np.random.default_rng(0)
    m = rng.uniform(0.5, 2.0, 40)
    p = (rng.uniform(size=40) > 0.6).astype(float)
    assert np.array_equal(expected_iou_cut(p, m), p == 1)  # certain probabilities: exactly the sure set
    assert expected_iou_cut(np.full(40, 0.3), m).all()  # uniform doubt: the whole shape
    p = rng.uniform(size=40)
    got = expected_iou_cut(p, m)
    order = np.argsort(-p)

    def ratio(j):
        sel = np.zeros(40, bool)
        sel[order[:j]] = True
        return (m * p)[sel].sum() / (m[sel].sum() + (m * p)[~sel].sum())

    best = max(range(1, 41), key=ratio)
    assert got.sum() == best and ratio(got.sum()) >= max(ratio(j) for j in range(1, 41)) - 1e-12
    assert not expected_iou_cut(np.zeros(40), m).any()
