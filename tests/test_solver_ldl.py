"""The default Hamiltonian strategy ("ldl_v0": standard-form shift-invert ARPACK, qdldl LDL^T with the
ordering and symbolic analysis reused, inertia-based missed-eigenpair check) against independent
references: scipy's own shift-invert eigsh (splu), dense solvers, finite differences."""
import numpy as np
import pytest
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla
import torch

from mmpartial import operators as ops
from mmpartial import spectra
from mmpartial.cache import operator_bundle
from mmpartial.hamiltonian import Hamiltonian, HamiltonianEigs
from mmpartial.mesh import Mesh
from mmpartial.primitives import disk, icosphere
from mmpartial.spectra import HamiltonianSolver, LDLFactor, SpectralWarning, eigs_free, safe_sigma


@pytest.fixture(scope="module")
def bumpy_disk():
    V, F = disk(30)  # 2791 vertices, 180 on the (Dirichlet) boundary
    V = V.copy()
    V[:, 2] = 0.3 * (V[:, 0] ** 2 - 0.5 * V[:, 1] ** 2) + 0.05 * np.sin(3 * V[:, 0])
    return operator_bundle(Mesh.from_arrays(V, F))


def moving_steps(b, mass, n=4, k=20):
    """Smooth steps of height 20 lambda_k (the alignment's potential range) moving across the shape."""
    lam_k = spectra.generalized_eigs(b.W, mass, k, pinned=b.boundary)[0][-1]
    x = b.V[:, 0]
    return [20 * lam_k / (1 + np.exp(-(x - c) / 0.05)) for c in np.linspace(-0.2, 0.2, n)]


def scipy_reference(b, mass, v, k, tol=1e-12):
    free = ~b.boundary
    Wff = b.W.tocsr()[free][:, free]
    mff, vf = mass[free], v[free]
    ev = sla.eigsh(Wff + sp.diags(mff * vf), k=k, M=sp.diags(mff).tocsc(), sigma=safe_sigma(mff, vf),
                   which="LM", tol=tol, return_eigenvectors=False)
    return np.sort(ev)


@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_default_strategy_matches_scipy_shift_invert(bumpy_disk, metric):
    b = bumpy_disk
    mass = b.metric_mass(metric)
    solver = HamiltonianSolver(b.W, mass, 20, pinned=b.boundary)  # default: ldl_v0, tol 1e-6, check
    assert solver.factorization == "ldl_v0"
    for v in moving_steps(b, mass):
        ev, phi = solver.solve(v)
        ref = scipy_reference(b, mass, v, 20)
        np.testing.assert_allclose(ev, ref, rtol=1e-8)
        # mass-orthonormal, zero on the boundary, and eigenvectors of the full system
        np.testing.assert_allclose((phi * mass[:, None]).T @ phi, np.eye(20), atol=1e-6)
        assert not phi[b.boundary].any()
        H = b.W + sp.diags(mass * v)
        res = (H @ phi - (phi * mass[:, None]) * ev)[~b.boundary]
        assert np.max(np.linalg.norm(res / np.sqrt(mass[~b.boundary])[:, None], axis=0) / ev) < 1e-5


def test_cold_and_warm_ldl_agree_and_are_deterministic(bumpy_disk):
    b = bumpy_disk
    vs = moving_steps(b, b.mass, n=3)
    runs = {}
    for strat in ("ldl", "ldl_v0", "ldl_v0"):
        s = HamiltonianSolver(b.W, b.mass, 12, pinned=b.boundary, tol=1e-10, factorization=strat)
        runs.setdefault(strat, []).append([s.solve(v)[0] for v in vs])
    a, w1, w2 = runs["ldl"][0], runs["ldl_v0"][0], runs["ldl_v0"][1]
    for x, y, z in zip(a, w1, w2):
        np.testing.assert_allclose(x, y, rtol=1e-9)
        np.testing.assert_array_equal(y, z)  # fixed start vector: same sequence, same bits


