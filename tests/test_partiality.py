"""The partiality engine: every kind, exact ground truth, area fractions, determinism, settings."""
import dataclasses

import numpy as np
import pytest

from mmpartial.data.partiality import (KINDS, PartialityError, PartialitySettings, area_fraction, make_partial,
                                       scan_faces)
from mmpartial.mesh import Mesh, face_areas
from mmpartial.primitives import icosphere, torus


@pytest.fixture(scope="module")
def blob():
    """A bumpy sphere (not symmetric, so a wrong map shows) of 2562 vertices."""
    V, F = icosphere(4)
    V = V * (1 + 0.15 * np.sin(3 * V[:, [0]]) * np.cos(2 * V[:, [1]]))
    return Mesh.from_arrays(V, F, name="blob", quiet=True)


def _edge(mesh):
    return np.linalg.norm(mesh.V[mesh.F] - mesh.V[np.roll(mesh.F, 1, axis=1)], axis=2).mean()


def _undo_motion(s):
    m = s.meta
    R, t, c = np.array(m["rotation"]), np.array(m["translation"]), m["scale"]
    X = s.partial.V / c
    # forward: X = (P - centre) R^T + centre + t, centre = mean(P) = mean(X) - t
    centre = X.mean(axis=0) - t
    return (X - centre - t) @ R + centre


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_has_an_exact_map(blob, kind):
    s = make_partial(blob, kind, seed=3)
    assert s.meta["kind"] == kind and s.partial.n_vertices >= 20
    # re-projection: every partial vertex (motion undone) lies within one edge of its matched source vertex
    P = _undo_motion(s)
    d = np.linalg.norm(P - blob.V[s.corr], axis=1)
    assert d.max() < 2.0 * _edge(blob)
    assert s.meta["reprojection_max"] < 0.5 * _edge(blob)
    # matched vertices are in the ground-truth region, and the region is the kept faces' vertices
    assert s.gt_full[s.corr].all()
    assert s.gt_full.sum() >= s.meta["n_source_vertices_kept"] * 0.999
    # re-meshed on its own: another vertex count than the kept piece
    assert s.partial.n_vertices < s.meta["n_source_vertices_kept"]
    assert 0.15 <= s.meta["area_fraction"] <= 0.95
    assert abs(area_fraction(s) - s.meta["area_fraction"]) < 0.05


def test_area_fractions_follow_the_settings(blob):
    cut = [make_partial(blob, "cut", seed=k, settings=PartialitySettings(n_planes=(1, 1))).meta["area_fraction"]
           for k in range(6)]
    assert all(0.25 <= f <= 0.8 for f in cut)  # cut_keep (0.3, 0.75), up to the face resolution
    holes = [1 - make_partial(blob, "holes", seed=k).meta["area_fraction"] for k in range(6)]
    assert all(0.18 <= f <= 0.55 for f in holes)  # hole_area (0.2, 0.5): the disks may overlap a little


def test_deterministic_per_seed(blob):
    a, b = make_partial(blob, "mixed", seed=[1, 2]), make_partial(blob, "mixed", seed=[1, 2])
    assert np.array_equal(a.partial.V, b.partial.V) and np.array_equal(a.partial.F, b.partial.F)
    assert np.array_equal(a.corr, b.corr) and np.array_equal(a.gt_full, b.gt_full)
    c = make_partial(blob, "mixed", seed=[1, 3])
    assert c.partial.n_vertices != a.partial.n_vertices or not np.array_equal(c.gt_full, a.gt_full)


def test_scan_sees_the_near_side_only():
    V, F = icosphere(3)
    rng = np.random.default_rng(0)
    vis = scan_faces(V, F, rng, PartialitySettings(), face_areas(V, F), direction=[0, 0, 1])
    C = V[F].mean(axis=1)
    # the camera looks along +z from below: it sees the z < 0 cap (minus grazing faces)
    assert vis.any() and (C[vis, 2] < 0).all()
    # from 3 radii the perspective horizon is at z = -1/3; faces well inside it are all seen
    assert (C[:, 2] < -0.45)[~vis].sum() == 0
    # a torus seen edge-on hides its far inner wall
    Vt, Ft = torus()
    vis_t = scan_faces(Vt, Ft, rng, PartialitySettings(), face_areas(Vt, Ft), direction=[1, 0, 0])
    Ct = Vt[Ft].mean(axis=1)
    far_inner = (Ct[:, 0] > 0.5) & (np.hypot(Ct[:, 0], Ct[:, 1]) < 1.0)
    assert not vis_t[far_inner].any()


