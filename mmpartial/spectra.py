"""Generalized sparse eigen-solvers for Laplacians and Hamiltonians.

Solves ``(W + diag(mass * v)) phi = lambda diag(mass) phi`` for the k smallest pairs with
``phi^T diag(mass) phi = I`` (mass-orthonormal), sorted ascending. Pinned vertices (homogeneous
Dirichlet boundary, and unreferenced vertices, whose mass is zero) are removed from the system and
re-embedded as zeros in the eigenvectors.

Method (the fastest correct one in ``bench/hamiltonian_solve.py``, see docs/foundation.md):
ARPACK (scipy ``eigsh``) on a spectral transformation around a shift ``sigma`` below the spectrum.
Every eigenvalue is at least ``min(v)`` (W is positive semi-definite), so
``sigma = min(0, min v) - 1 / total mass`` makes ``H - sigma M`` symmetric positive definite.

* ``factorization="ldl"`` (the default of :class:`HamiltonianSolver`): the symmetric standard-form
  operator ``M^1/2 (H - sigma M)^-1 M^1/2`` (one solve per ARPACK step, no mass products), with a
  sparse LDL^T (qdldl) whose fill-reducing ordering and symbolic analysis are computed once per
  sparsity pattern (:class:`LDLFactor`); each solve only refactors numerically. The
  missed-eigenpair check counts the eigenvalues below the largest found one exactly, by the
  inertia (Sylvester) of one more LDL^T of ``H - tau M``. With a guess of the spectrum (the
  previous solve's), the shift may be placed inside the wanted range and the k eigenvalues
  nearest to it found by a Lanczos iteration written here (fewer steps than ARPACK below the
  spectrum); that result is used only when the inertia count certifies it as the k smallest.
* ``"cholespy"`` (the default of :func:`generalized_eigs`): ARPACK's generalized shift-invert mode
  with a cholespy/CHOLMOD Cholesky of ``H - sigma M``, ordering recomputed every solve.
* ``"splu"``: the same with scipy's LU (what ``eigsh`` uses by default; the benchmark baseline).

Skipped eigenvalues: ARPACK can return a later eigenvalue instead of a copy of an exactly
multiple one (a sphere's 2l + 1); with ``check=True`` (default) a deflated restart with the same
factorization finds and merges such pairs (:func:`_recover_missed`); with ``"ldl"`` the restart runs
only when the inertia count says that an eigenvalue is missing (or the count is unreliable).

Failure handling: when ARPACK does not converge, the factorization fails (matrix not positive
definite, e.g. a user-given shift inside the spectrum) or the result is not finite, the solve is
retried once with a *regularised* set-up: the shift moved to ten times the safe distance below
the spectrum, the LU factorization (which does not need definiteness), a Krylov space twice as
large and ``20 n`` iterations. A :class:`SpectralWarning` says that this happened; if the retry
fails too a :class:`SpectralError` says what failed both times.
"""
from __future__ import annotations

import contextlib
import os
import warnings

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


# BLAS threads during eigen-solves (ARPACK's dense steps are small; on the shared 2-core benchmark
# machine OPENBLAS_NUM_THREADS=1 was 2-10x faster than OpenBLAS's default threads,
# bench/results/spectral.json "threads").
# 0 leaves the BLAS thread count alone. Override with $MMPARTIAL_BLAS_THREADS.
BLAS_THREADS = int(os.environ.get("MMPARTIAL_BLAS_THREADS", "1"))
_CONTROLLER = []


def blas_threads_limit():
    """Context manager limiting BLAS threads to :data:`BLAS_THREADS` (no-op without threadpoolctl)."""
    if BLAS_THREADS <= 0:
        return contextlib.nullcontext()
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController

            _CONTROLLER.append(ThreadpoolController())
        except ImportError:
            _CONTROLLER.append(None)
    ctl = _CONTROLLER[0]
    return contextlib.nullcontext() if ctl is None else ctl.limit(limits=BLAS_THREADS, user_api="blas")


class SpectralError(RuntimeError):
    """The eigen-solver failed even after regularisation."""


class SpectralWarning(UserWarning):
    """The first eigen-solve failed and the regularised retry was used."""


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


