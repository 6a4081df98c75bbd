"""Generalized sparse eigen-solvers for Laplacians and Hamiltonians.

Solves ``(W + diag(mass * v)) phi = lambda diag(mass) phi`` for the k smallest pairs with
``phi^T diag(mass) phi = I`` (mass-orthonormal), sorted ascending. Pinned vertices (homogeneous
Dirichlet boundary, and unreferenced vertices, whose mass is zero) are removed from the system and
re-embedded as zeros in the eigenvectors.

Method: ARPACK (scipy ``eigsh``) in shift-invert mode around ``sigma < 0``. With ``v >= 0`` the
shifted matrix ``H - sigma M`` is symmetric positive definite, so it is factored once per solve by
a sparse Cholesky (cholespy; scipy's ``splu`` is the fallback and the benchmark baseline). When
ARPACK does not converge, or the factorization fails, the solve is retried once with a documented
regularisation (sigma ten times further from the spectrum, larger Krylov space, more iterations);
if that fails too a :class:`SpectralError` says so.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


class SpectralError(RuntimeError):
    """The eigen-solver failed even after regularisation."""


def _cholespy_inverse(A: sp.spmatrix):
    from cholespy import CholeskySolverD, MatrixType

    A = sp.coo_matrix(A)
    n = A.shape[0]
    solver = CholeskySolverD(
        n,
        A.row.astype(np.int32),
        A.col.astype(np.int32),
        A.data.astype(np.float64),
        MatrixType.COO,
    )

    def solve(b):
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.empty_like(b)
        solver.solve(b, x)
        return x

    return sla.LinearOperator((n, n), matvec=solve, matmat=solve, dtype=np.float64)


def _splu_inverse(A: sp.spmatrix):
    lu = sla.splu(sp.csc_matrix(A))
    return sla.LinearOperator(A.shape, matvec=lu.solve, matmat=lu.solve, dtype=np.float64)


FACTORIZATIONS = {"cholespy": _cholespy_inverse, "splu": _splu_inverse}


def default_sigma(mass: np.ndarray) -> float:
    """Shift below the spectrum: ``-1 / total mass`` (eigenvalues scale as 1 / area)."""
    return -1.0 / float(np.sum(mass))


def _solve_once(Hff, mff, k, sigma, tol, factorization, ncv, maxiter, v0):
    A = (Hff - sigma * sp.diags(mff)).tocsc()
    OPinv = FACTORIZATIONS[factorization](A)
    evals, evecs = sla.eigsh(
        Hff, k=k, M=sp.diags(mff).tocsc(), sigma=sigma, which="LM", OPinv=OPinv,
        tol=tol, ncv=ncv, maxiter=maxiter, v0=v0,
    )
    if not np.all(np.isfinite(evals)):
        raise SpectralError("non-finite eigenvalues")
    return evals, evecs


def eigs_free(Hff, mff, k, sigma=None, tol=1e-8, factorization="cholespy", v0=None):
    """Eigenpairs of the reduced system (free vertices only); see :func:`generalized_eigs`."""
    nf = Hff.shape[0]
    if k >= nf:
        raise SpectralError(f"asked for {k} eigenpairs but only {nf} free vertices")
    if sigma is None:
        sigma = default_sigma(mff)
    ncv = min(nf, max(2 * k + 1, 20))
    try:
        evals, evecs = _solve_once(Hff, mff, k, sigma, tol, factorization, ncv, None, v0)
    except (sla.ArpackNoConvergence, sla.ArpackError, RuntimeError, ValueError) as first:
        try:
            evals, evecs = _solve_once(
                Hff, mff, k, 10.0 * sigma, tol, factorization, min(nf, max(4 * k, 40)), nf * 20, None
            )
        except Exception as second:
            raise SpectralError(
                f"eigen-solve failed ({first!r}), and again with sigma={10 * sigma:.3g} ({second!r})"
            ) from second
    order = np.argsort(evals)
    return evals[order], evecs[:, order]


def generalized_eigs(
    W: sp.spmatrix,
    mass: np.ndarray,
    k: int,
    pinned: np.ndarray | None = None,
    potential: np.ndarray | None = None,
    sigma: float | None = None,
    tol: float = 1e-8,
    factorization: str = "cholespy",
):
    """k smallest eigenpairs of ``(W + diag(mass * potential)) phi = lambda diag(mass) phi``.

    Args:
        W: (n, n) symmetric PSD stiffness.
        mass: (n,) positive diagonal mass (zero allowed only on pinned vertices).
        k: number of pairs.
        pinned: (n,) bool, vertices with homogeneous Dirichlet condition (phi = 0 there).
            Vertices with zero mass are always pinned.
        potential: (n,) v >= 0, or None for v = 0.
        sigma: shift (default :func:`default_sigma`).

    Returns:
        evals (k,) ascending, evecs (n, k) mass-orthonormal, zero on pinned vertices.
    """
    n = W.shape[0]
    mass = np.asarray(mass, dtype=np.float64)
    pin = mass <= 0
    if pinned is not None:
        pin = pin | np.asarray(pinned, dtype=bool)
    free = np.flatnonzero(~pin)
    H = sp.csr_matrix(W)
    if potential is not None:
        potential = np.asarray(potential, dtype=np.float64)
        if potential.shape != (n,):
            raise ValueError(f"potential has shape {potential.shape}, expected ({n},)")
        H = H + sp.diags(mass * potential)
    Hff = H[free][:, free]
    evals, evecs_f = eigs_free(Hff, mass[free], k, sigma, tol, factorization)
    evecs = np.zeros((n, k))
    evecs[free] = evecs_f
    return evals, evecs


class HamiltonianSolver:
    """Precomputed solver for many Hamiltonians ``W + diag(mass * v)`` on one mesh.

    The free-vertex restriction of ``W`` and of the mass is done once; each :meth:`solve` adds the
    potential, factors and runs shift-invert ARPACK. The shift is fixed from the first solve's
    scale so that repeated solves behave alike.

    Args:
        W: (n, n) stiffness; mass: (n,) diagonal mass (regular ``A`` or scale-invariant ``A~``).
        k: number of eigenpairs per solve.
        pinned: (n,) bool Dirichlet vertices (the full shape's boundary in the paper's setting).
        tol: ARPACK relative tolerance (1e-6 is ample for the alignment's cost).
    """

    def __init__(self, W, mass, k: int, pinned=None, tol: float = 1e-6, factorization: str = "cholespy"):
        n = W.shape[0]
        self.n, self.k, self.tol, self.factorization = n, k, tol, factorization
        self.mass = np.asarray(mass, dtype=np.float64)
        pin = self.mass <= 0
        if pinned is not None:
            pin = pin | np.asarray(pinned, dtype=bool)
        self.pinned = pin
        self.free = np.flatnonzero(~pin)
        self.Wff = sp.csr_matrix(W)[self.free][:, self.free].tocsr()
        self.mff = self.mass[self.free]
        self.sigma = default_sigma(self.mff)
        self.n_solves = 0

    def solve(self, v: np.ndarray):
        """Eigenpairs for potential ``v`` (n,) >= 0: evals (k,), evecs (n, k), mass-orthonormal."""
        v = np.asarray(v, dtype=np.float64)
        if v.shape != (self.n,):
            raise ValueError(f"potential has shape {v.shape}, expected ({self.n},)")
        Hff = self.Wff + sp.diags(self.mff * v[self.free])
        evals, evecs_f = eigs_free(Hff, self.mff, self.k, self.sigma, self.tol, self.factorization)
        self.n_solves += 1
        evecs = np.zeros((self.n, self.k))
        evecs[self.free] = evecs_f
        return evals, evecs


def hamiltonian_spectrum(W, mass, v, k: int, pinned=None, tol: float = 1e-8):
    """One-shot :class:`HamiltonianSolver` solve: evals (k,), evecs (n, k)."""
    return generalized_eigs(W, mass, k, pinned=pinned, potential=v, tol=tol)