@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_gradients_match_finite_differences(bumpy_disk, metric):
    """d lambda_i / d v = M phi_i^2 (Hellmann-Feynman) through the default solver, against central
    differences of the eigenvalues along random directions (relative 1e-5)."""
    b = bumpy_disk
    mass = b.metric_mass(metric)
    k = 8
    H = Hamiltonian(b.W, mass, k, pinned=b.boundary, tol=1e-12)
    assert H.solver.factorization == "ldl_v0"
    rng = np.random.default_rng(3)
    lam = spectra.generalized_eigs(b.W, mass, k, pinned=b.boundary)[0]
    v = torch.tensor(rng.uniform(0, 2 * lam[-1], b.n), requires_grad=True)
    ev = H(v)
    assert np.min(np.diff(ev.detach().numpy())) > 1e-3 * float(ev[-1].detach()), "test needs simple eigenvalues"
    J = np.stack([torch.autograd.grad(ev[i], v, retain_graph=True)[0].numpy() for i in range(k)])
    for _ in range(2):
        d = rng.normal(size=b.n) * float(lam[-1])
        h = 1e-4
        fd = (H(v.detach() + h * torch.tensor(d)) - H(v.detach() - h * torch.tensor(d))).numpy() / (2 * h)
        np.testing.assert_allclose(J @ d, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())


def test_exact_multiplicities_recovered_by_inertia():
    """Icosphere (l(l+1) with multiplicity 2l+1): ARPACK alone skips copies for some k; the inertia
    count notices and the deflated restart recovers them (dense reference)."""
    V, F = icosphere(3)
    W, m = ops.stiffness(V, F), ops.lumped_mass(V, F)
    dense = la.eigh(W.toarray(), np.diag(m), eigvals_only=True)
    zero = np.zeros(V.shape[0])
    for k in (7, 9, 12, 16, 20, 25):
        solver = HamiltonianSolver(W, m, k, tol=1e-8, factorization="ldl")
        assert np.allclose(solver.solve(zero)[0], dense[:k], rtol=1e-7, atol=1e-9), k
    wrong = [k for k in (7, 9, 12, 16, 20, 25)
             if not np.allclose(HamiltonianSolver(W, m, k, tol=1e-8, factorization="ldl", check=False)
                                .solve(zero)[0], dense[:k], rtol=1e-7, atol=1e-9)]
    print(f"without the check, ARPACK skipped eigenvalues at k = {wrong}")


def test_inertia_count():
    """The LDL^T pivot signs count the eigenvalues below tau exactly (dense reference)."""
    b = operator_bundle(Mesh.from_arrays(*disk(12)))
    free = ~b.boundary
    Wff = b.W.tocsr()[free][:, free]
    mff = b.mass[free]
    dense = la.eigh(Wff.toarray(), np.diag(mff), eigvals_only=True)
    ldl = LDLFactor(Wff)
    hdiag = Wff.diagonal()
    sigma = safe_sigma(mff)
    assert spectra._inertia_missed(ldl, hdiag, mff, dense[:10], sigma, 1e-8) is False
    # drop the 4th eigenvalue and append the 11th: the count says one is missing
    skipped = np.r_[dense[:3], dense[4:11]]
    assert spectra._inertia_missed(ldl, hdiag, mff, skipped, sigma, 1e-8) is True
    for i in (6, 29):  # (dense[30] == dense[31]: a double eigenvalue, not a gap)
        tau = 0.5 * (dense[i] + dense[i + 1])
        d = spectra._pivots(ldl.factor(hdiag - tau * mff, slot="count"))
        assert int(np.sum(d < 0)) == int(np.sum(dense < tau))


def test_ldl_analysis_is_reused(bumpy_disk, monkeypatch):
    """The ordering/symbolic analysis (qdldl.Solver construction) runs once per slot, not per solve."""
    import qdldl

    calls = []
    real = qdldl.Solver

    class Counting:
        def __new__(cls, *a, **kw):
            calls.append(1)
            return real(*a, **kw)

    monkeypatch.setattr(qdldl, "Solver", Counting)
    b = bumpy_disk
    s = HamiltonianEigs(b.W, b.mass, 6, pinned=b.boundary)
    for v in moving_steps(b, b.mass, n=3, k=6):
        s.solve(v)
    assert len(calls) == 2  # the main factor and the inertia factor


