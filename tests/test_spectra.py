"""Eigen-solver against analytic spectra (sphere, disk), scaling laws, Hamiltonian properties and the
failure path."""
import warnings

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from mmpartial import operators as ops
from mmpartial import spectra
from mmpartial.cache import operator_bundle
from mmpartial.mesh import Mesh
from mmpartial.primitives import disk, icosphere
from mmpartial.spectra import (
    SOLVER_STRATEGIES,
    HamiltonianSolver,
    SpectralError,
    SpectralWarning,
    eigs_free,
    generalized_eigs,
)

# squared zeros j_{m,k}^2 of Bessel J_m (Abramowitz & Stegun, table 9.5), with multiplicity
DISK_DIRICHLET = [5.783186, 14.681971, 14.681971, 26.374616, 26.374616, 30.471262]


@pytest.fixture(scope="module")
def sphere():
    return operator_bundle(Mesh.from_arrays(*icosphere(4)))  # 2562 vertices


@pytest.fixture(scope="module")
def unit_disk():
    return operator_bundle(Mesh.from_arrays(*disk(30)))  # 2791 vertices, 180 on the boundary


def ellipsoid(sub=3, c=1.0):
    V, F = icosphere(sub)
    return Mesh.from_arrays(c * V * [1.0, 0.8, 0.6], F)


def test_unit_sphere_spectrum(sphere):
    """l(l+1) with multiplicity 2l+1, l = 0..4: within 1 % at 2562 vertices."""
    evals, evecs = sphere.spectrum(25, "lbo", "neumann")
    assert abs(evals[0]) < 1e-8
    for l in range(1, 5):
        cluster = evals[l * l:(l + 1) ** 2]
        assert np.allclose(cluster, l * (l + 1), rtol=0.01), (l, cluster)
        if l < 4:  # next cluster clearly separated: the multiplicity is exactly 2l+1
            assert evals[(l + 1) ** 2] > 1.2 * cluster.max()


def test_unit_disk_dirichlet_bessel(unit_disk):
    """Dirichlet eigenvalues approach j_{m,k}^2; within 1.5 % at 30 rings (the inscribed polygon
    has slightly less area, so the discrete values are a little higher)."""
    evals, evecs = unit_disk.spectrum(6, "lbo", "dirichlet")
    assert np.allclose(evals, DISK_DIRICHLET, rtol=0.015), evals
    assert np.all(evecs[unit_disk.boundary] == 0)


def test_disk_converges_with_refinement():
    errs = []
    for rings in (10, 20):
        b = operator_bundle(Mesh.from_arrays(*disk(rings)))
        errs.append(abs(b.spectrum(1, "lbo", "dirichlet")[0][0] / DISK_DIRICHLET[0] - 1))
    assert errs[1] < 0.5 * errs[0]


@pytest.mark.parametrize("metric", ["lbo", "si"])
@pytest.mark.parametrize("bc", ["dirichlet", "neumann"])
def test_mass_orthonormal_and_sorted(unit_disk, metric, bc):
    evals, evecs = unit_disk.spectrum(10, metric, bc)
    M = unit_disk.metric_mass(metric)
    G = evecs.T @ (M[:, None] * evecs)
    assert np.abs(G - np.eye(10)).max() < 1e-8
    assert np.all(np.diff(evals) >= -1e-12)
    # they are eigenpairs: relative residual in the M^-1 norm
    R = unit_disk.W @ evecs - M[:, None] * evecs * evals
    free = ~unit_disk.pinned(bc)
    res = np.sqrt((R[free] ** 2 / M[free, None]).sum(axis=0))
    assert np.all(res <= 1e-5 * np.maximum(evals, 1.0))


def test_scaling_laws():
    """Scaling by c: LBO eigenvalues / c^2 (exactly); SI with alpha = 1 unchanged up to eps;
    general alpha: c^(-2 (1 - alpha))."""
    c = 3.0
    a, b = operator_bundle(ellipsoid()), operator_bundle(ellipsoid(c=c))
    ev1, ev2 = a.spectrum(10, "lbo", "neumann")[0], b.spectrum(10, "lbo", "neumann")[0]
    assert np.allclose(ev2[1:] * c**2, ev1[1:], rtol=1e-8)
    a1, b1 = operator_bundle(ellipsoid(), alpha=1.0), operator_bundle(ellipsoid(c=c), alpha=1.0)
    s1, s2 = a1.spectrum(10, "si", "neumann")[0], b1.spectrum(10, "si", "neumann")[0]
    assert np.allclose(s2[1:], s1[1:], rtol=1e-4)
    s1, s2 = a.spectrum(10, "si", "neumann")[0], b.spectrum(10, "si", "neumann")[0]
    assert np.allclose(s2[1:] * c ** (2 * (1 - 0.33)), s1[1:], rtol=1e-4)


