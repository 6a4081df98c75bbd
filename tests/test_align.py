"""DualSpectralAlignment and the refinement pipeline on small synthetic shapes."""

import numpy as np
import pytest
import torch

from mmpartial.align import (
    DualSpectralAlignment, RefineConfig, Refiner, cleanup_mask, mask_from_x, optimize, refine, saturation,
    x_from_mask,
)
from mmpartial.cache import operator_bundle
from mmpartial.graph import adjacency
from mmpartial.multistart import multistart
from mmpartial.operators import lumped_mass
from mmpartial.primitives import grid


def iou(a, b, m):
    return float((m * (a & b)).sum() / (m * (a | b)).sum())


def shrink(F, mask, rings):
    adj = adjacency(F, mask.size)
    for _ in range(rings):
        mask = mask & ~((adj @ (~mask).astype(float)) > 0)
    return mask


def grow(F, mask, rings):
    adj = adjacency(F, mask.size)
    for _ in range(rings):
        mask = mask | ((adj @ mask.astype(float)) > 0)
    return mask


def outside_energy(evecs, mass, region):
    """Per eigenfunction: fraction of its M-norm outside the region."""
    return ((mass[:, None] * evecs ** 2)[~region]).sum(axis=0)


def test_both_metrics_are_confined_with_per_metric_heights(pair):
    full, partial, region = pair
    b = operator_bundle(full)
    pb = operator_bundle(partial)
    k = 8
    targets = {m: pb.spectrum(k, m)[0] for m in ("lbo", "si")}
    assert targets["si"][-1] > 3 * targets["lbo"][-1], "the SI spectrum lives on a larger scale here"
    ratio = targets["si"][-1] / targets["lbo"][-1]
    # a low wall (c = 3: 2c = 6 < ratio) makes the difference plain; with c = 10 the LBO height
    # would still be above mu~_k here, but then the SI wall is only 20 / ratio times mu~_k
    c = 3.0
    assert 2 * c < ratio
    mod = DualSpectralAlignment(b, targets, c=c)
    x = torch.tensor(np.where(region, -4.0, 4.0))
    mod(x)
    leaks = {}
    for m in ("lbo", "si"):
        leaks[m] = outside_energy(mod.solvers[m].last_evecs, b.metric_mass(m), region)
        assert leaks[m].max() < 0.1, (m, leaks[m])
        assert mod.last[m][-1] < 2 * mod.height(m)  # every eigenvalue below its wall
    # the pitfall: the SI Hamiltonian with the LBO height does not confine the SI eigenfunctions
    from mmpartial.hamiltonian import HamiltonianEigs

    wrong = HamiltonianEigs(b.W, b.mass_si, k, pinned=b.boundary)
    lam, ev = wrong.solve(mod.potential("lbo", x).numpy())
    assert lam[-1] > 2 * mod.height("lbo")  # the top SI eigenvalues are above the wall
    assert outside_energy(ev, b.mass_si, region).max() > 2 * leaks["si"].max()


def test_cost_is_zero_on_own_spectrum_and_gradient_matches_fd(pair):
    full, _, region = pair
    b = operator_bundle(full)
    mod0 = DualSpectralAlignment(b, {"lbo": np.ones(4), "si": np.ones(4)}, c=10.0)
    x = np.where(region, -3.0, 2.0) + 0.1 * np.sin(np.arange(b.n))
    # targets = the Hamiltonians' own eigenvalues at x (the heights depend on mu_k, so iterate)
    targets = {"lbo": np.ones(4), "si": np.ones(4)}
    for _ in range(30):
        mod = DualSpectralAlignment(b, targets, c=10.0)
        mod(torch.tensor(x))
        targets = {m: mod.last[m].numpy() for m in mod.metrics}
    mod = DualSpectralAlignment(b, targets, c=10.0, eig_tol=1e-12)
    f, g = mod.value_and_grad(x)
    assert f < 1e-8
    mod2 = DualSpectralAlignment(b, {m: t * 1.1 for m, t in targets.items()}, c=10.0, eig_tol=1e-12)
    f, g = mod2.value_and_grad(x)
    d = np.random.default_rng(0).normal(size=b.n)
    h = 1e-6
    fd = (mod2.value_and_grad(x + h * d)[0] - mod2.value_and_grad(x - h * d)[0]) / (2 * h)
    assert g @ d == pytest.approx(fd, rel=1e-4)
    del mod0