def test_motion_scale_and_noise(blob):
    s = make_partial(blob, "cut", seed=0, settings=PartialitySettings(scale=(2.0, 2.0), noise=0.1))
    assert s.meta["scale"] == pytest.approx(2.0)
    area_p = face_areas(s.partial.V, s.partial.F).sum()
    area_gt = s.meta["area_fraction"] * face_areas(blob.V, blob.F).sum()
    assert area_p / area_gt == pytest.approx(4.0, rel=0.1)


def test_cross_pose_full_needs_the_vertex_order(blob):
    other = Mesh.from_arrays(blob.V * 1.1, blob.F, name="pose2", quiet=True)
    s = make_partial(blob, "holes", seed=0, full=other)
    assert s.full is other and s.gt_full.shape == (other.n_vertices,)
    V, F = icosphere(2)
    with pytest.raises(PartialityError, match="vertex order"):
        make_partial(blob, "cut", seed=0, full=Mesh.from_arrays(V, F, name="small", quiet=True))


def test_settings_are_checked():
    with pytest.raises(PartialityError, match="unknown partiality settings"):
        PartialitySettings.from_dict({"holes": 3})
    with pytest.raises(PartialityError, match="cut_keep"):
        PartialitySettings(cut_keep=(0.8, 0.2))
    with pytest.raises(PartialityError, match="unknown partiality kind"):
        make_partial(Mesh.from_arrays(*icosphere(2), name="s", quiet=True), "slice", seed=0)
    assert PartialitySettings.from_dict({"n_vertices": [100, 200]}).n_vertices == (100, 200)


def test_make_partials_command_writes_loadable_pairs(tmp_path, blob):
    from mmpartial.cli import main
    from mmpartial.data.pairs import load_pairs
    from mmpartial.io import write_off
    from mmpartial.operators import lumped_mass
    from mmpartial.scores import iou

    write_off(tmp_path / "blob.off", blob.V, blob.F)
    out = tmp_path / "pairs"
    assert main(["make-partials", str(tmp_path / "blob.off"), "--out", str(out), "--n", "1",
                 "--n-vertices", "300,600"]) == 0
    samples = load_pairs(out)
    assert sorted(s.name.rsplit("_", 1)[1] for s in samples) == ["cut0", "holes0", "mixed0", "scan0"]
    direct = {k: make_partial(blob, k, [0, KINDS.index(k), 0], PartialitySettings(n_vertices=(300, 600)))
              for k in KINDS}
    mass = lumped_mass(blob.V, blob.F)
    for s in samples:
        d = direct[s.name.rsplit("_", 1)[1][:-1]]
        assert s.partial.n_vertices == d.partial.n_vertices
        # the pair format's region (image of the mapped triangles) agrees with the engine's exact one
        assert iou(s.gt_full, d.gt_full, mass) > 0.93
    assert main(["make-partials", str(tmp_path / "blob.off"), "--out", str(out)]) == 2  # not empty
    assert main(["make-partials", str(tmp_path / "blob.off"), "--out", str(tmp_path / "x"), "--kinds", "slab"]) == 2


@pytest.mark.realdata
@pytest.mark.slow
def test_tosca_poses_share_a_template_and_give_cross_pose_pairs(tosca_archive, tmp_path):
    from mmpartial.cache import OperatorCache
    from mmpartial.data.sources import engine_pairs, load_subjects

    subj = load_subjects(tosca_archive, None, 1500, OperatorCache(tmp_path / "cache"), ["wolf", "centaur"])
    assert sorted(subj) == ["centaur", "wolf"] and len(subj["wolf"]["poses"]) == 3
    for poses in (subj["wolf"]["poses"], subj["centaur"]["poses"]):
        assert all(np.array_equal(p.F, poses[0].F) for p in poses)  # one template per subject
        areas = [face_areas(p.V, p.F).sum() for p in poses]
        assert max(areas) / min(areas) < 1.15  # near-isometric: TOSCA's centaur poses differ by up to 11 %
    pairs = engine_pairs(subj, 4, seed=3, null_share=0.0)
    assert len(pairs) == 8 and all(s.full is not s.partial for s in pairs)
    for s in pairs:
        assert s.meta["source"] != s.meta["full"]  # a partial of one pose against another pose
        # the region's faces on the other pose hold the partial's area, up to the pose's area change
        inside = s.gt_full[s.full.F].all(axis=1)
        ratio = face_areas(s.partial.V, s.partial.F).sum() / face_areas(s.full.V, s.full.F)[inside].sum()
        assert 0.75 < ratio < 1.25, (s.name, ratio)
        assert s.gt_full[s.corr].all()
    again = engine_pairs(subj, 4, seed=3, null_share=0.0)
    assert all(np.array_equal(a.partial.V, b.partial.V) for a, b in zip(pairs, again))