class LDLFactor:
    """Sparse LDL^T (qdldl) of symmetric matrices with one fixed pattern: ``A``'s plus the diagonal.

    qdldl's fill-reducing ordering (AMD) and symbolic analysis run once per *slot* (the first
    :meth:`factor` call of that slot); later calls only refactor numerically. Off-diagonal entries
    are those of ``A``; :meth:`factor` takes the diagonal. For a Hamiltonian ``W + diag(M v)`` only
    the diagonal of ``H - sigma M`` changes between solves, so ``A = W`` (restricted to free vertices).
    No pivoting: stable for positive definite matrices; for indefinite ones (the inertia count) the
    signs of ``D`` are used only when its pivots are well away from zero.
    """

    def __init__(self, A: sp.spmatrix):
        A = sp.csc_matrix(A)
        n = A.shape[0]
        U = (sp.triu(A, k=1, format="csc") + sp.eye(n, format="csc")).tocsc()
        U.sum_duplicates()
        U.sort_indices()
        self.n = n
        self.indices, self.indptr = U.indices, U.indptr
        self.offdiag = U.data.copy()
        self.center_hits = self.center_misses = 0  # centred fast path (HamiltonianSolver "ldl_v0")
        self.off = (A - sp.diags(A.diagonal())).tocsr()  # for residuals of the factored matrices
        self.offdiag_abs_rowsum = np.asarray(abs(self.off).sum(axis=1)).ravel()  # for |A|_inf bounds
        self.diagpos = U.indptr[1:] - 1  # sorted upper CSC: the diagonal closes each column
        if not np.array_equal(U.indices[self.diagpos], np.arange(n)):
            raise SpectralError("could not locate the diagonal of the LDL pattern")
        self._solvers = {}

    def __getstate__(self):
        """Pickles without the qdldl Solvers (they cannot be pickled): a copy sent to another process
        (joblib) redoes each slot's analysis once, on its first :meth:`factor`."""
        state = self.__dict__.copy()
        state["_solvers"] = {}
        return state

    def factor(self, diag: np.ndarray, slot: str = "main"):
        """qdldl Solver of the pattern with diagonal ``diag`` (n,); one Solver (analysis) per slot."""
        import qdldl

        data = self.offdiag.copy()
        data[self.diagpos] = diag
        U = sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))
        solver = self._solvers.get(slot)
        if solver is None:
            solver = self._solvers[slot] = qdldl.Solver(U, upper=True)
        else:
            solver.update(U, upper=True)
        return solver


def _pivots(solver) -> np.ndarray:
    return np.asarray(solver.factors()[1], dtype=np.float64)


class _StandardForm(sla.LinearOperator):
    """``S = M^1/2 (H - sigma M)^-1 M^1/2`` from an LDL^T of ``H - sigma M`` (symmetric, SPD)."""

    def __init__(self, solver, sq):
        super().__init__(np.float64, (sq.size, sq.size))
        self.solver, self.sq = solver, sq

    def _matvec(self, y):
        return self.sq * self.solver.solve(self.sq * np.ravel(y))


def _ldl_solve_once(Hff, mff, k, sigma, tol, ncv, maxiter, v0, check, ldl, center=None):
    """Standard-form ARPACK with a (pattern-reusing) LDL^T; inertia-based missed-eigenpair check.

    With ``center`` (and ``check``) the centred fast path :func:`_ldl_center_solve` is tried first;
    whenever it cannot certify its result the solve proceeds below the spectrum as without it.
    """
    ldl = LDLFactor(Hff) if ldl is None else ldl
    hdiag = Hff.diagonal()
    sq = np.sqrt(mff)
    if center is not None and check:
        out = ldl_center_attempt(ldl, hdiag, mff, k, sigma, center, tol, v0)
        if out is not None:
            return out
    with blas_threads_limit():
        solver = ldl.factor(hdiag - sigma * mff)
        S = _StandardForm(solver, sq)
        mu, Y = sla.eigsh(S, k=k, which="LA", tol=tol, ncv=ncv, maxiter=maxiter, v0=sq * v0)
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(Y))):
            raise SpectralError("non-finite eigenpairs")
        if np.any(mu <= 0):
            raise SpectralError("H - sigma M is not positive definite (non-positive Ritz values)")
        evals, evecs = sigma + 1.0 / mu, Y / sq[:, None]
        order = np.argsort(evals)
        evals, evecs = evals[order], evecs[:, order]
        if not check:
            d = _pivots(solver)
            if not np.all(d > 0):
                raise SpectralError("H - sigma M is not positive definite (LDL pivots)")
            return evals, evecs
        missed = _inertia_missed(ldl, hdiag, mff, evals, sigma, tol)
        if missed is False:
            return evals, evecs
        if missed and not np.all(_pivots(solver) > 0):
            raise SpectralError("H - sigma M is not positive definite (LDL pivots)")
        OPinv = sla.LinearOperator(Hff.shape, matvec=solver.solve, dtype=np.float64)
        return _recover_missed(mff, evals, evecs, OPinv, sigma, tol, detected=bool(missed))


