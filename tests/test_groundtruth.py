"""Ground-truth regions: closest points against trimesh, exact synthetic truth, sampling holes,
boundary placement, decimation, and the area check on all 120 SHREC'16 cuts."""
import numpy as np
import pytest
import trimesh

from mmpartial.data import groundtruth as G
from mmpartial.data.decimated import decimated_sample
from mmpartial.graph import adjacency, components
from mmpartial.data.synthetic import make_benchmark_barycentric
from mmpartial.mesh import Mesh
from mmpartial.operators import lumped_mass
from mmpartial.primitives import icosphere
from mmpartial.scores import iou


def test_closest_points_on_triangles_match_trimesh():
    rng = np.random.default_rng(0)
    k = 400
    T = rng.normal(size=(k, 3, 3))
    T[:20, 2] = T[:20, 0] + 2.0 * (T[:20, 1] - T[:20, 0])  # collinear (degenerate) triangles
    P = rng.normal(size=(k, 3)) * 1.5
    Q, W = G.closest_points_on_triangles(P, T[:, 0], T[:, 1], T[:, 2])
    np.testing.assert_allclose(W.sum(axis=1), 1.0)
    assert (W >= -1e-12).all()
    np.testing.assert_allclose(np.einsum("kj,kjd->kd", W, T), Q, atol=1e-12)
    for i in range(20, 120):  # against trimesh, one triangle at a time
        tm = trimesh.Trimesh(T[i], [[0, 1, 2]], process=False)
        q, d, _ = trimesh.proximity.closest_point(tm, P[i:i + 1])
        assert np.linalg.norm(P[i] - Q[i]) == pytest.approx(d[0], abs=1e-9)
    # degenerate ones: no closer point on the segment hull than ours
    for i in range(20):
        seg = T[i, 0] + np.linspace(-0.0, 2.0, 2001)[:, None] * (T[i, 1] - T[i, 0]) / 2.0 * 1.0
        seg = np.concatenate([seg, T[i, 0] + np.linspace(0, 1, 1001)[:, None] * (T[i, 2] - T[i, 0])])
        assert np.linalg.norm(P[i] - Q[i]) <= np.linalg.norm(seg - P[i], axis=1).min() + 1e-9


def test_closest_points_on_mesh_match_trimesh():
    V, F = icosphere(3)
    rng = np.random.default_rng(1)
    X = rng.normal(size=(300, 3))
    X = X / np.linalg.norm(X, axis=1, keepdims=True) * rng.uniform(0.9, 1.1, size=(300, 1))
    sp = G.closest_points_on_mesh(X, V, F)
    _, d, _ = trimesh.proximity.closest_point(trimesh.Trimesh(V, F, process=False), X)
    np.testing.assert_allclose(sp.distance, d, atol=1e-9)


def _cap_partial(full_sub, partial_sub, z0):
    """Full sphere and a cap z > z0 of another sphere mesh, mapped by closest points."""
    Vf, Ff = icosphere(full_sub)
    Vp, Fp = icosphere(partial_sub)
    Vp = Vp @ np.array([[0.8, -0.6, 0], [0.6, 0.8, 0], [0, 0, 1.0]])  # unrelated sampling
    keep = Vp[:, 2] > z0
    Fp = Fp[keep[Fp].all(axis=1)]
    used = np.unique(Fp)
    new = -np.ones(len(Vp), int)
    new[used] = np.arange(used.size)
    partial = Mesh.from_arrays(Vp[used], new[Fp], quiet=True)
    full = Mesh.from_arrays(Vf, Ff, quiet=True)
    sp = G.closest_points_on_mesh(partial.V, full.V, full.F)
    return full, partial, sp