def test_stretch_changes_proportions_and_keeps_the_ground_truth(blob):
    from mmpartial.data.sources import stretched

    rng = np.random.default_rng(0)
    s = stretched(blob, rng, 0.2)
    assert np.array_equal(s.F, blob.F) and s.V.shape == blob.V.shape
    assert np.allclose(s.V.mean(axis=0), blob.V.mean(axis=0))
    # not a similarity: edge-length ratios change (a rigid motion or a uniform scale keeps them)
    e = lambda V: np.linalg.norm(V[blob.F[:, 0]] - V[blob.F[:, 1]], axis=1)  # noqa: E731
    ratio = e(s.V) / e(blob.V)
    assert ratio.std() / ratio.mean() > 0.01
    assert np.exp(-0.2) - 1e-9 <= ratio.min() and ratio.max() <= np.exp(0.2) + 1e-9
    _same_draws_other_shapes(blob, stretch=0.2)


def _same_draws_other_shapes(blob, **shape_change):
    """engine_pairs with ``shape_change`` (stretch= or warp=): the draws of none (kinds, names), other
    geometry, the map by vertex index exact, deterministic."""
    from mmpartial.data.sources import engine_pairs

    subjects = {"blob": {"poses": [blob, dataclasses.replace(blob, name="blob_b")], "null": []}}
    plain = engine_pairs(subjects, 4, seed=5)
    pairs = engine_pairs(subjects, 4, seed=5, **shape_change)
    for a, b in zip(plain, pairs):
        assert a.meta["kind"] == b.meta["kind"] and a.name == b.name  # the same draws otherwise
        assert not np.allclose(a.full.V, b.full.V)
        assert b.gt_full[b.corr].all()  # the map by vertex index stays exact
    again = engine_pairs(subjects, 4, seed=5, **shape_change)
    assert all(np.array_equal(a.full.V, b.full.V) for a, b in zip(pairs, again))


def test_warp_changes_proportions_part_by_part_and_keeps_the_ground_truth(blob):
    from mmpartial.data.sources import warped

    s = warped(blob, np.random.default_rng(0), 0.3)
    assert np.array_equal(s.F, blob.F) and s.V.shape == blob.V.shape
    e = lambda V: np.linalg.norm(V[blob.F[:, 0]] - V[blob.F[:, 1]], axis=1)  # noqa: E731
    ratio = e(s.V) / e(blob.V)
    # local lengths change by up to about the amount (the Jacobian's norm is bounded at the vertices)
    assert 0.6 < ratio.min() and ratio.max() < 1.4 and ratio.std() > 0.02
    # no triangle flips over: the warp is invertible, so oriented normals keep their side
    n0 = np.cross(blob.V[blob.F[:, 1]] - blob.V[blob.F[:, 0]], blob.V[blob.F[:, 2]] - blob.V[blob.F[:, 0]])
    n1 = np.cross(s.V[blob.F[:, 1]] - s.V[blob.F[:, 0]], s.V[blob.F[:, 2]] - s.V[blob.F[:, 0]])
    assert ((n0 * n1).sum(axis=1) > 0).all()
    assert np.array_equal(warped(blob, np.random.default_rng(0), 0.3).V, s.V)
    assert np.array_equal(warped(blob, np.random.default_rng(0), 0.0).V, blob.V)
    with pytest.raises(ValueError, match="warp amount"):
        warped(blob, np.random.default_rng(0), 1.0)
    _same_draws_other_shapes(blob, warp=0.3)
