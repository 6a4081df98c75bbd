"""Dual-Hamiltonian spectral alignment: find the region of a full shape that a partial shape is.

Paper §5.1. Given the partial shape's Dirichlet spectra ``mu`` (LBO) and ``mu~`` (SI-LBO), find a
potential ``v`` on the full shape whose Hamiltonians' spectra match them:

    cost(x) = sum_i (lambda_i(v) - mu_i)^2 / mu_i^2  +  sum_i (lambda~_i(v~) - mu~_i)^2 / mu~_i^2

with ``lambda(v)`` the eigenvalues of ``(W + A diag(v)) phi = lambda A phi`` and ``lambda~(v~)`` those of
``(W + A~ diag(v~)) phi = lambda~ A~ phi`` (Dirichlet on the full shape's boundary).

How the potential enters the SI Hamiltonian, and why. ``W`` is the same for both metrics (the 2D
Dirichlet energy is conformally invariant); each metric has its own area element, ``A`` or
``A~ = s A``. A potential is a function on the surface, and its energy ``int v phi^2 dA`` is measured
with the metric's own area element, so the SI Hamiltonian is ``W + A~ diag(v~)``: ``v~`` is in SI
eigenvalue units. Both potentials come from *one* variable ``x`` (one region):

    v = c * mu_k * (tanh(x) + 1),     v~ = c * mu~_k * (tanh(x) + 1),

each with the height of its own metric. A potential well confines the first k eigenfunctions of a
metric when its wall is well above that metric's k-th eigenvalue; ``mu~_k`` is typically 5-10x
``mu_k`` on SHREC'16 (the SI mass is not the regular mass), so a single height ``c * mu_k`` would
leave the SI eigenfunctions unconfined (``tests/test_align.py`` checks both are confined with the
per-metric heights and that the SI ones leak with the LBO height). Where ``x`` is very negative both
potentials vanish (inside the region), where it is very positive both are ``2 c mu_k`` resp.
``2 c mu~_k`` (outside).

Pipeline of :func:`refine`: decimate the full shape to a working resolution, compute the partial's
targets, start from a mask (``x = x_in`` inside, ``x_out`` outside) or from the multi-start set,
minimise the cost (trust-region, L-BFGS or Adam), map the saturated potential
``u = (tanh(x) + 1) / 2`` back to full resolution, threshold it and clean the mask up.

The multi-start search without an initial mask is :mod:`mmpartial.multistart`; the command
``mmpartial refine`` is :mod:`mmpartial.commands.refine`.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so
import torch

from .align_settings import MODES, OPTIMIZERS, RefineConfig  # noqa: F401  (part of align's API)
from .cache import operator_bundle
from .decimate import decimate
from .graph import adjacency, components, dilate, erode
from .graph import boundary_band as _boundary_band  # align's boundary_band takes a Mesh
from .hamiltonian import HamiltonianEigs, HamiltonianSpectrum
from .mesh import Mesh
from .operators import face_areas, lumped_mass


# ----------------------------------------------------------------------------- shapes and targets

@dataclass
class WorkShape:
    """The full shape at working resolution: its operators and the maps to the original."""

    mesh: Mesh
    bundle: object
    decimation: object | None  # mmpartial.decimate.Decimation, None at full resolution
    full: Mesh

    def mask_to_work(self, mask: np.ndarray) -> np.ndarray:
        return mask.copy() if self.decimation is None else self.decimation.mask_to_coarse(mask)

    def values_to_work(self, values: np.ndarray) -> np.ndarray:
        """(n_full,) values on the original vertices -> (n_work,) (barycentric interpolation)."""
        return values.copy() if self.decimation is None else self.decimation.to_fine.interpolate(values)

    def values_to_full(self, values: np.ndarray) -> np.ndarray:
        return values.copy() if self.decimation is None else self.decimation.to_coarse.interpolate(values)


def work_shape(full: Mesh, n_work: int | None, alpha: float = 0.33, eps: float = 1e-8,
               curvature_smoothing: float = 0.0) -> WorkShape:
    """Decimate ``full`` to ``n_work`` vertices (None or >= n: keep it) and build its operators."""
    if n_work is None or n_work >= full.n_vertices:
        return WorkShape(full, operator_bundle(full, alpha, eps, curvature_smoothing=curvature_smoothing), None, full)
    dec = decimate(full, n_vertices=n_work)
    return WorkShape(dec.coarse, operator_bundle(dec.coarse, alpha, eps, curvature_smoothing=curvature_smoothing),
                     dec, full)


def total_area(bundle) -> float:
    return float(bundle.mass.sum())


def partial_targets(partial: Mesh, counts: dict, full_work: WorkShape | None = None,
                    partial_work: str = "density", alpha: float = 0.33, eps: float = 1e-8,
                    curvature_smoothing: float = 0.0):
    """Targets of the alignment: ``({metric: (k,) Dirichlet eigenvalues}, mesh used, its bundle)``.

    With ``partial_work="density"`` and a decimated ``full_work``, the partial is first decimated to
    the working shape's vertex density (vertices per unit area), so that target and Hamiltonian
    spectra are computed at the same resolution.
    """
    mesh = partial
    if partial_work == "density" and full_work is not None and full_work.decimation is not None:

        density = full_work.mesh.n_vertices / face_areas(full_work.mesh.V, full_work.mesh.F).sum()
        target = int(round(density * face_areas(partial.V, partial.F).sum()))
        if target < partial.n_vertices:
            mesh = decimate(partial, n_vertices=max(target, 4 * max(counts.values()))).coarse
    b = operator_bundle(mesh, alpha, eps, curvature_smoothing=curvature_smoothing)
    return {m: b.spectrum(k, m, "dirichlet")[0].copy() for m, k in counts.items()}, mesh, b


# ----------------------------------------------------------------------------- the module

class DualSpectralAlignment(torch.nn.Module):
    """Cost eq. (18)-(19) as a torch module with the unconstrained variable ``x`` (n,) as parameter.

    Args:
        bundle: OperatorBundle of the (working) full shape.
        targets: {metric: (k_m,) target eigenvalues}; metrics "lbo" and/or "si".
        c: height factor; eig_tol: ARPACK tolerance; x0: (n,) initial x (default zeros).
    The potential of metric m is ``c * mu_k^m * (tanh x + 1)`` (see the module docstring).
    """

    def __init__(self, bundle, targets: dict, c: float = 10.0, eig_tol: float = 1e-6, x0=None,
                 dtype=torch.float64, device=None, area: float | None = None, area_weight: float = 0.0):
        super().__init__()
        self.area_weight = float(area_weight)
        self.area = area
        self.prior_weight, self.prior_u = 0.0, None  # set_prior
        if self.area_weight > 0 and not (area and area > 0):
            raise ValueError("area_weight > 0 needs the partial's area")
        self.register_buffer("mass", torch.tensor(bundle.mass, dtype=dtype, device=device))
        n = bundle.n
        self.metrics = [m for m in ("lbo", "si") if m in targets]
        if not self.metrics:
            raise ValueError("targets must hold 'lbo' and/or 'si' eigenvalues")
        self.c = float(c)
        self.solvers = {}
        for m in self.metrics:
            mu = np.asarray(targets[m], dtype=np.float64)
            if mu.ndim != 1 or not np.all(mu > 0):
                raise ValueError(f"{m} targets must be a positive 1D array, got {mu}")
            self.register_buffer(f"mu_{m}", torch.tensor(mu, dtype=dtype, device=device))
            self.solvers[m] = HamiltonianEigs(bundle.W, bundle.metric_mass(m), mu.size,
                                              pinned=bundle.boundary, tol=eig_tol)
        x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=np.float64)
        if x0.shape != (n,):
            raise ValueError(f"x0 has shape {x0.shape}, expected ({n},)")
        self.x = torch.nn.Parameter(torch.tensor(x0, dtype=dtype, device=device))
        self.last = {}

    def mu(self, metric: str) -> torch.Tensor:
        return getattr(self, f"mu_{metric}")

    def height(self, metric: str) -> float:
        return self.c * float(self.mu(metric)[-1])

    def potential(self, metric: str, x: torch.Tensor | None = None) -> torch.Tensor:
        """(n,) potential of ``metric``: ``c mu_k (tanh x + 1)``."""
        x = self.x if x is None else x
        return self.height(metric) * (torch.tanh(x) + 1.0)

    def forward(self, x: torch.Tensor | None = None) -> torch.Tensor:
        cost = 0.0
        for m in self.metrics:
            lam = HamiltonianSpectrum.apply(self.potential(m, x), self.solvers[m], False)
            mu = self.mu(m)
            self.last[m] = lam.detach()
            cost = cost + torch.sum((lam - mu) ** 2 / mu ** 2)
        if self.area_weight > 0:
            x = self.x if x is None else x
            region_area = torch.sum(self.mass * 0.5 * (1.0 - torch.tanh(x)))
            cost = cost + self.area_weight * (region_area / self.area - 1.0) ** 2
        if self.prior_weight > 0:
            x = self.x if x is None else x
            u = 0.5 * (torch.tanh(x) + 1.0)
            cost = cost + self.prior_weight * torch.sum(self.mass * (u - self.prior_u) ** 2) / torch.sum(self.mass)
        return cost

    def set_prior(self, u0: np.ndarray, weight: float) -> None:
        """Add ``weight * mean_A (u - u0)^2`` to the cost: u0 (n,) in [0, 1] the saturated potential
        to stay near (``1 - p`` for a network probability ``p``; 0 inside the region)."""
        u0 = np.asarray(u0, dtype=np.float64)
        if u0.shape != tuple(self.x.shape):
            raise ValueError(f"prior has shape {u0.shape}, expected {tuple(self.x.shape)}")
        self.prior_u = torch.tensor(np.clip(u0, 0.0, 1.0), dtype=self.x.dtype, device=self.x.device)
        self.prior_weight = float(weight)

    def forget(self) -> None:
        """Drop every solver's warm start (:meth:`mmpartial.spectra.HamiltonianSolver.forget`)."""
        for s in self.solvers.values():
            s.forget()

    def eigen_seconds(self) -> float:
        return sum(s.seconds for s in self.solvers.values())

    def n_solves(self) -> int:
        return sum(s.n_solves for s in self.solvers.values())

    def value_and_grad(self, x_np: np.ndarray):
        """(cost, dcost/dx) at x (numpy (n,)), for scipy optimisers."""
        x = torch.tensor(x_np, dtype=self.x.dtype, device=self.x.device, requires_grad=True)
        cost = self.forward(x)
        (g,) = torch.autograd.grad(cost, x)
        return float(cost.detach()), g.detach().cpu().numpy().astype(np.float64)