_EPS23 = np.finfo(np.float64).eps ** (2.0 / 3.0)


def _lanczos_extreme(op, n, k, tol, v0, m_max=None, check_every=1, first_check=16):
    """The k eigenpairs of largest ``|mu|`` of a symmetric operator; None if not converged.

    Lanczos without restarts, fully reorthogonalised: the three-term recurrence, then one classical
    Gram-Schmidt pass over the whole basis (Golub & Van Loan's "complete reorthogonalization"; a
    second full pass changed no eigenvalue beyond 1e-11 relative and cost 7-9 % of a solve at 10k
    vertices, bench/hamiltonian_solve.py), tested every ``check_every`` steps from step
    ``k + first_check`` on (k = 20 needed about 40) with ARPACK's criterion (Ritz estimate
    ``|beta_m s_mi| <= tol max(|mu_i|, eps^(2/3))``). Testing from step k + 12 on, every third step,
    once declared convergence before a wanted eigenvalue had appeared (the inertia count then
    rejected the result and the solve was redone below the spectrum); from k + 16 on, every step,
    did not, on the SHREC'16 null shapes horse, wolf, centaur, michael and victoria (not the bench's
    shapes), at 1.5k vertices and at full resolution, both metrics. ``m_max`` (default ``3k + 20``)
    steps at most; a breakdown (invariant subspace) also returns None: the caller then uses ARPACK.
    """
    from scipy.linalg import lapack

    m_max = min(n, 3 * k + 20 if m_max is None else m_max)
    nv = float(np.linalg.norm(v0))
    if not np.isfinite(nv) or nv == 0 or m_max <= k:
        return None
    Q = np.empty((m_max + 1, n))
    alpha, beta = np.empty(m_max), np.empty(m_max)
    Q[0] = v0 / nv
    for j in range(m_max):
        w = op(Q[j])
        a = float(np.dot(Q[j], w))  # the three-term recurrence first ...
        w -= a * Q[j]
        if j:
            w -= beta[j - 1] * Q[j - 1]
        Qj = Q[: j + 1]
        h = Qj @ w  # ... then one full Gram-Schmidt pass against the whole basis
        w -= h @ Qj
        alpha[j] = a + h[j]
        b = float(np.linalg.norm(w))
        beta[j] = b
        m = j + 1
        if not np.isfinite(b):
            return None
        if (m >= k + first_check and (m - k - first_check) % check_every == 0) or m == m_max:
            theta, s, info = lapack.dstev(alpha[:m], beta[: m - 1], compute_v=1)
            if info != 0:
                return None
            idx = np.argsort(np.abs(theta))[m - k:]
            if np.all(np.abs(b * s[m - 1, idx]) <= tol * np.maximum(np.abs(theta[idx]), _EPS23)):
                return theta[idx], (s[:, idx].T @ Q[:m]).T
        if b <= 1e3 * np.finfo(np.float64).eps * float(np.max(np.abs(alpha[:m]))):
            return None
        Q[m] = w / b
    return None


CENTER_BACKWARD_ERROR = 1e-10  # largest accepted normwise backward error of the indefinite LDL^T solve


def ldl_center_attempt(ldl, hdiag, mff, k, sigma, center, tol, v0):
    """:func:`_ldl_center_solve` for ``H = ldl's off-diagonal + diag(hdiag)``, counted in ``ldl``.

    Needs no assembled ``H``: the caller (:class:`HamiltonianSolver`) builds one only when this
    returns None and the solve proceeds below the spectrum.
    """
    try:
        with blas_threads_limit():
            out = _ldl_center_solve(ldl, hdiag, mff, np.sqrt(mff), k, sigma, center, tol, v0)
    except (RuntimeError, ValueError):  # e.g. an exactly zero pivot: solve below the spectrum instead
        out = None
    if out is None:
        ldl.center_misses += 1
    else:
        ldl.center_hits += 1
    return out


