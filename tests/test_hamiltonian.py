"""HamiltonianSpectrum: eigenvalues against a dense solver, gradients against finite differences."""
import numpy as np
import pytest
import scipy.linalg as sla
import torch

from mmpartial.cache import operator_bundle
from mmpartial.spectra import SpectralError
from mmpartial.hamiltonian import Hamiltonian, HamiltonianEigs, HamiltonianSpectrum, cluster_ids
from mmpartial.mesh import Mesh
from mmpartial.primitives import disk, icosphere


@pytest.fixture(scope="module")
def bumpy_disk():
    V, F = disk(7)
    V = V.copy()
    V[:, 2] = 0.3 * (V[:, 0] ** 2 - 0.5 * V[:, 1] ** 2) + 0.05 * np.sin(3 * V[:, 0])
    return operator_bundle(Mesh.from_arrays(V, F))


def dense_evals(b, mass, v, k):
    free = ~b.boundary
    H = (b.W.toarray() + np.diag(mass * v))[np.ix_(free, free)]
    return sla.eigh(H, np.diag(mass[free]), eigvals_only=True)[:k]


@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_forward_matches_dense_solver(bumpy_disk, metric):
    b = bumpy_disk
    mass = b.metric_mass(metric)
    v = np.random.default_rng(1).uniform(0, 20, b.n)
    H = Hamiltonian(b.W, mass, 6, pinned=b.boundary, tol=1e-12)
    ev = H(torch.tensor(v)).numpy()
    np.testing.assert_allclose(ev, dense_evals(b, mass, v, 6), rtol=1e-8)


@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_gradcheck_both_metrics(bumpy_disk, metric):
    b = bumpy_disk
    mass = b.metric_mass(metric)
    rng = np.random.default_rng(0)
    H = Hamiltonian(b.W, mass, 5, pinned=b.boundary, tol=1e-12)
    v = torch.tensor(rng.uniform(0, 5, b.n), requires_grad=True)
    ev = H(v).detach().numpy()
    assert np.min(np.diff(ev)) > 1e-3 * ev.max(), "test needs simple eigenvalues"
    assert torch.autograd.gradcheck(H, (v,), eps=1e-6, atol=1e-6, rtol=1e-3)


@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_directional_derivative_matches_finite_difference(bumpy_disk, metric):
    b = bumpy_disk
    H = Hamiltonian(b.W, b.metric_mass(metric), 8, pinned=b.boundary, tol=1e-12)
    rng = np.random.default_rng(2)
    v = torch.tensor(rng.uniform(0, 10, b.n), requires_grad=True)
    w = torch.tensor(rng.normal(size=8))
    (g,) = torch.autograd.grad((H(v) * w).sum(), v)
    d = torch.tensor(rng.normal(size=b.n))
    h = 1e-5
    fd = ((H(v.detach() + h * d) - H(v.detach() - h * d)) * w).sum() / (2 * h)
    assert float(g @ d) == pytest.approx(float(fd), rel=1e-5)


def test_pinned_vertices_get_zero_gradient(bumpy_disk):
    b = bumpy_disk
    H = Hamiltonian(b.W, b.mass, 4, pinned=b.boundary)
    v = torch.zeros(b.n, dtype=torch.float64, requires_grad=True)
    H(v).sum().backward()
    assert torch.all(v.grad[torch.from_numpy(b.boundary)] == 0)
    assert torch.all(v.grad >= 0)  # d lambda / d v = M phi^2 >= 0


def test_device_and_dtype_follow_the_input(bumpy_disk):
    b = bumpy_disk
    H = Hamiltonian(b.W, b.mass, 3, pinned=b.boundary)
    v = torch.zeros(b.n, dtype=torch.float32, requires_grad=True)
    ev = H(v)
    assert ev.dtype == torch.float32 and ev.device == v.device
    ev.sum().backward()
    assert v.grad.dtype == torch.float32


def test_degenerate_eigenvalues_do_not_crash_and_cluster_sum_is_exact():
    V, F = icosphere(2)
    b = operator_bundle(Mesh.from_arrays(V, F))
    # a constant potential keeps the sphere's multiplicities: 1, 3 (l = 0, 1)
    H = Hamiltonian(b.W, b.mass, 4, tol=1e-12)
    v = torch.full((b.n,), 2.0, dtype=torch.float64, requires_grad=True)
    ev = H(v)
    ids = cluster_ids(ev.detach().numpy(), rtol=1e-3)
    assert list(np.bincount(ids)) == [1, 3]
    # the sum over the l = 1 cluster is differentiable: compare with finite differences
    sel = torch.from_numpy(ids == 1)
    (g,) = torch.autograd.grad(ev[sel].sum(), v)
    d = torch.tensor(np.random.default_rng(0).normal(size=b.n))
    h = 1e-6
    fd = (H(v.detach() + h * d)[sel].sum() - H(v.detach() - h * d)[sel].sum()) / (2 * h)
    assert float(g @ d) == pytest.approx(float(fd), rel=1e-4)
    # averaged cluster gradients are basis independent: equal rows within a cluster
    solver = HamiltonianEigs(b.W, b.mass, 4, tol=1e-12)
    vv = v.detach().clone().requires_grad_(True)
    ev2 = HamiltonianSpectrum.apply(vv, solver, True)
    rows = [torch.autograd.grad(ev2[i], vv, retain_graph=True)[0] for i in (1, 2, 3)]
    assert torch.allclose(rows[0], rows[1]) and torch.allclose(rows[1], rows[2])


def test_bad_input_is_rejected(bumpy_disk):
    b = bumpy_disk
    H = Hamiltonian(b.W, b.mass, 3, pinned=b.boundary)
    with pytest.raises(ValueError, match="shape"):
        H(torch.zeros(b.n + 1, dtype=torch.float64))
    with pytest.raises(SpectralError, match="eigenpairs"):
        HamiltonianEigs(b.W, b.mass, b.n, pinned=b.boundary)
    with pytest.raises(ValueError, match="NaN"):
        HamiltonianEigs(b.W, b.mass, 3).solve(np.full(b.n, np.nan))


@pytest.mark.realdata
@pytest.mark.parametrize("metric", ["lbo", "si"])
def test_gradient_on_a_shrec_shape(shrec_root, metric):
    from mmpartial.decimate import decimate
    from mmpartial.io import read_mesh

    full = decimate(read_mesh(shrec_root / "null" / "wolf.off"), n_vertices=400).coarse
    b = operator_bundle(full)
    H = Hamiltonian(b.W, b.metric_mass(metric), 10, pinned=b.boundary, tol=1e-12)
    rng = np.random.default_rng(3)
    ev0 = H(torch.zeros(b.n, dtype=torch.float64)).numpy()
    v = torch.tensor(rng.uniform(0, 20 * ev0[-1], b.n), requires_grad=True)
    ev = H(v)
    assert np.min(np.diff(ev.detach().numpy())) > 1e-4 * float(ev[-1])
    w = torch.tensor(rng.normal(size=10))
    (g,) = torch.autograd.grad((ev * w).sum(), v)
    d = torch.tensor(rng.normal(size=b.n)) * float(ev[-1])
    h = 1e-6
    fd = ((H(v.detach() + h * d) - H(v.detach() - h * d)) * w).sum() / (2 * h)
    assert float(g @ d) == pytest.approx(float(fd), rel=1e-4)