def test_ldl_shift_inside_spectrum_retries(bumpy_disk):
    """A shift inside the spectrum: the LDL^T has negative pivots, the regularised retry answers."""
    b = bumpy_disk
    free = ~b.boundary
    Wff = b.W.tocsr()[free][:, free]
    mff = b.mass[free]
    ref = scipy_reference(b, b.mass, np.zeros(b.n), 6)
    for check in (True, False):
        with pytest.warns(SpectralWarning, match="positive definite"):
            ev, _ = eigs_free(Wff, mff, 6, sigma=10.0, factorization="ldl", check=check)
        np.testing.assert_allclose(ev, ref, rtol=1e-8)


def test_centred_fast_path_is_used_and_certified(bumpy_disk):
    """ldl_v0 shifts into the wanted range after the first solve; its results equal the
    below-the-spectrum solve, and a centre that returns the wrong eigenvalues is rejected."""
    b = bumpy_disk
    vs = moving_steps(b, b.mass, n=4)
    fast = HamiltonianSolver(b.W, b.mass, 20, pinned=b.boundary, factorization="ldl_v0")
    safe = HamiltonianSolver(b.W, b.mass, 20, pinned=b.boundary, factorization="ldl")
    for v in vs:
        np.testing.assert_allclose(fast.solve(v)[0], safe.solve(v)[0], rtol=1e-8)
    assert fast._ldl.center_hits >= 2 and safe._ldl.center_hits == 0
    free = ~b.boundary
    Wff = b.W.tocsr()[free][:, free]
    mff = b.mass[free]
    Hff = Wff + sp.diags(mff * vs[0][free])
    ref = scipy_reference(b, b.mass, vs[0], 20)
    ldl = LDLFactor(Wff)
    # a centre at the 20th eigenvalue: the 20 nearest are not the 20 smallest
    ev, _ = eigs_free(Hff, mff, 20, sigma=safe_sigma(mff, vs[0][free]), tol=1e-6, factorization="ldl",
                      ldl=ldl, center=float(ref[-1]))
    np.testing.assert_allclose(ev, ref, rtol=1e-8)
    assert ldl.center_misses == 1 and ldl.center_hits == 0


def test_centred_path_failure_falls_back_below_the_spectrum(bumpy_disk, monkeypatch):
    """A factorisation error inside the centred fast path (e.g. an exactly zero pivot of the
    indefinite matrix) is a miss, not a crash: the solve proceeds below the spectrum."""
    b = bumpy_disk
    vs = moving_steps(b, b.mass, n=3)
    solver = HamiltonianSolver(b.W, b.mass, 20, pinned=b.boundary, factorization="ldl_v0")
    solver.solve(vs[0])
    real = spectra._ldl_center_solve

    def broken(ldl, *a, **kw):
        raise RuntimeError("zero pivot")

    monkeypatch.setattr(spectra, "_ldl_center_solve", broken)
    ev, _ = solver.solve(vs[1])
    np.testing.assert_allclose(ev, scipy_reference(b, b.mass, vs[1], 20), rtol=1e-8)
    assert solver._ldl.center_misses == 1 and solver._ldl.center_hits == 0
    monkeypatch.setattr(spectra, "_ldl_center_solve", real)
    ev, _ = solver.solve(vs[2])
    np.testing.assert_allclose(ev, scipy_reference(b, b.mass, vs[2], 20), rtol=1e-8)
    assert solver._ldl.center_hits + solver._ldl.center_misses == 2  # the fast path is tried again


def test_lanczos_extreme_matches_dense():
    """The centred path's Lanczos: the k eigenvalues of largest |mu| of a symmetric indefinite
    matrix (both ends of the spectrum), against a dense solver; None when it cannot converge."""
    rng = np.random.default_rng(5)
    n, k = 300, 12
    Qm, _ = np.linalg.qr(rng.normal(size=(n, n)))
    mu = np.concatenate([-1.0 / np.linspace(1, 3, 5), 1.0 / np.linspace(1, 4, 7), rng.uniform(-0.1, 0.1, n - 12)])
    A = (Qm * mu) @ Qm.T
    out = spectra._lanczos_extreme(lambda y: A @ y, n, k, 1e-10, np.ones(n))
    assert out is not None
    theta, Y = out
    want = mu[np.argsort(np.abs(mu))[-k:]]
    np.testing.assert_allclose(np.sort(theta), np.sort(want), rtol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(A @ Y - Y * theta, axis=0), 0, atol=1e-8)
    assert spectra._lanczos_extreme(lambda y: A @ y, n, k, 1e-10, np.ones(n), m_max=k + 1) is None