# ----------------------------------------------------------------------------- optimisers

class _Budget(Exception):
    pass


@dataclass
class OptResult:
    x: np.ndarray
    cost: float
    n_iter: int
    n_eval: int
    seconds: float
    eigen_seconds: float
    history: list = field(default_factory=list)


def _stalled(history, window, rtol) -> bool:
    """True when the best cost fell by less than ``rtol`` (relative) over the last ``window`` iterations."""
    if window is None or len(history) <= window:
        return False
    return history[-window - 1] - history[-1] <= rtol * abs(history[-1])


def optimize(module: DualSpectralAlignment, x0: np.ndarray, method: str = "lbfgs", max_iter: int = 150,
             max_seconds: float = 60.0, gtol: float = 1e-7, adam_lr: float = 0.1, free=None,
             stall_window: int | None = None, stall_rtol: float = 1e-3) -> OptResult:
    """Minimise the module's cost from ``x0``; returns the best x seen (within the caps).

    ``free`` (n,) bool: only these entries of x move (the gradient is zero elsewhere); None: all.
    ``stall_window`` / ``stall_rtol``: stop early when the best cost stalls (see :func:`_stalled`).
    """

    t0 = time.perf_counter()
    e0 = module.eigen_seconds()
    best = {"cost": np.inf, "x": np.asarray(x0, dtype=np.float64).copy()}
    n_eval = [0]
    history = []

    def fg(x):
        if time.perf_counter() - t0 > max_seconds:
            raise _Budget()
        f, g = module.value_and_grad(x)
        if free is not None:
            g[~free] = 0.0
        n_eval[0] += 1
        if f < best["cost"]:
            best.update(cost=f, x=x.copy())
        return f, g

    n_iter = 0
    if method == "adam":
        best_so_far = []
        x = torch.nn.Parameter(torch.tensor(x0, dtype=module.x.dtype, device=module.x.device))
        opt = torch.optim.Adam([x], lr=adam_lr)
        try:
            for n_iter in range(1, max_iter + 1):
                opt.zero_grad()
                f, g = fg(x.detach().cpu().numpy())
                x.grad = torch.tensor(g, dtype=x.dtype, device=x.device)
                opt.step()
                history.append(f)
                best_so_far.append(best["cost"])
                if np.linalg.norm(g) < gtol or _stalled(best_so_far, stall_window, stall_rtol):
                    break
        except _Budget:
            pass
    else:
        last_g = {}

        def fun(x):
            f, g = fg(x)
            last_g["x"], last_g["g"] = x.copy(), g
            return f, g

        def hessp(x, p):
            # finite difference of the analytic gradient along p
            if "x" not in last_g or not np.array_equal(last_g["x"], x):
                fun(x)
            g0 = last_g["g"]
            pn = np.linalg.norm(p)
            if pn == 0:
                return np.zeros_like(p)
            h = 1e-4 / pn
            _, g1 = fg(x + h * p)
            return (g1 - g0) / h

        def cb(*args):
            history.append(best["cost"])
            if _stalled(history, stall_window, stall_rtol):
                raise StopIteration

        kw = {}
        if method == "lbfgs":
            kw = dict(method="L-BFGS-B", options={"maxiter": max_iter, "gtol": gtol, "ftol": 1e-10,
                                                   "maxcor": 20})
        else:
            kw = dict(method=method, hessp=hessp, options={"maxiter": max_iter, "gtol": gtol})
        try:
            res = so.minimize(fun, np.asarray(x0, dtype=np.float64), jac=True, callback=cb, **kw)
            n_iter = int(getattr(res, "nit", len(history)))
        except _Budget:
            n_iter = len(history)
    return OptResult(x=best["x"], cost=float(best["cost"]), n_iter=n_iter, n_eval=n_eval[0],
                     seconds=time.perf_counter() - t0, eigen_seconds=module.eigen_seconds() - e0,
                     history=history)