def _ellipsoid_bundle():
    return operator_bundle(ellipsoid(3))


def test_hamiltonian_zero_potential_is_lbo(unit_disk):
    pinned = unit_disk.boundary
    ev, phi = generalized_eigs(unit_disk.W, unit_disk.mass, 8, pinned=pinned, tol=1e-12)
    for strat in SOLVER_STRATEGIES:
        solver = HamiltonianSolver(unit_disk.W, unit_disk.mass, 8, pinned=pinned, tol=1e-10, factorization=strat)
        for _ in range(2):  # the second solve uses the warm start of cholespy_v0 / lobpcg
            evh, psi = solver.solve(np.zeros(unit_disk.n))
        assert np.allclose(evh, ev, rtol=1e-7), strat
        # same eigenspaces: the M-projection of each psi on span(phi[:, :6]) has norm 1
        # (the first 6 eigenvalues form complete clusters: 1, 2, 2, 1)
        P = phi[:, :6].T @ (unit_disk.mass[:, None] * psi[:, :6])
        assert np.allclose(np.linalg.norm(P, axis=0), 1.0, atol=1e-6), strat


def _region_problem(unit_disk, radius=0.6):
    region = np.linalg.norm(unit_disk.V[:, :2], axis=1) < radius
    return region


def test_step_potential_gives_dirichlet_spectrum_of_region(unit_disk):
    """The paper's Fig. 1 property: v = tau outside a region R. As tau grows the eigenvalues rise
    monotonically to those of the Dirichlet problem on R's vertices (the exact tau -> infinity
    limit, within 1e-4 at tau = 1e7), which are bounded above by the cut-out submesh's Dirichlet
    eigenvalues and close (one ring, < 12 %) to the analytic disk of radius 0.6."""
    b, k = unit_disk, 6
    region = _region_problem(b)
    limit = generalized_eigs(b.W, b.mass, k, pinned=b.boundary | ~region)[0]
    solver = HamiltonianSolver(b.W, b.mass, k, pinned=b.boundary, tol=1e-10)
    previous = np.zeros(k)
    for tau in (1e2, 1e3, 1e4, 1e7):
        ev = solver.solve(np.where(region, 0.0, tau))[0]
        assert np.all(ev >= previous - 1e-9) and np.all(ev <= limit * (1 + 1e-9))
        previous = ev
    assert np.allclose(ev, limit, rtol=1e-4)
    # the cut-out submesh: faces with all three vertices in R, its own boundary pinned
    F = b.F[region[b.F].all(axis=1)]
    used = np.unique(F)
    remap = np.full(b.n, -1)
    remap[used] = np.arange(used.size)
    sub = operator_bundle(Mesh.from_arrays(b.V[used], remap[F]))
    ev_cut = sub.spectrum(k, "lbo", "dirichlet")[0]
    assert np.all(limit <= ev_cut * (1 + 1e-9))
    analytic = np.array(DISK_DIRICHLET) / 0.6**2
    assert np.allclose(ev_cut, analytic, rtol=0.12) and np.allclose(limit, analytic, rtol=0.12)


def test_negative_potential_needs_no_retry(unit_disk):
    v = -50.0 * np.ones(unit_disk.n)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpectralWarning)
        ev = generalized_eigs(unit_disk.W, unit_disk.mass, 4, pinned=unit_disk.boundary, potential=v)[0]
    assert np.allclose(ev, np.array(DISK_DIRICHLET[:4]) - 50.0, rtol=0.02)


def test_strategies_agree_on_changing_potentials():
    b = _ellipsoid_bundle()
    x = b.V[:, 0]
    vs = [200.0 / (1 + np.exp(-(x - c) / 0.05)) for c in (0.0, 0.05, 0.1)]
    results = {}
    for strat in SOLVER_STRATEGIES:
        solver = HamiltonianSolver(b.W, b.mass_si, 10, tol=1e-8, factorization=strat)
        results[strat] = [solver.solve(v)[0] for v in vs]
    ref = [generalized_eigs(b.W, b.mass_si, 10, potential=v, tol=1e-12)[0] for v in vs]
    for strat, evs in results.items():
        for ev, r in zip(evs, ref):
            assert np.allclose(ev, r, rtol=1e-6), strat


