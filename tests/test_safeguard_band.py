"""Trust region (band), safeguard and the binary-mask cost of the refinement; solver determinism."""
import numpy as np
import pytest
import scipy.sparse.linalg as sla

from mmpartial.align import RefineConfig, Refiner, boundary_band, refine
from mmpartial.mesh import Mesh
from mmpartial.operators import lumped_mass, stiffness
from mmpartial.primitives import grid
from mmpartial.spectra import eigs_free



def test_boundary_band_matches_distance_on_a_grid():
    V, F = grid(40, 40, size=1.0)
    mesh = Mesh.from_arrays(V, F, name="grid")
    h = 1.0 / 40
    mask = V[:, 0] < 0.5 - 1e-9
    w = 0.1
    band = boundary_band(mesh, mask, w)
    # the seeds are the two columns beside the cut (x = 0.5 - h and x = 0.5); along rows the edge-path
    # length is the x distance, so the band is exactly the columns within w of a seed column
    d = np.minimum(np.abs(V[:, 0] - (0.5 - h)), np.abs(V[:, 0] - 0.5))
    assert np.array_equal(band, d <= w + 1e-9)


def test_boundary_band_of_a_full_mask_is_empty():
    V, F = grid(5, 5)
    assert not boundary_band(Mesh.from_arrays(V, F, name="g"), np.ones(len(V), bool), 1.0).any()


def test_band_freezes_the_potential_outside_it(pair):
    full, partial, region = pair
    cfg = RefineConfig(n_work=None, max_iter=15, band=0.05)
    r = Refiner(partial, full, cfg)
    work_mask = r.work.mask_to_work(region)
    free = r.band(work_mask)
    assert 0 < free.sum() < free.size
    from mmpartial.align import x_from_mask

    x0 = x_from_mask(work_mask, cfg.x_in, cfg.x_out)
    res = r.optimise(x0, free=free)
    assert np.array_equal(res.x[~free], x0[~free])
    assert np.abs(res.x[free] - x0[free]).max() > 1e-6


def test_binary_cost_prefers_the_true_region_over_displaced_ones(pair):
    """A truth from outside the optimiser: the exact region's Dirichlet spectra are the partial's
    spectra (up to discretisation), so its step potential costs less than clearly displaced regions'.
    (A finite barrier lets eigenfunctions leak out, which lowers the eigenvalues, so a slightly
    *smaller* region, shifted by -1 here, can cost less than the true one: that is physics, not a bug.)"""
    full, partial, region = pair
    r = Refiner(partial, full, RefineConfig(n_work=None))
    c_true = r.mask_cost(region)
    for shift in (-2.0, 1.0, 2.0):
        assert c_true < r.mask_cost(full.V[:, 0] < 2.5 + shift)
    assert r.mask_cost(np.zeros(full.n_vertices, bool)) == np.inf


@pytest.mark.parametrize("safeguard", [False, True])
def test_safeguard_contract(pair, safeguard):
    full, partial, region = pair
    init = full.V[:, 0] < 1.5  # too small: the refinement should grow it and lower the cost
    res = refine(partial, full, init, RefineConfig(n_work=None, max_iter=40, safeguard=safeguard),
                 gt_mask=region)
    assert res.init_mask_cost is not None and res.mask_cost is not None and res.gt_mask_cost is not None
    if res.kept_init:
        assert safeguard and np.array_equal(res.mask, init) and not res.mask_cost < res.init_mask_cost
    else:
        assert not safeguard or res.mask_cost < res.init_mask_cost


def test_eigs_free_does_not_depend_on_earlier_solves():
    V, F = grid(20, 20)
    W, m = stiffness(V, F).tocsc(), lumped_mass(V, F)
    a = eigs_free(W, m, 6)
    sla.eigsh(sla.aslinearoperator(W), k=2, which="LM")  # moves ARPACK's own random stream
    b = eigs_free(W, m, 6)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_refine_with_band_freezes_decided_vertices_saturated(pair):
    from mmpartial.align import BAND_SATURATION

    full, partial, region = pair
    init = full.V[:, 0] < 2.0
    cfg = RefineConfig(n_work=None, max_iter=10, band=0.05)
    res = refine(partial, full, init, cfg)
    r = Refiner(partial, full, cfg)
    free = r.band(init)
    assert np.array_equal(res.x[~free & init], np.full((~free & init).sum(), -BAND_SATURATION))
    assert np.array_equal(res.x[~free & ~init], np.full((~free & ~init).sum(), BAND_SATURATION))
    # far from the initial boundary nothing changes sides
    assert np.array_equal(res.mask[~free], init[~free])


def test_config_overrides_take_explicit_null_and_refuse_unknown_keys():
    from mmpartial.settings import load

    assert load(RefineConfig, None, {"n_work": None}).n_work is None
    assert load(RefineConfig, None, ["n_work=null"]).n_work is None
    assert load(RefineConfig).n_work == 1500
    with pytest.raises(ValueError, match="unknown setting 'n_wrok'"):
        load(RefineConfig, None, {"n_wrok": 10})