def _ldl_center_solve(ldl, hdiag, mff, sq, k, sigma, center, tol, v0):
    """Shift-invert around ``center`` inside the wanted range, certified by inertia; None if not.

    ``S = M^1/2 (H - center M)^-1 M^1/2`` is indefinite; its k eigenvalues of largest ``|mu|``
    (:func:`_lanczos_extreme`, ARPACK's criterion; ARPACK's ``which="LM"`` gave the same) are the
    k eigenvalues nearest ``center``. They are the k smallest when ``center`` lies below the middle
    of ``lambda_1`` and ``lambda_{k+1}`` (the caller puts it at 0.4 of the way from the previous
    solve's ``lambda_1`` to its ``lambda_k``), which needs about 40 instead of 54 steps.
    Accepted only if (1) the unpivoted LDL^T of the indefinite ``H - center M`` solves a fixed
    random system with normwise backward error below :data:`CENTER_BACKWARD_ERROR`, (2) the
    Lanczos iteration converges to finite pairs, and (3) the inertia count of :func:`_inertia_missed` proves that no
    eigenvalue below the largest found one (minus the merge threshold) is missing, i.e. that the
    result is the k smallest. Otherwise None: the caller solves below the spectrum.
    """
    A_diag = hdiag - center * mff
    solver = ldl.factor(A_diag, slot="main")
    b = _default_v0(mff.size)
    x = solver.solve(b)
    r = ldl.off @ x + A_diag * x - b
    anorm = float(np.max(ldl.offdiag_abs_rowsum + np.abs(A_diag)))  # |H - center M|_inf
    if not (np.all(np.isfinite(x))
            and np.linalg.norm(r, np.inf) <= CENTER_BACKWARD_ERROR * (anorm * np.linalg.norm(x, np.inf)
                                                                      + np.linalg.norm(b, np.inf))):
        return None
    out = _lanczos_extreme(_StandardForm(solver, sq)._matvec, mff.size, k, tol, sq * v0)
    if out is None:
        return None
    mu, Y = out
    if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(Y))) or np.any(mu == 0):
        return None
    evals, evecs = center + 1.0 / mu, Y / sq[:, None]
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    if _inertia_missed(ldl, hdiag, mff, evals, sigma, tol) is not False:
        return None
    return evals, evecs


INERTIA_MIN_PIVOT = 1e-10  # relative to the largest |pivot|: smaller ones make the sign count unreliable


def _inertia_missed(ldl, hdiag, mff, evals, sigma, tol):
    """Whether eigenvalues below ``tau = lambda_max - 10 tol scale`` were missed (Sylvester's inertia).

    The number of negative pivots of an LDL^T of ``H - tau M`` is the number of eigenvalues below
    ``tau``; more than the found ones below ``tau`` means some were skipped (the same threshold as
    the merge in :func:`_recover_missed`). Returns None when the count is unreliable (failed or
    near-singular factorization): the caller then searches as without inertia.
    """
    scale = max(abs(evals[-1]), abs(sigma))
    tau = evals[-1] - 10 * tol * scale
    try:
        d = _pivots(ldl.factor(hdiag - tau * mff, slot="inertia"))
    except (RuntimeError, ValueError):
        return None
    if not np.all(np.isfinite(d)):
        return None
    dmax = float(np.max(np.abs(d)))
    if dmax == 0 or float(np.min(np.abs(d))) < INERTIA_MIN_PIVOT * dmax:
        return None
    return int(np.sum(d < 0)) > int(np.sum(evals < tau))


def default_sigma(mass: np.ndarray) -> float:
    """Shift below the spectrum of ``W phi = lambda M phi``: ``-1 / total mass`` (1 / L^2).

    Eigenvalues scale as 1 / area, so this is a fixed fraction of the spectrum's scale.
    """
    return -1.0 / float(np.sum(mass))


def safe_sigma(mass: np.ndarray, potential: np.ndarray | None = None) -> float:
    """A shift with ``H - sigma M`` positive definite for ``H = W + diag(mass * potential)``.

    Every eigenvalue is >= ``min(potential)`` since W is PSD, hence
    ``sigma = min(0, min potential) - 1 / total mass``.
    """
    vmin = 0.0 if potential is None or np.size(potential) == 0 else min(0.0, float(np.min(potential)))
    return vmin + default_sigma(mass)


def _solve_once(Hff, mff, k, sigma, tol, factorization, ncv, maxiter, v0, check=False, ldl=None, center=None):
    if factorization == "ldl":
        return _ldl_solve_once(Hff, mff, k, sigma, tol, ncv, maxiter, v0, check, ldl, center)
    A = (Hff - sigma * sp.diags(mff)).tocsc()
    with blas_threads_limit():
        OPinv = FACTORIZATIONS[factorization](A)
        evals, evecs = sla.eigsh(
            Hff, k=k, M=sp.diags(mff).tocsc(), sigma=sigma, which="LM", OPinv=OPinv,
            tol=tol, ncv=ncv, maxiter=maxiter, v0=v0,
        )
        if not (np.all(np.isfinite(evals)) and np.all(np.isfinite(evecs))):
            raise SpectralError("non-finite eigenpairs")
        if check:
            evals, evecs = _recover_missed(mff, evals, evecs, OPinv, sigma, tol)
    return evals, evecs


