"""Scores: hand-computed values, invariances, soft masks, errors, curves, trivial baselines."""
import numpy as np
import pytest

from mmpartial.operators import lumped_mass
from mmpartial.primitives import grid, icosphere
from mmpartial.scores import (as_mask, best_of_sym, cumulative_iou, iou, plot_cumulative_iou, precision,
                              random_connected_region, recall, trivial_baselines, vertex_iou)

# unit square, two triangles: lumped masses 1/3, 1/6, 1/3, 1/6 (a third of each incident 0.5)
SQ_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
SQ_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_hand_computed_iou_on_square():
    mass = lumped_mass(SQ_V, SQ_F)
    np.testing.assert_allclose(mass, [1 / 3, 1 / 6, 1 / 3, 1 / 6])
    pred = np.array([1, 1, 0, 0], bool)
    gt = np.array([0, 1, 1, 0], bool)
    # intersection {1}: 1/6; union {0,1,2}: 5/6
    assert iou(pred, gt, mass) == pytest.approx(0.2)
    assert precision(pred, gt, mass) == pytest.approx((1 / 6) / (1 / 2))
    assert recall(pred, gt, mass) == pytest.approx((1 / 6) / (1 / 2))
    # counting vertices gives 1/3: the area weighting matters here
    assert vertex_iou(pred, gt) == pytest.approx(1 / 3)


def test_identity_complement_and_permutation():
    V, F = icosphere(2)
    mass = lumped_mass(V, F)
    rng = np.random.default_rng(0)
    gt = V[:, 0] > 0.2
    assert iou(gt, gt, mass) == 1.0
    assert iou(~gt, gt, mass) == 0.0
    assert vertex_iou(gt, gt) == 1.0 and vertex_iou(~gt, gt) == 0.0
    pred = V[:, 0] + 0.3 * rng.normal(size=len(V)) > 0.0
    perm = rng.permutation(len(V))
    inv = np.argsort(perm)
    Vp, Fp = V[perm], inv[F]  # the same mesh with vertices renumbered
    mass_p = lumped_mass(Vp, Fp)
    np.testing.assert_allclose(mass_p, mass[perm])
    assert iou(pred[perm], gt[perm], mass_p) == pytest.approx(iou(pred, gt, mass), abs=1e-12)
    assert precision(pred[perm], gt[perm], mass_p) == pytest.approx(precision(pred, gt, mass), abs=1e-12)


def test_area_weighting_differs_from_vertex_counting_on_uneven_mesh():
    # refine one half of a grid: vertices there are small, so counting them over-weighs them
    V, F = grid(20, 20)
    x = V[:, 0]
    V = V.copy()
    V[:, 0] = np.where(x < 0.5, 0.25 * x / 0.5, 0.25 + 0.75 * (x - 0.5) / 0.5)  # left half squeezed
    mass = lumped_mass(V, F)
    gt = V[:, 0] < 0.25 + 1e-9
    pred = np.ones(len(V), bool)
    assert vertex_iou(pred, gt) == pytest.approx(gt.mean())
    assert iou(pred, gt, mass) == pytest.approx(mass[gt].sum() / mass.sum())
    assert iou(pred, gt, mass) < vertex_iou(pred, gt) - 0.2


def test_soft_masks_threshold_at_half():
    mass = lumped_mass(SQ_V, SQ_F)
    gt = np.array([0, 1, 1, 0], bool)
    soft = np.array([0.2, 0.5, 0.99, 0.49999])
    assert np.array_equal(as_mask(soft), [False, True, True, False])
    assert iou(soft, gt, mass) == 1.0
    assert iou(np.array([0, 1, 1, 0]), gt, mass) == 1.0  # integer 0/1 works too
    torch = pytest.importorskip("torch")
    assert iou(torch.tensor(soft), gt, mass) == 1.0


def test_wrong_length_and_bad_input_raise_clear_errors():
    mass = lumped_mass(SQ_V, SQ_F)
    gt = np.array([0, 1, 1, 0], bool)
    with pytest.raises(ValueError, match="pred has 3 entries, the full shape has 4 vertices"):
        iou(np.ones(3, bool), gt, mass)
    with pytest.raises(ValueError, match="mass has shape"):
        iou(gt, gt, np.ones(5))
    with pytest.raises(ValueError, match="NaN"):
        iou(np.array([0.1, np.nan, 1, 0]), gt, mass)
    with pytest.raises(ValueError, match="one-dimensional"):
        vertex_iou(np.ones((4, 1)), gt)


def test_empty_conventions():
    mass = np.ones(4)
    e = np.zeros(4, bool)
    assert iou(e, e, mass) == 1.0
    assert precision(e, np.ones(4, bool), mass) == 0.0
    assert recall(np.ones(4, bool), e, mass) == 1.0


def test_best_of_sym_is_labelled():
    mass = np.ones(4)
    gt = np.array([1, 1, 0, 0], bool)
    sym = np.array([0, 0, 1, 1], bool)
    r = best_of_sym(sym, gt, sym, mass)
    assert r == {"iou": 0.0, "iou_sym": 1.0, "iou_best_of_sym": 1.0, "best": "sym"}
    r = best_of_sym(gt, gt, None, mass)
    assert r["iou_sym"] is None and r["best"] == "gt" and r["iou_best_of_sym"] == 1.0


def test_cumulative_curve_and_plot(tmp_path):
    t, frac = cumulative_iou([0.1, 0.5, 0.5, 0.9], thresholds=[0.0, 0.5, 0.6, 1.0])
    np.testing.assert_allclose(frac, [1.0, 0.75, 0.25, 0.0])
    t, frac = cumulative_iou(np.linspace(0, 1, 11))
    assert t.shape == (101,) and frac[0] == 1.0 and np.all(np.diff(frac) <= 0)
    with pytest.raises(ValueError):
        cumulative_iou([])
    path = tmp_path / "curve.png"
    plot_cumulative_iou(path, {"a": [0.2, 0.8], "b": [0.5, 0.6]}, title="test")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_trivial_baselines():
    V, F = icosphere(3)
    mass = lumped_mass(V, F)
    gt = V[:, 2] > 0.3
    b = trivial_baselines(gt, mass=mass, F=F, V=V, seed=3, n_draws=5)
    assert b["all_ones_iou"] == pytest.approx(mass[gt].sum() / mass.sum())
    assert len(b["random_region_ious"]) == 5 and 0.0 <= b["random_region_iou"] <= 1.0
    assert b == trivial_baselines(gt, mass=mass, F=F, V=V, seed=3, n_draws=5)  # deterministic
    r = random_connected_region(F, mass, mass[gt].sum(), seed=1, V=V)
    area = mass[r].sum()
    assert mass[gt].sum() <= area <= mass[gt].sum() + mass.max() * 1.0001
    # connected: one component in the induced subgraph
    from mmpartial.mesh import n_components
    sub = F[r[F].all(axis=1)]
    assert n_components(len(V), sub) == 1
    with pytest.raises(ValueError, match="needs mass and F"):
        trivial_baselines(gt)