@pytest.mark.parametrize("method", ["lbfgs", "trust-krylov", "adam"])
def test_optimisers_reduce_the_cost(pair, method):
    full, partial, region = pair
    cfg = RefineConfig(k=6, n_work=None, optimizer=method, max_iter=15)
    r = Refiner(partial, full, cfg)
    x0 = x_from_mask(shrink(full.F, region, 2), cfg.x_in, cfg.x_out)
    f0, _ = r.module.value_and_grad(x0)
    res = optimize(r.module, x0, method, max_iter=15, max_seconds=30)
    assert res.cost < 0.5 * f0
    assert res.eigen_seconds > 0 and res.n_eval > 0


def test_refinement_improves_corrupted_masks(pair):
    full, partial, region = pair
    mass = lumped_mass(full.V, full.F)
    cfg = RefineConfig(k=8, n_work=None, max_iter=60)
    for init in (shrink(full.F, region, 2), grow(full.F, region, 2)):
        res = refine(partial, full, init, cfg)
        assert iou(res.mask, region, mass) > iou(init, region, mass) + 0.02
        assert res.mask.shape == (full.n_vertices,)


def test_working_resolution_maps_back(pair):
    full, partial, region = pair
    mass = lumped_mass(full.V, full.F)
    cfg = RefineConfig(k=6, n_work=250, max_iter=40)
    res = refine(partial, full, shrink(full.F, region, 1), cfg)
    assert res.x.shape == (250,) or abs(res.x.shape[0] - 250) < 10
    assert res.mask.shape == (full.n_vertices,)
    assert iou(res.mask, region, mass) > 0.6


def test_mask_rule_and_init_roundtrip():
    mask = np.array([True, False, True, False])
    x = x_from_mask(mask, -2.0, 1.0)
    np.testing.assert_array_equal(mask_from_x(x, 0.5), mask)
    assert np.all(saturation(np.array([-50.0, 50.0])) == np.array([0.0, 1.0]))


def test_cleanup_mask_components_holes_and_rings():
    V, F = grid(10, 10)
    n = len(V)
    mass = lumped_mass(V, F)
    ij = np.stack(np.meshgrid(np.arange(11), np.arange(11), indexing="ij"), -1).reshape(-1, 2)
    big = (ij[:, 0] <= 5)
    speck = (ij[:, 0] == 9) & (ij[:, 1] == 9)
    hole = (ij[:, 0] == 2) & (ij[:, 1] == 5)
    mask = (big & ~hole) | speck
    out = cleanup_mask(mask, F, mass, min_component=0.1)
    assert not out[speck].any() and out[hole].all()
    np.testing.assert_array_equal(out, big)
    grown = cleanup_mask(big, F, mass, min_component=0.1, rings=1)
    assert grown.sum() > big.sum() and grown[big].all()
    shrunk = cleanup_mask(big, F, mass, min_component=0.1, rings=-1)
    assert shrunk.sum() < big.sum() and big[shrunk].all()
    assert n == mask.size


def test_config_yaml_and_validation(tmp_path):
    from mmpartial.settings import load

    cfg = load(RefineConfig)
    assert cfg.mode == "dual" and cfg.c == 10.0
    p = tmp_path / "bad.yaml"
    p.write_text("nonsense: 3\n")
    with pytest.raises(ValueError, match="unknown"):
        load(RefineConfig, p)
    with pytest.raises(ValueError, match="mode"):
        RefineConfig(mode="xyz")
    assert RefineConfig(mode="lbo", k=5).metric_counts() == {"lbo": 10}


def test_refine_rejects_bad_masks(pair):
    full, partial, _ = pair
    with pytest.raises(ValueError, match="shape"):
        refine(partial, full, np.ones(3, bool))
    with pytest.raises(ValueError, match="empty"):
        refine(partial, full, np.zeros(full.n_vertices, bool))


def test_multistart_smoke(pair):
    full, partial, region = pair
    cfg = RefineConfig(k=5, n_work=None, search="balls", n_centres=2, widths=(1.0,), screen_iter=2, n_keep=2,
                       ms_max_iter=5)
    res = multistart(partial, full, cfg)
    assert res.mask.shape == (full.n_vertices,) and res.mask.any()
    assert len(res.starts) == 2 and sum(d["chosen"] for d in res.starts) == 1
    assert all(np.isfinite(d["shot"]) for d in res.starts)


