"""The rigid fit of a partial onto a candidate region (mmpartial/region_fit.py) and the proposal search's
choice by it: exact on rigid copies, blind to rigid motions, not to mirror images; settings and keys."""
import numpy as np
import pytest

from mmpartial.align import RefineConfig
from mmpartial.multistart import multistart
from mmpartial.operators import lumped_mass, vertex_normals
from mmpartial.region_fit import RegionFitter, fit_rigid, fit_score, principal_frame, proper_axis_maps

SMALL = dict(k=5, n_work=None, proposal_dims=(2, 3), proposal_directions=6, proposal_balls=4, proposal_refined=3)


def rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_axis_maps_are_the_24_proper_rotations_of_the_axes():
    S = proper_axis_maps()
    assert S.shape == (24, 3, 3) and len({s.tobytes() for s in S}) == 24
    assert np.allclose(np.linalg.det(S), 1.0) and np.allclose(S @ S.transpose(0, 2, 1), np.eye(3))


def test_principal_frame_is_a_right_handed_frame_of_decreasing_spread():
    X = np.random.default_rng(0).standard_normal((500, 3)) * [3.0, 2.0, 0.5]
    E = principal_frame(X @ rotation(1).T)
    assert np.allclose(E.T @ E, np.eye(3)) and np.isclose(np.linalg.det(E), 1.0)
    spread = ((X @ rotation(1).T) @ E).var(axis=0)
    assert spread[0] > spread[1] > spread[2]


def test_a_moved_copy_fits_exactly_and_its_mirror_image_does_not(blob):
    V = blob.V * [1.0, 1.3, 0.7]  # distinct principal spreads (see the module's caveat)
    N = vertex_normals(V, blob.F)
    idx = np.random.default_rng(0).choice(blob.n_vertices, 300, replace=False)
    R, t = rotation(2), np.array([0.3, -1.0, 2.0])
    P, NP = V[idx], N[idx]
    moved = fit_score(P, NP, P @ R.T + t, NP @ R.T)
    mirror = np.diag([-1.0, 1.0, 1.0])
    mirrored = fit_score(P, NP, P @ mirror, NP @ mirror)
    assert moved < 1e-9
    assert mirrored > 0.05  # the blob is chiral: no rotation takes it onto its mirror image
    # against all vertices the score is the back term's sampling floor, the same wherever the copy is
    assert np.isclose(fit_score(P, NP, V @ R.T + t, N @ R.T), fit_score(P, NP, V, N), atol=1e-9)


def test_fit_rigid_recovers_the_motion_it_scores(blob):
    """The fit's motion takes the partial points onto their moved copy (and its normals with them); its
    score is :func:`fit_score`'s; too few points give the identity and an infinite score."""
    V = blob.V * [1.0, 1.3, 0.7]
    N = vertex_normals(V, blob.F)
    idx = np.random.default_rng(1).choice(blob.n_vertices, 300, replace=False)
    R, t = rotation(3), np.array([-0.5, 0.2, 1.0])
    P, NP = V[idx], N[idx]
    fit = fit_rigid(P, NP, P @ R.T + t, NP @ R.T)
    X, NX = fit.move(P, NP)
    assert np.abs(X - (P @ R.T + t)).max() < 1e-6 and np.abs(NX - NP @ R.T).max() < 1e-6
    assert fit.score == fit_score(P, NP, P @ R.T + t, NP @ R.T)
    none = fit_rigid(P[:3], NP[:3], P, NP)
    assert none.score == np.inf and np.array_equal(none.rotation, np.eye(3))


def test_fitter_prefers_the_region_the_partial_was_cut_from(pair):
    full, partial, region = pair
    fitter = RegionFitter(partial, full)
    other = np.zeros_like(region)
    other[np.argsort(-full.V[:, 0])[: region.sum()]] = True  # the same number of vertices, other side
    assert fitter.score(region) < 1e-6 < fitter.score(other)
    assert fitter.score(np.zeros_like(region)) == np.inf
    assert RegionFitter(partial, full).fit(region).score == RegionFitter(partial, full).score(region)


@pytest.mark.parametrize("select", ["fit", "fit-refined"])
def test_proposal_search_by_fit_finds_the_plane_cut(pair, select):
    full, partial, region = pair
    mass = lumped_mass(full.V, full.F)
    res = multistart(partial, full, RefineConfig(**SMALL, proposal_select=select, proposal_shortlist=5))
    assert len(res.starts) == 5 and sum(d["chosen"] for d in res.starts) == 1
    fits = [round(d["fit"], 12) for d in res.starts]
    # the partial's own vertices fit several shortlisted regions exactly: the cheapest of them wins
    assert [d["chosen"] for d in res.starts].index(True) == fits.index(min(fits)) == 0
    assert (res.n_iter > 0) == (select == "fit-refined")
    assert float((mass * (res.mask & region)).sum() / (mass * (res.mask | region)).sum()) > 0.85


def test_selection_settings_are_checked_and_keyed():
    from mmpartial.evaluation import load_settings, settings_key

    with pytest.raises(ValueError, match="proposal_select must be one of"):
        RefineConfig(proposal_select="shot")
    with pytest.raises(ValueError, match="proposal_shortlist"):
        RefineConfig(proposal_shortlist=0)
    base = ["--init", "multistart", "--refine", "dual"]
    cost = ["--refine_settings.proposal_select", "cost"]
    # the session-10 search keeps the keys of its session-10 and session-13 records (made before the setting)
    assert settings_key(load_settings(None, base + cost)) == "ea9da7668490d921"
    assert settings_key(load_settings(None, base + cost + ["--views", "gated"])) == "e35715dc9d740af6"
    keys = {settings_key(load_settings(None, base + extra)) for extra in
            ([], ["--refine_settings.proposal_select", "fit"], ["--refine_settings.proposal_shortlist", "5"])}
    assert len(keys) == 3 and not keys & {"ea9da7668490d921", "e35715dc9d740af6"}