DETECT_TOL = 1e-4  # relative tolerance of the quick search for a skipped eigenvalue


def _recover_missed(mff, evals, evecs, OPinv, sigma, tol, p=6, max_rounds=20, detected=False):
    """Find eigenpairs that ARPACK skipped and merge them in (keeping the k smallest).

    A single-vector Krylov method finds copies of an exactly multiple eigenvalue only through
    rounding, so on symmetric shapes (a sphere: multiplicity 2l + 1) it can return a later
    eigenvalue instead of a copy. Deflated restart: with ``Y = M^1/2 X`` (orthonormal), the
    symmetric shift-invert operator ``S = M^1/2 (H - sigma M)^-1 M^1/2`` restricted to the
    complement of ``Y`` is searched (same factorization): first loosely (tolerance
    :data:`DETECT_TOL`) for its largest eigenvalue ``mu``; only if ``lambda = sigma + 1 / mu`` lies
    below the largest found eigenvalue, accurately for its ``p`` largest, which are merged in.
    Repeats until nothing is found. ``detected=True`` (an exact inertia count already found a
    missing eigenvalue) skips the loose search of the first round.
    """
    nf, k = evecs.shape
    p = min(p, nf - k - 1)
    if p < 1:
        return evals, evecs
    sq = np.sqrt(mff)
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    for rnd in range(max_rounds):
        Y = evecs * sq[:, None]

        def matvec(y, Y=Y):
            y = np.ravel(y)
            y = y - Y @ (Y.T @ y)
            z = sq * OPinv.matvec(sq * y)
            return z - Y @ (Y.T @ z)

        S = sla.LinearOperator((nf, nf), matvec=matvec, dtype=np.float64)
        if not (detected and rnd == 0):
            # a cheap, loose search first: most solves have nothing to recover
            mu = sla.eigsh(S, k=1, which="LA", tol=DETECT_TOL, ncv=min(nf, 8), return_eigenvectors=False,
                           v0=_default_v0(nf))
            # the loose estimate errs by about DETECT_TOL * (lambda - sigma): search accurately
            # whenever it falls below the largest found eigenvalue plus that error band
            band = 2 * DETECT_TOL * (evals[-1] - sigma)
            if not np.any(sigma + 1.0 / mu[mu > 0] < evals[-1] + band):
                return evals, evecs
        mu, Z = sla.eigsh(S, k=p, which="LA", tol=tol, ncv=min(nf, max(2 * p + 1, 20)), v0=_default_v0(nf))
        ok = mu > 0
        lam = sigma + 1.0 / mu[ok]
        scale = max(abs(evals[-1]), abs(sigma))
        new = lam < evals[-1] - 10 * tol * scale
        if not new.any():
            return evals, evecs
        X_new = Z[:, ok][:, new] / sq[:, None]
        evals = np.concatenate([evals, lam[new]])
        evecs = np.hstack([evecs, X_new])
        order = np.argsort(evals)[:k]
        evals, evecs = evals[order], evecs[:, order]
    return evals, evecs


def _check_inputs(Hff, mff, k):
    nf = Hff.shape[0]
    if Hff.shape != (nf, nf) or mff.shape != (nf,):
        raise SpectralError(f"operator has shape {Hff.shape} but mass has shape {mff.shape}")
    if k < 1:
        raise SpectralError(f"asked for {k} eigenpairs")
    if k >= nf:
        raise SpectralError(f"asked for {k} eigenpairs but only {nf} free vertices")
    if not np.all(np.isfinite(mff)) or np.any(mff <= 0):
        raise SpectralError("mass must be finite and positive on free vertices")
    data = Hff.data if sp.issparse(Hff) else np.asarray(Hff)
    if not np.all(np.isfinite(data)):
        raise SpectralError("operator has NaN/inf entries")


def _default_v0(n: int) -> np.ndarray:
    # ARPACK's own start vector comes from a per-process random stream: results would depend on the
    # solves run before (e.g. on whether the operator cache was warm)
    return np.random.default_rng(0).uniform(0.5, 1.5, n)