def test_retry_when_shift_is_inside_the_spectrum(unit_disk):
    """A shift between eigenvalues makes H - sigma M indefinite: Cholesky fails, the regularised
    retry (shift below the spectrum, LU) gives the right answer with a SpectralWarning."""
    ref = unit_disk.spectrum(6, "lbo", "dirichlet")[0]
    with pytest.warns(SpectralWarning, match="not positive definite"):
        ev, _ = generalized_eigs(unit_disk.W, unit_disk.mass, 6, pinned=unit_disk.boundary, sigma=10.0)
    assert np.allclose(ev, ref, rtol=1e-8)


def test_retry_when_arpack_does_not_converge(unit_disk):
    free = ~unit_disk.boundary
    Wff = unit_disk.W[free][:, free]
    with pytest.warns(SpectralWarning, match="ArpackNoConvergence"):
        ev, _ = eigs_free(Wff, unit_disk.mass[free], 6, maxiter=1, ncv=13)
    assert np.allclose(ev, unit_disk.spectrum(6, "lbo", "dirichlet")[0], rtol=1e-8)


def test_clear_errors(unit_disk, monkeypatch):
    W = unit_disk.W.copy()
    W.data[5] = np.nan
    with pytest.raises(SpectralError, match="NaN/inf"):
        generalized_eigs(W, unit_disk.mass, 4)
    with pytest.raises(SpectralError, match="asked for 200 eigenpairs but only 180 free"):
        generalized_eigs(unit_disk.W, unit_disk.mass, 200, pinned=~unit_disk.boundary)
    with pytest.raises(SpectralError, match="only"):
        HamiltonianSolver(unit_disk.W, unit_disk.mass, 200, pinned=~unit_disk.boundary)

    def always_fails(*args, **kwargs):
        raise sla.ArpackNoConvergence("no convergence (forced)", np.zeros(0), np.zeros((0, 0)))

    monkeypatch.setattr(spectra, "_solve_once", always_fails)
    with pytest.warns(SpectralWarning), pytest.raises(SpectralError, match="again after regularisation"):
        generalized_eigs(unit_disk.W, unit_disk.mass, 4)


def test_unreferenced_and_pinned_rows_are_zero():
    V, F = disk(5)
    V = np.vstack([V, [[9.0, 9.0, 9.0]]])
    mesh = Mesh.from_arrays(V, F, quiet=True)
    b = operator_bundle(mesh)
    for metric in ("lbo", "si"):
        ev, phi = b.spectrum(5, metric, "dirichlet")
        assert np.all(phi[-1] == 0) and np.all(phi[b.boundary] == 0)


def test_potential_shape_checked(unit_disk):
    solver = HamiltonianSolver(unit_disk.W, unit_disk.mass, 4)
    with pytest.raises(ValueError, match="shape"):
        solver.solve(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        solver.solve(np.full(unit_disk.n, np.nan))
    with pytest.raises(ValueError, match="factorization"):
        HamiltonianSolver(unit_disk.W, unit_disk.mass, 4, factorization="magic")
    assert isinstance(sp.csr_matrix(unit_disk.W), sp.csr_matrix)


def test_exact_multiplicities_are_not_skipped():
    """ARPACK alone returns, for some k, an l = 3 eigenvalue instead of the fourth and fifth copy of
    l = 2 on an icosphere (printed below); the deflated restart recovers them. Compared with a
    dense solve."""
    import scipy.linalg as la

    V, F = icosphere(3)
    W, m = ops.stiffness(V, F), ops.lumped_mass(V, F)
    dense = la.eigh(W.toarray(), np.diag(m), eigvals_only=True)
    ks = (7, 9, 12, 16, 20, 25)
    for k in ks:
        ev = generalized_eigs(W, m, k)[0]
        assert np.allclose(ev, dense[:k], rtol=1e-7, atol=1e-9), k
    wrong = [k for k in ks if not np.allclose(generalized_eigs(W, m, k, check=False)[0], dense[:k], rtol=1e-7, atol=1e-9)]
    print(f"without the check, ARPACK skipped eigenvalues at k = {wrong} of {list(ks)}")
    solver = HamiltonianSolver(W, m, 9)
    assert np.allclose(solver.solve(np.zeros(V.shape[0]))[0], dense[:9], rtol=1e-6, atol=1e-9)
