"""Operators against independent implementations (potpourri3d, robust_laplacian) and analytic truths
(Gauss-Bonnet, curvature of spheres and tori), and the scale-invariant metric's conformal argument."""
import numpy as np
import potpourri3d as pp3d
import pytest
import robust_laplacian
import scipy.sparse.linalg as sla
from scipy.spatial import Delaunay

from mmpartial import operators as ops
from mmpartial.primitives import disk, grid, icosphere, torus
from mmpartial.spectra import generalized_eigs


def obtuse_mesh(seed=0, n=400):
    """Delaunay triangulation of random points in the unit square, lifted onto a wavy surface:
    many obtuse triangles, and non-Delaunay in 3D."""
    rng = np.random.default_rng(seed)
    P = np.vstack([rng.random((n, 2)), [[0, 0], [1, 0], [0, 1], [1, 1]]])
    F = Delaunay(P).simplices.astype(np.int64)
    V = np.column_stack([P, 0.3 * np.sin(3 * P[:, 0]) * np.cos(2 * P[:, 1])])
    return V, F


def sliver_mesh():
    """A grid whose middle row of vertices is squeezed to within 1e-5 of the row below:
    needle triangles with angles ~1e-4 rad and cotangents ~1e4."""
    V, F = grid(8, 8)
    row = np.isclose(V[:, 1], 0.5)
    V = V.copy()
    V[row, 1] = 0.375 + 1e-5
    return V, F


MESHES = {
    "icosphere": lambda: icosphere(3),
    "disk": lambda: disk(12),
    "torus": lambda: torus(24, 12),
    "obtuse": obtuse_mesh,
    "sliver": sliver_mesh,
}


def _obtuse_fraction(V, F):
    return float((ops.corner_angles(V, F) > np.pi / 2).any(axis=1).mean())


@pytest.mark.parametrize("name", sorted(MESHES))
def test_stiffness_and_mass_match_potpourri3d(name):
    V, F = MESHES[name]()
    W = ops.stiffness(V, F)
    L = pp3d.cotan_laplacian(V, F)
    scale = abs(W).max()
    assert abs(W - L).max() <= 1e-10 * scale  # relative 1e-10
    assert np.allclose(ops.lumped_mass(V, F), pp3d.vertex_areas(V, F), rtol=1e-12, atol=0)


def test_test_meshes_are_what_they_claim():
    assert _obtuse_fraction(*obtuse_mesh()) > 0.2
    V, F = sliver_mesh()
    assert ops.corner_angles(V, F).min() < 1e-3


@pytest.mark.parametrize("name", sorted(MESHES))
def test_stiffness_is_symmetric_psd_with_constant_kernel(name):
    V, F = MESHES[name]()
    W = ops.stiffness(V, F)
    assert np.all(np.isfinite(W.data))
    assert abs(W - W.T).max() <= 1e-14 * abs(W).max()
    assert np.abs(W @ np.ones(V.shape[0])).max() <= 1e-10 * abs(W).max()
    # PSD: smallest eigenvalue of W relative to the largest (dense, the meshes are small)
    lam = np.linalg.eigvalsh(W.toarray())
    assert lam[0] >= -1e-10 * lam[-1]


@pytest.mark.parametrize("name", ["icosphere", "disk"])
def test_matches_robust_laplacian_on_delaunay_meshes(name):
    """On an intrinsically Delaunay mesh, robust_laplacian (mollify_factor=0) is the cotan Laplacian
    with barycentric mass."""
    V, F = MESHES[name]()
    L, M = robust_laplacian.mesh_laplacian(V, F, mollify_factor=0.0)
    W = ops.stiffness(V, F)
    assert abs(W - L).max() <= 1e-8 * abs(W).max()
    assert np.allclose(M.diagonal(), ops.lumped_mass(V, F), rtol=1e-8)