def eigs_free(Hff, mff, k, sigma=None, tol=1e-8, factorization="cholespy", v0=None, ncv=None, maxiter=None,
              check=True, ldl=None, center=None):
    """Eigenpairs of the reduced system (free vertices only); see :func:`generalized_eigs`.

    Args:
        Hff: (nf, nf) sparse symmetric operator on free vertices; mff: (nf,) positive mass.
        k: number of pairs; sigma: shift (default :func:`default_sigma`, valid for v >= 0).
        tol: ARPACK relative tolerance; factorization: ``"cholespy"``, ``"splu"`` or ``"ldl"``.
        v0: (nf,) ARPACK start vector (default: a fixed-seed random vector, so that a result does
            not depend on how many solves the process ran before); ncv, maxiter: ARPACK settings
            (defaults: ``max(2k+1, 20)``, ARPACK's own).
        check: recover eigenpairs ARPACK skipped (copies of multiple eigenvalues), see
            :func:`_recover_missed`.
        ldl: with ``factorization="ldl"``, an :class:`LDLFactor` whose pattern is that of ``Hff``
            (its analysis is reused); default: a new one.
        center: with ``factorization="ldl"`` and ``check``, first try a shift inside the wanted
            range (:func:`_ldl_center_solve`; a guess from a previous, similar solve), accepted only
            when the inertia count certifies the result; else the solve proceeds as without it.

    Returns:
        evals (k,) ascending, evecs (nf, k) mass-orthonormal.

    Raises:
        SpectralError: bad input, or failure of both the solve and its regularised retry.
    """
    mff = np.asarray(mff, dtype=np.float64)
    _check_inputs(Hff, mff, k)
    nf = Hff.shape[0]
    if sigma is None:
        sigma = default_sigma(mff)
    if ncv is None:
        ncv = max(2 * k + 1, 20)
    ncv = min(nf, ncv)
    if v0 is None:
        v0 = _default_v0(nf)
    try:
        evals, evecs = _solve_once(Hff, mff, k, sigma, tol, factorization, ncv, maxiter, v0, check, ldl, center)
    except (sla.ArpackNoConvergence, sla.ArpackError, RuntimeError, ValueError) as first:
        base = default_sigma(mff)
        sigma_r = min(sigma, 0.0) + 10.0 * base
        warnings.warn(
            f"eigen-solve failed ({first!r}); retrying with sigma={sigma_r:.3g}, LU factorization, "
            f"ncv={min(nf, 2 * ncv)}, maxiter={20 * nf}",
            SpectralWarning,
            stacklevel=2,
        )
        try:
            evals, evecs = _solve_once(Hff, mff, k, sigma_r, tol, "splu", min(nf, 2 * ncv), 20 * nf, _default_v0(nf), check)
        except Exception as second:
            raise SpectralError(
                f"eigen-solve failed ({first!r}), and again after regularisation "
                f"(sigma={sigma_r:.3g}, LU) ({second!r})"
            ) from second
    order = np.argsort(evals)
    return evals[order], evecs[:, order]


def _pinned_and_free(mass: np.ndarray, pinned) -> tuple[np.ndarray, np.ndarray]:
    n = mass.shape[0]
    pin = mass <= 0
    if pinned is not None:
        pinned = np.asarray(pinned, dtype=bool)
        if pinned.shape != (n,):
            raise ValueError(f"pinned has shape {pinned.shape}, expected ({n},)")
        pin = pin | pinned
    return pin, np.flatnonzero(~pin)


def generalized_eigs(
    W: sp.spmatrix,
    mass: np.ndarray,
    k: int,
    pinned: np.ndarray | None = None,
    potential: np.ndarray | None = None,
    sigma: float | None = None,
    tol: float = 1e-8,
    factorization: str = "cholespy",
    check: bool = True,
):
    """k smallest eigenpairs of ``(W + diag(mass * potential)) phi = lambda diag(mass) phi``.

    Args:
        W: (n, n) symmetric PSD stiffness.
        mass: (n,) positive diagonal mass (zero allowed only on pinned vertices).
        k: number of pairs.
        pinned: (n,) bool, vertices with homogeneous Dirichlet condition (phi = 0 there).
            Vertices with zero mass are always pinned.
        potential: (n,) v (units of lambda, 1/L^2), or None for v = 0.
        sigma: shift (default :func:`safe_sigma`).
        check: recover eigenpairs ARPACK skipped (copies of exactly multiple eigenvalues).

    Returns:
        evals (k,) ascending, evecs (n, k) mass-orthonormal, zero on pinned vertices.
    """
    n = W.shape[0]
    mass = np.asarray(mass, dtype=np.float64)
    if mass.shape != (n,):
        raise ValueError(f"mass has shape {mass.shape}, expected ({n},)")
    _, free = _pinned_and_free(mass, pinned)
    H = sp.csr_matrix(W)
    if potential is not None:
        potential = np.asarray(potential, dtype=np.float64)
        if potential.shape != (n,):
            raise ValueError(f"potential has shape {potential.shape}, expected ({n},)")
        H = H + sp.diags(mass * potential)
    Hff = H[free][:, free]
    if sigma is None:
        sigma = safe_sigma(mass[free], None if potential is None else potential[free])
    evals, evecs_f = eigs_free(Hff, mass[free], k, sigma, tol, factorization, check=check)
    evecs = np.zeros((n, k))
    evecs[free] = evecs_f
    return evals, evecs