@pytest.mark.parametrize("full_sub,partial_sub", [(4, 2), (2, 4), (3, 3)])
def test_no_sampling_holes_and_boundary_where_partial_boundary_maps(full_sub, partial_sub):
    """A coarse partial leaves most full triangles without ground-truth points: no holes anyway."""
    full, partial, sp = _cap_partial(full_sub, partial_sub, z0=0.2)
    mask, info = G.region_from_barycentric(full, partial.F, sp.face, sp.weights, return_info=True,
                                           max_hole_frac=0, min_island_frac=0,
                                           max_pocket_vertices=0)  # no clean-up
    hits = np.zeros(full.n_vertices, bool)
    hits[full.F[sp.face].ravel()] = True
    A = adjacency(full.F, full.n_vertices)
    assert components(A, mask).max() == 0, "region is one piece"
    assert components(A, ~mask).max() == 0, "complement is one piece (no holes)"
    # every full vertex well inside the mapped cap is in the mask, hit by a gt point or not
    zb = partial.V[G.image_boundary(partial.F, partial.n_vertices)[1], 2].max()
    inner = full.V[:, 2] > zb + 0.05
    assert mask[inner].all() and (~hits[inner]).any() == (full_sub > partial_sub)
    # and nothing well outside
    assert not mask[full.V[:, 2] < 0.2 - 0.1].any()
    ag = G.boundary_agreement(full, mask, sp.point, partial.F)
    assert ag["forward_p95"] < 1.0 and ag["backward_p95"] < 1.0
    # independent truth: full vertices whose ray from the sphere's centre hits the image
    image = trimesh.Trimesh(sp.point, partial.F, process=False)
    d = full.V / np.linalg.norm(full.V, axis=1, keepdims=True)
    radial = image.ray.intersects_any(ray_origins=np.zeros_like(d), ray_directions=d)
    assert iou(mask, radial, lumped_mass(full.V, full.F)) > 0.9  # a 162-vertex sphere: few big cells
    from scipy.spatial import cKDTree
    be = G.image_boundary(partial.F, partial.n_vertices)[0]
    bpts = G._sample_segments(sp.point[be[:, 0]], sp.point[be[:, 1]], 0.05 * ag["h"])
    dist, _ = cKDTree(bpts).query(full.V[mask != radial])
    assert (dist < ag["h"]).all()  # they differ only within an edge of the mapped boundary


def test_vertex_map_region_on_sphere_cap():
    full, partial, sp = _cap_partial(4, 3, z0=0.0)
    mf = lumped_mass(full.V, full.F)
    exact = G.region_from_barycentric(full, partial.F, sp.face, sp.weights)
    corr = G.corr_from_barycentric(full.F, sp.face, sp.weights)
    m_all = G.region_from_vertex_map(full, partial.F, corr)
    assert iou(m_all, exact, mf) > 0.9
    # unmatched partial vertices (-1) drop their triangles from the image
    lowest = np.argsort(partial.V[:, 2])[:20]  # at the cut: the region shrinks there only
    corr[lowest] = -1
    m = G.region_from_vertex_map(full, partial.F, corr)
    assert m.sum() < m_all.sum() and not (m & ~m_all).any()


@pytest.fixture(scope="module")
def synthetic_baryc():
    return make_benchmark_barycentric(seed=0)


@pytest.fixture(scope="module")
def synthetic(synthetic_baryc):
    return [s for s, _, _ in synthetic_baryc]


def test_region_from_barycentric_agrees_with_exact_synthetic_truth(synthetic_baryc):
    """The synthetic region is exact (the cut plane, decided on the full vertices); the
    construction used for SHREC'16 must recover it from the partial's barycentric map alone."""
    for s, tri, w in synthetic_baryc:
        mf = lumped_mass(s.full.V, s.full.F)
        mask = G.region_from_barycentric(s.full, s.partial.F, tri, w)
        assert iou(mask, s.gt_full, mf) > 0.93, s.name
        # the vertex-map route (pair format) loses up to half an edge at the boundary
        assert iou(G.region_from_vertex_map(s.full, s.partial.F, s.corr), s.gt_full, mf) > 0.88, s.name


def test_cleanup_fills_sampling_holes_keeps_cut_holes_drops_islands():
    V, F = icosphere(4)
    A = adjacency(F, len(V))
    cap = V[:, 2] > 0.0
    bpts = np.c_[np.cos(np.linspace(0, 6.28, 200)), np.sin(np.linspace(0, 6.28, 200)), np.zeros(200)]
    m, holes, pockets, islands = G.clean_region(V, F, cap, bpts)
    assert np.array_equal(m, cap) and holes == pockets == islands == 0
    # a single vertex missing inside: a sampling hole, filled
    top = int(np.argmax(V[:, 2]))
    m, holes, _, _ = G.clean_region(V, F, cap & (np.arange(len(V)) != top), bpts)
    assert m[top] and holes == 1
    # a 20-vertex disk missing, away from any mapped boundary: filled (below 1 % of the area)
    disk = np.argsort(np.linalg.norm(V - V[top], axis=1))[:20]
    punched = cap.copy()
    punched[disk] = False
    m, holes, _, _ = G.clean_region(V, F, punched, bpts)
    assert m[disk].all() and holes == 1
    # the same disk with a partial boundary loop around it is a real hole: kept
    m, holes, pockets, _ = G.clean_region(V, F, punched, np.concatenate([bpts, V[disk]]))
    assert not m[disk].any() and holes == pockets == 0
    # an island of one vertex far away: dropped
    bottom = int(np.argmin(V[:, 2]))
    island = cap.copy()
    island[bottom] = True
    m, _, _, islands = G.clean_region(V, F, island, bpts)
    assert not m[bottom] and islands == 1
    assert components(A, m).max() == 0