def test_spectrum_matches_robust_laplacian_on_needle_mesh():
    """Needles (angles ~1e-4) inside a grid: the mesh stays Delaunay, both operators agree."""
    V, F = sliver_mesh()
    L, M = robust_laplacian.mesh_laplacian(V, F)
    ev_ref = np.sort(sla.eigsh(L, k=8, M=M, sigma=-1e-3)[0])
    ev, _ = generalized_eigs(ops.stiffness(V, F), ops.lumped_mass(V, F), 8)
    assert abs(ev[0]) < 1e-8 and abs(ev_ref[0]) < 1e-8
    assert np.allclose(ev[1:], ev_ref[1:], rtol=1e-6)


def test_intrinsic_laplacian_on_hull_slivers():
    """A Delaunay triangulation of random points in the flat unit square has slivers along its
    border with angles near pi, hence large negative cotangent weights on boundary edges. The
    Neumann eigenvalues are pi^2 (1, 1, 2, 4, 4) for modes 1-5. The intrinsic Delaunay Laplacian
    (``laplacian="intrinsic"``) is within 2 %; the plain cotan Laplacian is much worse on this
    mesh (a documented weakness: use the intrinsic option for such meshes)."""
    V, F = obtuse_mesh(0, n=400)
    V = V * [1, 1, 0]
    truth = np.pi**2 * np.array([1, 1, 2, 4, 4])
    W, m = ops.intrinsic_laplacian(V, F)
    ev_int = generalized_eigs(W, m, 6)[0][1:]
    ev_cot = generalized_eigs(ops.stiffness(V, F), ops.lumped_mass(V, F), 6)[0][1:]
    err_int = np.abs(ev_int / truth - 1).max()
    err_cot = np.abs(ev_cot / truth - 1).max()
    print(f"max relative error, modes 1-5: intrinsic {err_int:.3f}, cotan {err_cot:.3f}")
    assert err_int < 0.02
    assert err_cot > 5 * err_int
    from mmpartial.cache import operator_bundle
    from mmpartial.mesh import Mesh

    b = operator_bundle(Mesh.from_arrays(V, F, quiet=True), laplacian="intrinsic")
    assert np.allclose(b.spectrum(6, "lbo", "neumann")[0][1:], ev_int, rtol=1e-6)


def test_boundary_vertices_of_grid_and_disk():
    V, F = grid(5, 4)
    b = ops.boundary_vertices(F, V.shape[0])
    on_edge = np.isclose(V[:, 0], 0) | np.isclose(V[:, 0], 1) | np.isclose(V[:, 1], 0) | np.isclose(V[:, 1], 1)
    assert np.array_equal(b, on_edge)
    V, F = disk(6)
    b = ops.boundary_vertices(F, V.shape[0])
    assert np.array_equal(b, np.isclose(np.linalg.norm(V, axis=1), 1.0))
    assert not ops.boundary_vertices(icosphere(2)[1], 162).any()


@pytest.mark.parametrize("shape, chi", [("sphere", 2), ("torus", 0), ("disk", 1)])
def test_gauss_bonnet(shape, chi):
    """Sum of angle defects = 2 pi chi exactly (on a surface with boundary, the boundary vertices'
    pi - angle terms are the discrete geodesic curvature)."""
    V, F = {"sphere": lambda: icosphere(3, radius=2.0), "torus": lambda: torus(40, 17), "disk": lambda: disk(8)}[shape]()
    assert np.isclose(ops.angle_defect(V, F).sum(), 2 * np.pi * chi, atol=1e-9)


@pytest.mark.parametrize("radius", [1.0, 2.5])
def test_sphere_curvature(radius):
    V, F = icosphere(4, radius=radius)
    K = ops.gaussian_curvature(V, F)
    assert np.allclose(K * radius**2, 1.0, rtol=0.03)  # 2562 vertices: within 3 % (2.1 % at valence 5)
    # mass-weighted integral is exactly 4 pi (smoothing redistributes but keeps ~ the total)
    assert np.isclose((K * ops.lumped_mass(V, F)).sum(), 4 * np.pi, rtol=1e-3)


