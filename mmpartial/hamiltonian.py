"""Eigenvalues of Hamiltonians as a differentiable function of the potential (paper Property 2).

For a mesh with stiffness ``W`` (n, n), diagonal mass ``M`` (n,) (the regular mass ``A`` or the
scale-invariant mass ``A~ = s A``) and a potential ``v >= 0`` (n,) given *per unit area of that
metric*, the Hamiltonian eigenproblem is

    (W + diag(M * v)) phi = lambda diag(M) phi,   phi = 0 on pinned (Dirichlet) vertices,

i.e. the discretisation of ``(Delta_g + v) phi = lambda phi`` in the metric whose area element is
``M``. With ``phi_i`` M-orthonormal and ``lambda_i`` simple, Hellmann-Feynman gives

    d lambda_i / d v_j = M_j phi_ij^2        (units of 1 / area: the potential has units of lambda).

Degenerate eigenvalues: an eigenvalue inside a cluster of (numerically) equal ones is not
differentiable; the formula is then evaluated with whatever orthonormal basis of the eigenspace the
solver returns, which is *a* one-sided derivative (an element of the Clarke subdifferential), not a
gradient. The *sum* over a whole cluster is differentiable and its gradient, the sum of the
``M phi_i^2`` over the cluster, is basis independent and exact. Nothing crashes: the backward pass
is the same formula. Set ``average_clusters=True`` to replace each clustered eigenvalue's gradient by
the cluster mean (the gradient of the cluster's mean eigenvalue), which is basis independent.

The sparse eigen-solve runs on the CPU (scipy ARPACK, shift-invert, qdldl LDL^T analysed once); the
potential tensor may live on any torch device, and the eigenvalues come back on that device.
"""
from __future__ import annotations

import time

import numpy as np
import torch

from .spectra import HamiltonianSolver


class HamiltonianEigs(HamiltonianSolver):
    """:class:`~mmpartial.spectra.HamiltonianSolver` with warm starts and wall-time accounting.

    Solves ``(W + diag(M v)) phi = lambda M phi`` on one mesh, repeatedly.

    Args:
        W: (n, n) symmetric PSD stiffness (scipy sparse).
        mass: (n,) diagonal mass of the chosen metric (area units), positive on free vertices.
        k: number of smallest eigenpairs per solve.
        pinned: (n,) bool Dirichlet vertices (phi = 0 there); zero-mass vertices are always pinned.
        tol: ARPACK relative tolerance.
        warm_start: start ARPACK from the previous solve's eigenvectors (sum), which saves
            iterations when the potential changes little between calls.

    Attributes:
        n_solves, seconds: call count and total wall time spent in eigen-solves.
    """

    def __init__(self, W, mass, k: int, pinned=None, tol: float = 1e-6, warm_start: bool = True):
        mass = np.asarray(mass, dtype=np.float64)
        if W.shape != (mass.shape[0], mass.shape[0]):
            raise ValueError(f"W has shape {W.shape} but mass has {mass.shape[0]} entries")
        super().__init__(W, mass, k, pinned=pinned, tol=tol,
                         factorization="ldl_v0" if warm_start else "ldl")
        self.warm_start = warm_start
        self.seconds = 0.0

    def solve(self, v: np.ndarray):
        """evals (k,) ascending, evecs (n, k) M-orthonormal (zero on pinned) for potential ``v`` (n,)."""
        t0 = time.perf_counter()
        try:
            return super().solve(v)
        finally:
            self.seconds += time.perf_counter() - t0


def eigenvalue_gradients(evecs: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """(k, n) Jacobian ``d lambda_i / d v_j = M_j phi_ij^2`` from M-orthonormal evecs (n, k)."""
    return (evecs * evecs).T * mass[None, :]


def cluster_ids(evals: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
    """(k,) int: consecutive eigenvalues closer than ``rtol * max(|lambda|)`` share an id."""
    scale = max(float(np.max(np.abs(evals))), np.finfo(float).tiny)
    gaps = np.diff(evals) > rtol * scale
    return np.concatenate([[0], np.cumsum(gaps)])


class HamiltonianSpectrum(torch.autograd.Function):
    """``evals = HamiltonianSpectrum.apply(v, solver, average_clusters)``.

    v: (n,) tensor (any device, float32/64), the potential per unit area of the solver's metric.
    Returns (k,) tensor of the k smallest eigenvalues, same device and dtype as v. The eigenvectors
    of the last call are left on ``solver.last_evecs`` (numpy (n, k)).
    """

    @staticmethod
    def forward(ctx, v, solver: HamiltonianEigs, average_clusters: bool = False):
        v_np = v.detach().to("cpu", torch.float64).numpy()
        evals, evecs = solver.solve(v_np)
        solver.last_evecs = evecs
        J = eigenvalue_gradients(evecs, solver.mass)
        if average_clusters:
            ids = cluster_ids(evals)
            for c in np.unique(ids):
                sel = ids == c
                if sel.sum() > 1:
                    J[sel] = J[sel].mean(axis=0)
        ctx.save_for_backward(torch.from_numpy(J).to(v.device, v.dtype))
        return torch.from_numpy(evals).to(v.device, v.dtype)

    @staticmethod
    def backward(ctx, grad_evals):
        (J,) = ctx.saved_tensors
        return grad_evals @ J, None, None


class Hamiltonian(torch.nn.Module):
    """Module form: ``Hamiltonian(W, mass, k, pinned)(v) -> evals (k,)``; see :class:`HamiltonianEigs`."""

    def __init__(self, W, mass, k: int, pinned=None, tol: float = 1e-6, average_clusters: bool = False):
        super().__init__()
        self.solver = HamiltonianEigs(W, mass, k, pinned=pinned, tol=tol)
        self.average_clusters = average_clusters

    def forward(self, v: torch.Tensor) -> torch.Tensor:
        if v.ndim != 1 or v.shape[0] != self.solver.n:
            raise ValueError(f"potential has shape {tuple(v.shape)}, expected ({self.solver.n},)")
        return HamiltonianSpectrum.apply(v, self.solver, self.average_clusters)