def test_decimated_variants_preserve_area_fraction(synthetic):
    s = synthetic[0]
    mf = lumped_mass(s.full.V, s.full.F)
    frac = mf[s.gt_full].sum() / mf.sum()
    for fraction, tol in ((0.5, 0.02), (0.25, 0.03), (0.1, 0.06)):
        d = decimated_sample(s, fraction)
        assert d.full.n_vertices == pytest.approx(fraction * s.full.n_vertices, rel=0.05)
        assert d.partial.n_vertices == pytest.approx(fraction * s.partial.n_vertices, rel=0.1)
        md = lumped_mass(d.full.V, d.full.F)
        assert md[d.gt_full].sum() / md.sum() == pytest.approx(frac, abs=tol), fraction
        assert d.gt_partial.mean() > 0.95 and (d.corr[d.gt_partial] >= 0).all()
        # transferred correspondence lands in the region or its one-ring (corr is a nearest
        # vertex, so partial boundary vertices often map just outside)
        A = adjacency(d.full.F, d.full.n_vertices)
        ring = d.gt_full | ((A @ d.gt_full.astype(np.int8)) > 0)
        assert ring[d.corr[d.gt_partial]].mean() > 0.97
        assert d.name.endswith(f"_dec{int(round(100 * fraction))}")


# ------------------------------------------------------------------ real data
# default suite: fold 0 (40 cuts, 5 of every class); slow: all 120 cuts with the symmetric truth
@pytest.fixture(scope="module")
def shrec_gt(shrec_root):
    from mmpartial.data.folds import fold_of
    from mmpartial.data.inspect import inspect_shrec16
    from mmpartial.data.shrec16 import list_cuts

    return inspect_shrec16(shrec_root, names=[n for n in list_cuts(shrec_root) if fold_of(n) == 0], sym=False)


def check_area(shapes, key="area_ratio"):
    ratio = np.array([s[key] for s in shapes])
    image = np.array([s["image_area_ratio"] for s in shapes])
    # near-isometric shapes: region area ~ partial area (numbers in docs/data.md)
    assert 0.98 < np.median(ratio) < 1.05
    assert ratio.min() > 0.88 and ratio.max() < 1.2
    if key == "area_ratio":
        # the region follows the map's image; vertex masses at the boundary make it a bit larger
        assert (ratio / image).min() > 0.99 and np.median(ratio / image) < 1.05 and (ratio / image).max() < 1.15


def check_holes(shrec_root, res):
    from mmpartial.data.shrec16 import read_full

    sm = res["summary"]
    # sampling holes are rare; pockets (single vertices enclosed where the cut zig-zags) are few
    assert sm["holes_filled_total"] <= 0.2 * len(res["shapes"])
    assert sm["pockets_filled_total"] <= 2 * len(res["shapes"]) and sm["islands_removed_total"] <= len(res["shapes"]) / 2
    fulls, tiny_holes, pieces = {}, 0, []
    for s in res["shapes"]:
        if s["cls"] not in fulls:
            full = read_full(shrec_root, s["cls"])
            fulls[s["cls"]] = (adjacency(full.F, full.n_vertices), lumped_mass(full.V, full.F))
        A, mf = fulls[s["cls"]]
        mask = res["masks"][s["name"]]
        lab = components(A, ~mask)
        area = np.bincount(lab[~mask], weights=mf[~mask])
        tiny_holes += int((area < 1e-3 * mf.sum()).sum())  # a sampling hole would be this small
        pieces.append(components(A, mask).max() + 1)
    assert tiny_holes <= 0.05 * len(res["shapes"])
    assert np.mean(np.array(pieces) == 1) > 0.9  # a plane cut of a connected shape: mostly one piece