def test_torus_curvature_matches_analytic():
    R, r = 1.0, 0.35
    V, F = torus(96, 48, R, r)
    K = ops.gaussian_curvature(V, F)
    rho = np.hypot(V[:, 0], V[:, 1])
    cos_v = (rho - R) / r
    K_true = cos_v / (r * (R + r * cos_v))
    err = np.abs(K - K_true)
    assert err.max() <= 0.03 * np.abs(K_true).max()  # within 3 % of the curvature scale
    # the 1-ring smoothing reweights the defects: the total stays near 0 (1 % of the total |K|)
    mass = ops.lumped_mass(V, F)
    assert abs(np.sum(K * mass)) < 0.01 * np.sum(np.abs(K) * mass)


def test_boundary_curvature_treatment_on_a_cap():
    """A sphere cut below its equator: raw defect/area on the cut is the geodesic curvature of the
    cut, not K; the documented treatment (interior neighbours' mean) gives K ~ 1 there too."""
    V, F = icosphere(4)
    keep = (V[F][:, :, 2] > -0.3).all(axis=1)
    F = F[keep]
    used = np.unique(F)
    remap = -np.ones(V.shape[0], np.int64)
    remap[used] = np.arange(used.size)
    V, F = V[used], remap[F]
    b = ops.boundary_vertices(F, V.shape[0])
    assert b.sum() > 50
    K = ops.gaussian_curvature(V, F)
    assert np.allclose(K[b], 1.0, rtol=0.05)
    assert np.allclose(K[~b], 1.0, rtol=0.05)
    raw = ops.angle_defect(V, F) / ops.lumped_mass(V, F)
    assert np.median(np.abs(raw[b] - 1.0)) > 0.5  # what the treatment avoids


def test_scale_invariant_factor():
    K = np.array([-4.0, 0.0, 1e-3, 2.0])
    s = ops.scale_invariant_factor(K, 0.5, 1e-8)
    assert np.allclose(s, (1e-8 + K**2) ** 0.25)
    assert np.allclose(ops.scale_invariant_factor(K, 0.0), 1.0)
    with pytest.raises(ValueError, match="alpha"):
        ops.scale_invariant_factor(K, 1.5)
    with pytest.raises(ValueError, match="eps"):
        ops.scale_invariant_factor(K, 0.3, 0.0)


def test_intrinsic_formulas_match_extrinsic():
    V, F = obtuse_mesh(1)
    Lf = ops.face_edge_lengths(V, F)
    n = V.shape[0]
    assert abs(ops.stiffness_from_lengths(Lf, F, n) - ops.stiffness(V, F)).max() <= 1e-10 * abs(ops.stiffness(V, F)).max()
    assert np.allclose(ops.mass_from_lengths(Lf, F, n), ops.lumped_mass(V, F), rtol=1e-10)


def ellipsoid(sub=4):
    V, F = icosphere(sub)
    return V * [1.0, 0.8, 0.6], F


def test_si_metric_leaves_stiffness_and_scales_mass():
    """The SI metric g~ = s g is conformal. Discretised face by face (each face's edges scaled by
    sqrt of its mean factor, so the face stays similar to itself), the cotangent weights are
    *exactly* unchanged and each face's area scales by its factor; the lumped mass then agrees with
    the per-vertex ``s * mass`` used by the operators up to the variation of s over a ring."""
    V, F = ellipsoid(4)
    n = V.shape[0]
    K = ops.gaussian_curvature(V, F)
    s = ops.scale_invariant_factor(K, alpha=1.0)
    assert s.max() / s.min() > 4  # a strongly varying factor
    s_face = s[F].mean(axis=1)
    Lf = ops.face_edge_lengths(V, F) * np.sqrt(s_face)[:, None]
    W = ops.stiffness(V, F)
    W_si = ops.stiffness_from_lengths(Lf, F, n)
    assert abs(W_si - W).max() <= 1e-10 * abs(W).max()
    mass_si_faces = ops.mass_from_lengths(Lf, F, n)
    mass_si = s * ops.lumped_mass(V, F)
    rel = np.abs(mass_si_faces - mass_si) / mass_si
    assert rel.max() < 0.02 and rel.mean() < 0.005
    # and the two SI spectra agree
    ev_a, _ = generalized_eigs(W, mass_si, 12)
    ev_b, _ = generalized_eigs(W_si, mass_si_faces, 12)
    assert np.allclose(ev_a[1:], ev_b[1:], rtol=5e-3)


