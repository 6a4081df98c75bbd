"""Region proposals (mmpartial/proposals.py): areas, connectivity, determinism, and the search finding
a plane cut of a bumpy disk that no start was placed on."""
import numpy as np
import pytest

from mmpartial.align import RefineConfig, Refiner
from mmpartial.graph import adjacency, components
from mmpartial.multistart import multistart
from mmpartial.operators import lumped_mass
from mmpartial.proposals import area_region, proposals, spectral_functions

SMALL = dict(k=5, n_work=None, proposal_dims=(2, 3), proposal_directions=6, proposal_balls=4, proposal_refined=3,
             proposal_select="cost")  # the session-10 choice; the rigid-fit choice: tests/test_region_fit.py


def iou(a, b, m):
    return float((m * (a & b)).sum() / (m * (a | b)).sum())


def test_area_region_holds_the_area_in_one_piece(pair):
    full, _, _ = pair
    mass = lumped_mass(full.V, full.F)
    A = adjacency(full.F, full.n_vertices)
    f = np.cos(full.V[:, 0]) + 0.1 * full.V[:, 1]  # several bands: the largest one is kept
    m = area_region(f, mass, 0.3 * mass.sum(), A)
    assert m.any() and components(A, m).max() == 0
    assert mass[m].sum() <= 0.3 * mass.sum() + mass.max()
    plain = area_region(-full.V[:, 0], mass, 0.4 * mass.sum(), A)  # a half-plane: one piece, the full area
    assert abs(mass[plain].sum() / mass.sum() - 0.4) < 0.02 and np.all(full.V[plain, 0] <= np.median(full.V[:, 0]) + 1)


def test_spectral_functions_are_seeded():
    rng = np.random.default_rng(0)
    evecs, evals = rng.standard_normal((50, 6)), np.arange(6.0)
    a = spectral_functions(evals, evecs, (2, 5), 3, seed=1)
    b = spectral_functions(evals, evecs, (2, 5), 3, seed=1)
    assert [n for n, _ in a] == ["spec2_0", "spec2_1", "spec2_2", "spec5_0", "spec5_1", "spec5_2"]
    assert all(np.array_equal(x, y) for (_, x), (_, y) in zip(a, b))
    assert not np.allclose(a[0][1], spectral_functions(evals, evecs, (2, 5), 3, seed=2)[0][1])


def test_proposals_are_ranked_by_their_binary_mask_cost(pair):
    full, partial, region = pair
    r = Refiner(partial, full, RefineConfig(**SMALL))
    props = proposals(r)  # SMALL: dims (2, 3), 6 directions, 4 balls
    assert len(props) == 2 * 6 + 4
    costs = [p.cost for p in props]
    assert costs == sorted(costs)
    assert np.isclose(props[0].cost, r.mask_cost(props[0].work_mask))  # n_work None: work = full
    mass = lumped_mass(full.V, full.F)
    areas = np.array([mass[p.work_mask].sum() for p in props]) / mass[region].sum()
    assert np.all(areas < 1.05) and np.median(areas) > 0.8


def test_proposal_search_finds_the_plane_cut(pair):
    full, partial, region = pair
    mass = lumped_mass(full.V, full.F)
    res = multistart(partial, full, RefineConfig(**SMALL), gt_mask=region)
    assert len(res.starts) == 3 and sum(d["chosen"] for d in res.starts) == 1
    chosen = next(d for d in res.starts if d["chosen"])
    assert chosen["cost"] == min(d["cost"] for d in res.starts) == res.cost
    assert iou(res.mask, region, mass) > 0.8
    assert res.gt_mask_cost is not None and np.isfinite(res.mask_cost)


def test_search_settings_are_checked():
    with pytest.raises(ValueError, match="search must be one of"):
        RefineConfig(search="grid")
    with pytest.raises(ValueError, match="proposal_refined"):
        RefineConfig(proposal_refined=0)
    with pytest.raises(ValueError, match="at least one proposal"):
        RefineConfig(proposal_directions=0, proposal_balls=0)


@pytest.mark.slow
def test_proposal_search_in_two_processes_matches_one(pair):
    """The refiner, with the qdldl analyses its cost evaluations left, is sent to joblib workers
    (the analyses are redone there, ``LDLFactor.__getstate__``) and gives the same costs."""
    full, partial, region = pair
    serial = multistart(partial, full, RefineConfig(**SMALL, n_jobs=1))
    parallel = multistart(partial, full, RefineConfig(**SMALL, n_jobs=2))
    assert [d["start"] for d in serial.starts] == [d["start"] for d in parallel.starts]
    a, b = [d["cost"] for d in serial.starts], [d["cost"] for d in parallel.starts]
    # costs near zero differ at the eigen-solver's tolerance (eig_tol 1e-6 on eigenvalues of order 10-100)
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-4 * max(map(abs, a)))