# ----------------------------------------------------------------------------- potential -> mask

def saturation(x: np.ndarray) -> np.ndarray:
    """u = (tanh x + 1) / 2 in [0, 1]: 0 deep inside the region, 1 far outside."""
    return 0.5 * (np.tanh(x) + 1.0)


def mask_from_x(x: np.ndarray, threshold: float = 0.5) -> np.ndarray:
    """The rule: vertex i is in the region when ``u_i < threshold``."""
    return saturation(x) < threshold


def x_from_mask(mask: np.ndarray, x_in: float = -2.0, x_out: float = 1.0, soft: np.ndarray | None = None) -> np.ndarray:
    """Initial x: ``x_in`` on the mask, ``x_out`` off it (or a blend by ``soft`` in [0, 1], 1 = in)."""
    m = np.asarray(mask, dtype=np.float64) if soft is None else np.clip(soft, 0, 1)
    return x_out + (x_in - x_out) * m


def cleanup_mask(mask: np.ndarray, F: np.ndarray, mass: np.ndarray, min_component: float = 0.1,
                 rings: int = 0) -> np.ndarray:
    """Remove small components, fill small holes, then grow (rings > 0) or shrink (< 0) by rings.

    mask (n,) bool; F (m, 3); mass (n,) vertex areas. Components of the mask with area below
    ``min_component`` times the largest one's are dropped; components of the complement below
    ``min_component`` times the largest complement component are filled. The largest component is
    always kept, so a non-empty mask stays non-empty.
    """
    mask = np.asarray(mask, dtype=bool).copy()
    adj = adjacency(F, mask.size)
    for keep_value in (True, False):
        sel = np.flatnonzero(mask == keep_value)
        if sel.size == 0:
            continue
        lab = components(adj, mask == keep_value)[sel]
        n_c = int(lab.max()) + 1
        if n_c > 1:
            area = np.bincount(lab, weights=mass[sel], minlength=n_c)
            small = area < min_component * area.max()
            mask[sel[small[lab]]] = not keep_value
    return dilate(mask, adj, rings) if rings > 0 else erode(mask, adj, -int(rings))