def test_si_vertex_conformal_scaling_changes_w_but_not_the_spectrum():
    """The alternative discrete conformal scaling l_ij -> sqrt(s_i s_j) l_ij changes the angles
    (W moves by O(h |grad log s|)), yet its spectrum agrees with (W, s * mass) to about 1 %: the
    face-wise scaling, which keeps W exactly, is the simpler consistent choice."""
    V, F = ellipsoid(4)
    n = V.shape[0]
    s = ops.scale_invariant_factor(ops.gaussian_curvature(V, F), alpha=1.0)
    Lf = ops.face_edge_lengths(V, F)
    scale = np.stack([np.sqrt(s[F[:, (c + 1) % 3]] * s[F[:, (c + 2) % 3]]) for c in range(3)], axis=1)
    Lv = Lf * np.sqrt(scale)
    W = ops.stiffness(V, F)
    W_v = ops.stiffness_from_lengths(Lv, F, n)
    assert abs(W_v - W).max() > 1e-3 * abs(W).max()
    ev_a, _ = generalized_eigs(W, s * ops.lumped_mass(V, F), 12)
    ev_b, _ = generalized_eigs(W_v, ops.mass_from_lengths(Lv, F, n), 12)
    assert np.allclose(ev_a[1:], ev_b[1:], rtol=0.02)


def test_vertex_normals_of_sphere_point_outward():
    V, F = icosphere(2)
    N = ops.vertex_normals(V, F)
    assert np.allclose(np.einsum("ij,ij->i", N, V), 1.0, atol=2e-2)


def test_heat_step_keeps_the_area_weighted_mean_and_damps_noise():
    rng = np.random.default_rng(0)
    V, F = icosphere(3)
    W, mass = ops.stiffness(V, F), ops.lumped_mass(V, F)
    x = rng.normal(size=V.shape[0])
    y = ops.diffused(x, W, mass, 4.0 * mass.mean())
    assert np.isclose((mass * y).sum(), (mass * x).sum())
    assert y.std() < 0.5 * x.std()
    assert np.array_equal(ops.diffused(x, W, mass, 0.0), x)


def test_smoothed_curvature_of_a_noisy_sphere_is_nearer_the_truth():
    """Noise of 0.1 edge length along the normals (the engine's scans) turns the angle defect into
    noise; one heat step of a few vertex areas brings K back near 1 / r^2 = 1."""
    rng = np.random.default_rng(1)
    V, F = icosphere(4)
    edge = ops.face_edge_lengths(V, F).mean()
    Vn = V + ops.vertex_normals(V, F) * rng.normal(size=(V.shape[0], 1)) * 0.1 * edge
    W, mass = ops.stiffness(Vn, F), ops.lumped_mass(Vn, F)
    K = ops.gaussian_curvature(Vn, F, mass)
    Ks = ops.smoothed_curvature(K, W, mass, 4.0)
    assert np.abs(Ks - 1).mean() < 0.5 * np.abs(K - 1).mean()
    assert ops.smoothed_curvature(K, W, mass, 0.0) is K


def test_curvature_smoothing_changes_the_si_spectrum_and_its_cache_key(tmp_path):
    from mmpartial.cache import OperatorCache, operator_bundle
    from mmpartial.mesh import Mesh

    rng = np.random.default_rng(2)
    V, F = torus(24, 12)
    mesh = Mesh.from_arrays(V + 0.01 * rng.normal(size=V.shape), F, name="noisy torus", quiet=True)
    cache = OperatorCache(tmp_path)
    plain = operator_bundle(mesh, cache=cache).spectrum(6, "si", "neumann")[0]
    smooth = operator_bundle(mesh, cache=cache, curvature_smoothing=4.0).spectrum(6, "si", "neumann")[0]
    again = operator_bundle(mesh, cache=cache).spectrum(6, "si", "neumann")[0]
    assert not np.allclose(plain, smooth) and np.array_equal(plain, again)
    with pytest.raises(ValueError, match="curvature_smoothing"):
        operator_bundle(mesh, curvature_smoothing=-1.0)