def test_cli_refine(pair, tmp_path):
    from mmpartial.cli import main
    from mmpartial.io import write_mesh

    full, partial, region = pair
    fp, pp = tmp_path / "full.off", tmp_path / "partial.off"
    write_mesh(fp, full.V, full.F)
    write_mesh(pp, partial.V, partial.F)
    init = tmp_path / "init.npy"
    np.save(init, shrink(full.F, region, 1))
    out = tmp_path / "mask.npy"
    rc = main(["refine", str(pp), str(fp), "--init-mask", str(init), "--out", str(out),
               "--set", "k=5", "--set", "n_work=null", "--set", "max_iter=10", "--json"])
    assert rc == 0
    mask = np.load(out)
    assert mask.shape == (full.n_vertices,) and mask.dtype == bool
    bad = tmp_path / "bad.npy"
    np.save(bad, np.ones(5, bool))
    assert main(["refine", str(pp), str(fp), "--init-mask", str(bad), "--out", str(out)]) == 2


@pytest.mark.slow
def test_multistart_parallel_matches_serial(pair):
    full, partial, _ = pair
    kw = dict(k=5, n_work=None, search="balls", n_centres=2, widths=(1.0,), screen_iter=2, n_keep=2, ms_max_iter=5)
    serial = multistart(partial, full, RefineConfig(**kw, n_jobs=1))
    parallel = multistart(partial, full, RefineConfig(**kw, n_jobs=2))
    assert [d["start"] for d in serial.starts] == [d["start"] for d in parallel.starts]
    np.testing.assert_allclose([d["cost"] for d in serial.starts], [d["cost"] for d in parallel.starts], rtol=1e-4)


def test_stall_rule_stops_once_the_cost_stops_falling(pair):
    from mmpartial.align import _stalled

    assert not _stalled([3.0, 2.0, 1.0], 5, 1e-3)  # not enough iterations yet
    assert _stalled([1.0, 1.0, 1.0, 1.0], 3, 1e-3) and not _stalled([4.0, 3.0, 2.0, 1.0], 3, 1e-3)
    full, partial, region = pair
    cfg = RefineConfig(k=6, n_work=None, max_iter=60)
    r = Refiner(partial, full, cfg)
    x0 = x_from_mask(shrink(full.F, region, 2), cfg.x_in, cfg.x_out)
    capped = optimize(r.module, x0, "lbfgs", max_iter=60, max_seconds=60)
    stopped = optimize(r.module, x0, "lbfgs", max_iter=60, max_seconds=60, stall_window=3, stall_rtol=0.05)
    assert stopped.n_iter < capped.n_iter
    h = stopped.history
    assert h[-4] - h[-1] <= 0.05 * abs(h[-1])  # it stopped because the rule held
    with pytest.raises(ValueError, match="stall_window"):
        RefineConfig(stall_window=0)


def test_full_search_keeps_every_start_to_convergence():
    from mmpartial.multistart import full_search, n_starts

    cfg = full_search(RefineConfig(n_centres=3, widths=(0.5,)))
    assert n_starts(cfg) == 3 * 1 * 2 + 1 == cfg.n_keep
    assert cfg.screen_iter == cfg.max_iter and cfg.ms_max_iter == 1


def test_k_schedule_stages_truncate_the_targets_and_chain_their_starts(pair):
    """A spectral continuation: each stage's cost is the first k_s targets per metric, the last stage the
    plain refinement's own module, and it starts where the stage before ended."""
    full, partial, region = pair
    mass = lumped_mass(full.V, full.F)
    cfg = RefineConfig(k=8, n_work=None, max_iter=40, k_schedule=(3, 5))
    r = Refiner(partial, full, cfg)
    stages = r.stage_modules()
    assert [int(m.mu("lbo").numel()) for m in stages] == [3, 5, 8] and stages[-1] is r.module
    for m in stages[:-1]:
        assert torch.equal(m.mu("si"), r.module.mu("si")[: m.mu("si").numel()])
    x0 = x_from_mask(shrink(full.F, region, 2), cfg.x_in, cfg.x_out)
    first = optimize(stages[0], x0, "lbfgs", max_iter=40, max_seconds=60, stall_window=cfg.stall_window)
    res = r.optimise(x0)
    assert res.n_iter > first.n_iter  # the later stages ran on top of the first
    with torch.no_grad():  # the reported cost is the full cost at the returned x
        assert abs(float(r.module(torch.tensor(res.x))) - res.cost) < 1e-8 * max(1.0, res.cost)
    out = refine(partial, full, shrink(full.F, region, 2), cfg)
    assert iou(out.mask, region, mass) > iou(shrink(full.F, region, 2), region, mass)
    assert RefineConfig(k_schedule=[5, 10]).k_schedule == (5, 10)
    for bad in ((), (10, 5), (0, 5), (5, 20)):
        with pytest.raises(ValueError, match="k_schedule"):
            RefineConfig(k=20, k_schedule=bad)