# "ldl_v0": shift at this fraction of the way from the previous lambda_1 to lambda_k (below the
# middle, so that lambda_1 stays nearer than lambda_{k+1}: 0.5 failed the certificate on 2 of 11
# solves of a moving step at 10k vertices, 0.4 on none)
CENTER_FRACTION = 0.4

SOLVER_STRATEGIES = ("ldl_v0", "ldl", "cholespy", "splu", "cholespy_v0", "lobpcg")


class HamiltonianSolver:
    """Precomputed solver for many Hamiltonians ``W + diag(mass * v)`` on one mesh.

    The free-vertex restriction of ``W`` and of the mass is done once; each :meth:`solve` adds the
    potential and solves. Strategies (per-solve time relative to scipy's own shift-invert ``eigsh``
    with splu, measured in the same run; ``bench/results/hamiltonian_solve.json`` for ``ldl*``,
    ``bench/results/spectral.json`` for the others):

    * ``"ldl_v0"`` (default): standard-form shift-invert ARPACK (``M^1/2 (H - sigma M)^-1 M^1/2``,
      no mass products) with a qdldl LDL^T whose ordering and symbolic analysis are done once in
      the constructor (only the diagonal changes between solves: numeric refactorisation only),
      ARPACK started from the sum of the previous solve's eigenvectors, and the missed-eigenpair
      check by an exact inertia count (one more numeric LDL^T). From the second solve on (with
      ``check``) the shift is first put inside the wanted range, 0.4 of the way from the previous
      lambda_1 to lambda_k, solved by a fully reorthogonalised Lanczos iteration (about 40
      instead of 54 steps), and that result is kept only when the inertia count certifies it
      (:func:`_ldl_center_solve`). 3.29x faster than the baseline at 1.5k vertices, 3.22x at 10k
      (geometric means over 3 SHREC'16 shapes and both metrics, check included; worst case 2.99x;
      docs/foundation.md).
    * ``"ldl_v0"`` with ``check=False``: no inertia count, hence no centred shift (2.57x / 2.23x).
    * ``"ldl"``: the same with the fixed-seed start vector every solve.
    * ``"cholespy"``: generalized shift-invert ARPACK, cholespy Cholesky of ``H - sigma M``
      (ordering and all) per solve (0.77x, both without ``check``, bench/results/spectral.json).
    * ``"splu"``: the same with scipy's LU (0.98x).
    * ``"cholespy_v0"`` (0.70x without ``check``, 0.80x with it): as ``"cholespy"``, ARPACK
      started from the sum of the previous solve's eigenvectors.
    * ``"lobpcg"``: scipy LOBPCG warm-started from the previous eigenvectors, preconditioned by the
      Cholesky factor of the current ``H - sigma M``; accepted only when every relative residual is
      below ``10 tol``, else the solve falls back to ``"cholespy"`` (1.56x: slower).

    Args:
        W: (n, n) stiffness; mass: (n,) diagonal mass (regular ``A`` or scale-invariant ``A~``).
        k: number of eigenpairs per solve.
        pinned: (n,) bool Dirichlet vertices (the full shape's boundary in the paper's setting).
        tol: ARPACK relative tolerance (1e-6 is ample for the alignment's cost).
        factorization: the strategy, one of :data:`SOLVER_STRATEGIES`.
        check: after each ARPACK solve, recover eigenpairs it skipped (copies of exactly multiple
            eigenvalues, e.g. on symmetric synthetic shapes); ``False`` is faster and safe when
            the spectrum has no exact multiplicities (see docs/foundation.md).
    """

    def __init__(self, W, mass, k: int, pinned=None, tol: float = 1e-6, factorization: str = "ldl_v0",
                 check: bool = True):
        self.check = bool(check)
        if factorization not in SOLVER_STRATEGIES:
            raise ValueError(f"factorization must be one of {SOLVER_STRATEGIES}, got {factorization!r}")
        n = W.shape[0]
        self.n, self.k, self.tol, self.factorization = n, int(k), tol, factorization
        self.mass = np.asarray(mass, dtype=np.float64)
        if self.mass.shape != (n,):
            raise ValueError(f"mass has shape {self.mass.shape}, expected ({n},)")
        self.pinned, self.free = _pinned_and_free(self.mass, pinned)
        if self.k >= self.free.size:
            raise SpectralError(f"asked for {k} eigenpairs but only {self.free.size} free vertices")
        self.Wff = sp.csr_matrix(W)[self.free][:, self.free].tocsr()
        self.mff = self.mass[self.free]
        self._wdiag = self.Wff.diagonal()
        self.sigma = default_sigma(self.mff)
        self.n_solves = 0
        self._prev = None
        # ordering + symbolic analysis once (qdldl AMD); each solve refactors numerically only
        self._ldl = LDLFactor(self.Wff) if factorization.startswith("ldl") else None

    def forget(self) -> None:
        """Drop the warm start: the next solve starts from the fixed default vector, as the first
        did, so that a result does not depend on which solves ran before it."""
        self._prev = None

    def solve(self, v: np.ndarray):
        """Eigenpairs for potential ``v`` (n,): evals (k,), evecs (n, k), mass-orthonormal."""
        v = np.asarray(v, dtype=np.float64)
        if v.shape != (self.n,):
            raise ValueError(f"potential has shape {v.shape}, expected ({self.n},)")
        if not np.all(np.isfinite(v)):
            raise ValueError("potential has NaN/inf entries")
        vf = v[self.free]
        sigma = safe_sigma(self.mff, vf)
        strat = self.factorization
        warm = strat in ("cholespy_v0", "ldl_v0") and self._prev is not None
        v0 = self._prev[1].sum(axis=1) if warm else None
        out = None
        if warm and strat == "ldl_v0" and self.check:  # the centred fast path, without assembling H
            lam = self._prev[0]
            center = float(lam[0] + CENTER_FRACTION * (lam[-1] - lam[0]))
            out = ldl_center_attempt(self._ldl, self._wdiag + self.mff * vf, self.mff, self.k, sigma, center,
                                     self.tol, v0)
        if out is not None:
            evals, evecs_f = out
        elif strat == "lobpcg" and self._prev is not None:
            evals, evecs_f = self._lobpcg(self.Wff + sp.diags(self.mff * vf), sigma)
        else:
            fac = {"splu": "splu", "ldl": "ldl", "ldl_v0": "ldl"}.get(strat, "cholespy")
            evals, evecs_f = eigs_free(self.Wff + sp.diags(self.mff * vf), self.mff, self.k, sigma, self.tol, fac,
                                       v0=v0, check=self.check, ldl=self._ldl)
        if strat in ("lobpcg", "cholespy_v0", "ldl_v0"):
            self._prev = (evals, evecs_f)
        self.n_solves += 1
        evecs = np.zeros((self.n, self.k))
        evecs[self.free] = evecs_f
        return evals, evecs

    def _lobpcg(self, Hff, sigma):
        M = sp.diags(self.mff).tocsr()
        try:
            prec = _cholespy_inverse((Hff - sigma * M).tocsc())
            lam = max(float(np.abs(self._prev[0]).max()), -default_sigma(self.mff))
            tol_2norm = 10 * self.tol * lam * np.sqrt(self.mff.mean())
            with warnings.catch_warnings(), blas_threads_limit():
                warnings.simplefilter("ignore")
                evals, X = sla.lobpcg(
                    Hff, self._prev[1], B=M, M=prec, largest=False, tol=tol_2norm, maxiter=50
                )
            # residual in the M^-1 norm relative to the eigenvalue (X is M-orthonormal)
            res = Hff @ X - (M @ X) * evals
            rel = np.sqrt((res**2 / self.mff[:, None]).sum(axis=0))
            scale = np.maximum(np.abs(evals), -default_sigma(self.mff))
            ok = bool(np.all(np.isfinite(evals)) and np.all(rel <= 10 * self.tol * scale))
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            ok = False
        if not ok:
            return eigs_free(Hff, self.mff, self.k, sigma, self.tol, "cholespy")
        order = np.argsort(evals)
        return evals[order], X[:, order]