def check_boundary(shapes):
    fwd = np.array([s["boundary_forward_p95"] for s in shapes])
    back = np.array([s["boundary_backward_p95"] for s in shapes])
    # in units of the full shape's median edge length
    assert np.median(fwd) < 1.5 and np.percentile(fwd, 90) < 2.5
    assert np.median(back) < 1.5 and np.percentile(back, 90) < 2.5


def test_area_check_on_real_cuts(shrec_gt):
    assert len(shrec_gt["shapes"]) == 40
    check_area(shrec_gt["shapes"])


def test_no_sampling_holes_on_real_cuts(shrec_root, shrec_gt):
    check_holes(shrec_root, shrec_gt)


def test_mask_boundary_where_partial_boundary_maps(shrec_gt):
    check_boundary(shrec_gt["shapes"])


def test_region_equals_loader_region(shrec_root, shrec_gt):
    from mmpartial.data.shrec16 import load_sample

    s = load_sample(shrec_root, "cuts_victoria_shape_7")
    np.testing.assert_array_equal(s.gt_full, shrec_gt["masks"]["cuts_victoria_shape_7"])


@pytest.mark.slow
def test_all_120_cuts_area_holes_boundary_and_symmetric(shrec_root):
    from mmpartial.data.inspect import inspect_shrec16

    res = inspect_shrec16(shrec_root, sym=True)
    assert len(res["shapes"]) == 120
    check_area(res["shapes"])
    check_area(res["shapes"], key="sym_area_ratio")
    check_holes(shrec_root, res)
    check_boundary(res["shapes"])


def test_decimated_shrec_sample_preserves_area_fraction(shrec_root):
    from mmpartial.data.shrec16 import load_sample

    s = load_sample(shrec_root, "cuts_wolf_shape_3")
    mf = lumped_mass(s.full.V, s.full.F)
    frac = mf[s.gt_full].sum() / mf.sum()
    for fraction in (0.5, 0.25, 0.1):
        d = decimated_sample(s, fraction)
        md = lumped_mass(d.full.V, d.full.F)
        assert md[d.gt_full].sum() / md.sum() == pytest.approx(frac, abs=0.03), fraction
        sym_frac = md[d.gt_full_sym].sum() / md.sum()
        assert sym_frac == pytest.approx(mf[s.gt_full_sym].sum() / mf.sum(), abs=0.03)


def test_exact_on_cuts_that_are_vertex_subsets(shrec_root):
    """Some wolf cuts are not re-meshed: every partial vertex *is* a full vertex (weight 1). There the
    true region is known exactly, the set of matched full vertices, and must be reproduced."""
    from mmpartial.data.shrec16 import list_cuts, read_file_faces, read_full, read_partial_gt

    full = read_full(shrec_root, "wolf")
    file_F = read_file_faces(shrec_root / "null" / "wolf.off")
    exact_cuts = 0
    for name in [n for n in list_cuts(shrec_root) if n.startswith("cuts_wolf_")]:
        partial, gt, _ = read_partial_gt(shrec_root, name, file_F)
        if (gt.weights.max(axis=1) > 1 - 1e-6).mean() < 0.99:
            continue
        exact_cuts += 1
        mask = G.region_from_barycentric(full, partial.F, gt.tri, gt.weights, file_F=file_F)
        matched = np.zeros(full.n_vertices, bool)
        matched[G.corr_from_barycentric(file_F, gt.tri, gt.weights)] = True
        np.testing.assert_array_equal(mask, matched, err_msg=name)
    assert exact_cuts >= 5


def test_region_is_insensitive_to_its_parameters(shrec_root):
    """Halving or doubling the tolerances changes the region by a few boundary vertices only."""
    from mmpartial.data.shrec16 import read_file_faces, read_full, read_partial_gt

    for name, cls in [("cuts_michael_shape_2", "michael"), ("cuts_horse_shape_12", "horse"),
                      ("cuts_dog_shape_7", "dog")]:
        full = read_full(shrec_root, cls)
        file_F = read_file_faces(shrec_root / "null" / f"{cls}.off")
        partial, gt, _ = read_partial_gt(shrec_root, name, file_F)
        X = G.points_from_barycentric(full.V, file_F, gt.tri, gt.weights)
        mf = lumped_mass(full.V, full.F)
        base = G.region_from_image(full, X, partial.F)
        for kw in ({"tau": 0.3}, {"tau": 0.8}, {"tol_t": 0.05}, {"tol_t": 0.2}):
            assert iou(G.region_from_image(full, X, partial.F, **kw), base, mf) > 0.97, (name, kw)