# ----------------------------------------------------------------------------- refinement

@dataclass
class RefineResult:
    """mask (n_full,) bool on the full shape; x (n_work,) final variable on the working mesh;
    u_full (n_full,) saturated potential mapped to full resolution; cost; timing; per-start info."""

    mask: np.ndarray
    x: np.ndarray
    u_full: np.ndarray
    cost: float
    seconds: float
    eigen_seconds: float
    n_iter: int
    n_eval: int
    starts: list = field(default_factory=list)
    config: dict = field(default_factory=dict)
    init_mask_cost: float | None = None
    mask_cost: float | None = None
    kept_init: bool = False
    gt_mask_cost: float | None = None


class Refiner:
    """Everything that is computed once per (partial, full) pair; :meth:`run` optimises from x0."""

    def __init__(self, partial: Mesh, full: Mesh, config: RefineConfig | None = None, work: WorkShape | None = None):
        self.cfg = config or RefineConfig()
        t0 = time.perf_counter()
        c = self.cfg
        self.work = work if work is not None else work_shape(full, c.n_work, c.alpha, c.eps, c.curvature_smoothing)
        self.targets, self.partial_work, self.partial_bundle = partial_targets(
            partial, c.metric_counts(), self.work, c.partial_work, c.alpha, c.eps, c.curvature_smoothing)

        self.partial_area = float(face_areas(partial.V, partial.F).sum())
        self.module = DualSpectralAlignment(self.work.bundle, self.targets, self.cfg.c, self.cfg.eig_tol,
                                            area=self.partial_area, area_weight=self.cfg.area_weight)
        self.setup_seconds = time.perf_counter() - t0
        self.full_mass = None
        self._stages = None

    def stage_modules(self) -> list:
        """The cost of each stage of ``k_schedule`` (the first ``k_s`` targets per metric, the final
        module's area term and prior), then :attr:`module` itself (all ``k``)."""
        c = self.cfg
        if self._stages is None:
            self._stages = []
            for k_s in c.k_schedule or ():
                targets = {m: t[: k_s * (t.size // c.k)] for m, t in self.targets.items()}
                module = DualSpectralAlignment(self.work.bundle, targets, c.c, c.eig_tol, area=self.partial_area,
                                               area_weight=c.area_weight)
                self._stages.append(module)
        for module in self._stages:
            module.prior_weight, module.prior_u = self.module.prior_weight, self.module.prior_u
        return [*self._stages, self.module]

    def optimise(self, x0: np.ndarray, max_iter: int | None = None, free=None) -> OptResult:
        """Minimise the cost from ``x0``: one run, or one per stage of ``k_schedule`` (each from the
        best x of the stage before; iterations, evaluations and seconds summed, the last stage's cost)."""
        c = self.cfg
        runs = []
        x = x0
        for module in self.stage_modules():
            runs.append(optimize(module, x, c.optimizer, max_iter or c.max_iter, c.max_seconds, c.gtol, c.adam_lr,
                                 free, c.stall_window, c.stall_rtol))
            x = runs[-1].x
        if len(runs) == 1:
            return runs[0]
        last = runs[-1]
        return dataclasses.replace(last, n_iter=sum(r.n_iter for r in runs), n_eval=sum(r.n_eval for r in runs),
                                   seconds=sum(r.seconds for r in runs),
                                   eigen_seconds=sum(r.eigen_seconds for r in runs))

    def band(self, work_mask: np.ndarray) -> np.ndarray | None:
        """(n_work,) bool: working vertices within ``band * sqrt(partial area)`` (edge-path length) of
        the boundary of ``work_mask``; None when the band is off."""
        if self.cfg.band is None:
            return None
        return boundary_band(self.work.mesh, work_mask, self.cfg.band * np.sqrt(self.partial_area))

    def to_mask(self, x: np.ndarray, threshold: float | None = None, min_component: float | None = None,
                rings: int | None = None):
        """(mask (n_full,), u_full (n_full,)) from a working-resolution x."""
        c = self.cfg
        u_full = self.work.values_to_full(saturation(x))
        if self.full_mass is None:

            self.full_mass = lumped_mass(self.work.full.V, self.work.full.F)
        raw = u_full < (c.threshold if threshold is None else threshold)
        mask = cleanup_mask(raw, self.work.full.F, self.full_mass,
                            c.min_component if min_component is None else min_component,
                            c.rings if rings is None else rings)
        return mask, u_full

    def mask_cost(self, mask: np.ndarray) -> float:
        """Cost of a binary mask (n_full,) on the full shape as a step potential on the working mesh:
        0 inside, the full height ``2 c mu_k`` outside (x = -/+ 8, so the spectrum is the region's
        Dirichlet spectrum; inf for an empty mask). Comparable between masks."""
        mask = np.asarray(mask, dtype=bool)
        if not mask.any():
            return float("inf")
        return self.work_mask_cost(self.work.mask_to_work(mask))

    def work_mask_cost(self, work_mask: np.ndarray) -> float:
        """:meth:`mask_cost` of a mask (n_work,) bool on the working shape."""
        if not np.any(work_mask):
            return float("inf")
        x = x_from_mask(np.asarray(work_mask, dtype=bool), -8.0, 8.0)
        with torch.no_grad():
            return float(self.module(torch.tensor(x, dtype=self.module.x.dtype)))

    def run(self, x0: np.ndarray, free=None) -> RefineResult:
        t0 = time.perf_counter()
        res = self.optimise(x0, free=free)
        mask, u_full = self.to_mask(res.x)
        return RefineResult(mask=mask, x=res.x, u_full=u_full, cost=res.cost,
                            seconds=time.perf_counter() - t0 + self.setup_seconds,
                            eigen_seconds=res.eigen_seconds, n_iter=res.n_iter, n_eval=res.n_eval,
                            config=dataclasses.asdict(self.cfg))


def refine(partial: Mesh, full: Mesh, init_mask: np.ndarray, config: RefineConfig | None = None,
           gt_mask: np.ndarray | None = None, prob: np.ndarray | None = None) -> RefineResult:
    """Refine an initial mask (n_full,) bool on ``full`` into the region that ``partial`` is.

    The mask is moved to the working resolution, x starts at ``x_in`` on it and ``x_out`` off it
    (``start="probability"``: a blend by ``prob``). ``prob`` (n_full,) in [0, 1]: the network's
    probability, for ``start="probability"`` and the prior (``prior_weight``). ``gt_mask`` (n_full,)
    bool, for evaluation only: its cost is reported as ``gt_mask_cost`` and never used by the
    refinement.
    """
    init_mask = np.asarray(init_mask, dtype=bool)
    if init_mask.shape != (full.n_vertices,):
        raise ValueError(f"init mask has shape {init_mask.shape}, expected ({full.n_vertices},) "
                         f"(one entry per vertex of {full.name})")
    if not init_mask.any():
        raise ValueError("init mask is empty")
    r = Refiner(partial, full, config)
    work_mask = r.work.mask_to_work(init_mask)
    soft = None
    if r.cfg.start == "probability" or r.cfg.prior_weight > 0:
        if prob is None or np.shape(prob) != (full.n_vertices,):
            raise ValueError(f"start={r.cfg.start!r} / prior_weight={r.cfg.prior_weight} need the network's "
                             f"probability, one per vertex of {full.name}")
        soft = np.clip(r.work.values_to_work(np.asarray(prob, dtype=np.float64)), 0.0, 1.0)
    x0 = x_from_mask(work_mask, r.cfg.x_in, r.cfg.x_out, soft=soft if r.cfg.start == "probability" else None)
    if r.cfg.prior_weight > 0:
        r.module.set_prior(1.0 - soft, r.cfg.prior_weight)
    free = r.band(work_mask)
    if free is not None:
        # frozen means decided: fully inside (potential ~0) or fully outside (the whole barrier)
        x0[~free] = np.where(work_mask[~free], -BAND_SATURATION, BAND_SATURATION)
    res = r.run(x0, free=free)
    res.init_mask_cost, res.mask_cost = r.mask_cost(init_mask), r.mask_cost(res.mask)
    if gt_mask is not None:
        res.gt_mask_cost = r.mask_cost(gt_mask)
    if r.cfg.safeguard and not res.mask_cost < res.init_mask_cost:
        res.mask, res.kept_init = init_mask.copy(), True
    return res


# ----------------------------------------------------------------------------- trust band

BAND_SATURATION = 3.0  # |x| of the frozen potential outside the band: u = 0.0025 inside, 0.9975 outside


def boundary_band(mesh: Mesh, mask: np.ndarray, width: float) -> np.ndarray:
    """(n,) bool: vertices within ``width`` (edge-path length, mesh units) of the boundary of
    ``mask`` (n,) bool, i.e. of the vertices with a neighbour on the other side
    (:func:`mmpartial.graph.boundary_band` on the mesh's arrays)."""
    return _boundary_band(mesh.V, mesh.F, mask, width)
