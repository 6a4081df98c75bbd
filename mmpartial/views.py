"""Single-view partial shapes (range scans): detection, camera views and a rigid search for the view.

A range scanner sees one side of a body: the faces that face its camera and are not hidden. Such a
partial is a *single view*: from one direction its own surface is (almost) entirely visible
(:func:`single_view`). Its region on the full shape is then close to the full shape's own view from
the matching direction (:func:`view_region`); the spectral costs cannot pick that direction (a left
and a right view are intrinsic mirror images, a front and a back view nearly so:
``reports/eval/nested/proposals_views.json``), but a rigid fit can, because rotations keep
handedness. :func:`match_view` rotates the partial's camera onto each of ``n_views`` directions of
the full shape, spins it about the viewing axis (``n_angles``), runs a trimmed point-to-plane ICP on
positions and normals (no reflection, no scaling: the pair is in the same units) and
keeps the fit whose partial-to-full and view-to-partial trimmed distances are smallest. The region is
the full shape's view from the fitted camera, cut to its largest piece.

Units: both meshes in the same units (the pipeline scales the full shape to unit area first); all
distances are in those units. Directions are unit 3-vectors along which the camera *looks* (the
convention of :func:`mmpartial.data.partiality.scan_faces`: visible faces have normals against it).
Assumes consistently oriented meshes with outward normals, as scanners and the engine produce.
"""
from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass

import numpy as np

from .graph import adjacency, components
from .mesh import face_areas

log = logging.getLogger(__name__)


LOOSE_CHOICES = ("features", "fit")


class ViewError(ValueError):
    """Settings or meshes the single-view search cannot run on."""


@dataclass(frozen=True)
class ViewConfig:
    """Settings of :func:`single_view`, :func:`match_view` and the pipeline's view step (unknown keys
    refused by :meth:`from_dict`).

    detect_fraction: smallest visible share of the partial's area, from its best direction, for the
        partial to count as a single view (0.85, chosen among 0, 0.85, 0.9, 0.95 and 0.98 on the
        procedural and noisy training-side validation pairs, ``experiments/scan_views.py``: it took 25
        of their 26 scans, 13 of 26 mixtures and none of 52 cuts and holes);
    rigid_score: largest fit score (:func:`match_view`, unit-area full shape) at which the pipeline's
        ``views: gated`` takes the fitted partial's image as the region (the median score of those 104
        pairs, chosen there and confirmed on 80 fresh ones, ``experiments/rigid_gate.py``; those 104 hold
        80 distinct pairs, whose decile rule picks 0.0723, kept at 0.0665 since 0.0723 gains under 0.01 on
        the 80 fresh ones, ``distinct_pairs.json``);
    rigid_score_densified: the gate's threshold instead of ``rigid_score`` where the full shape is
        fitted on a densified copy (fewer than ``min_full_vertices`` vertices): two independently
        coarsened surfaces fit less closely than the originals, so a right fit scores higher. 0.0989,
        the decile of the fit scores with the best gated mean on 112 validation pairs at 10 % of their
        vertices (the clean nested cuts and the 80 distinct procedural and noisy pairs), confirmed on
        116 fresh ones (0.692 against 0.663 with ``rigid_score``; ``experiments/gate_density.py``,
        ``gate_density.json``). No validation or CUTS full shape at full resolution is that small. Test
        readings: CUTS at 10 % 0.763 against 0.771 (the nested network knows CUTS's full shapes and
        finds the newly placed regions itself), the synthetic benchmark 0.743 against 0.700;
    max_partial_vertices, max_full_vertices: the pipeline's step fits quadric-decimated copies of
        larger meshes and makes the region on the original full shape (above the sizes of the pairs
        tau was chosen and confirmed on, at most 3000 and 6005 vertices, so that the score means what it
        meant there; the clean nested cuts' full shapes, up to 10 000, were fitted undecimated in
        those experiments). A speed setting: added after the step took 30-50 s on CUTS pairs (10 000
        / 5000 vertices; a test set, whose first 3 undecimated results were discarded, not used); its
        values were fixed by the validation sizes, not by any score. Full shapes: 12 000 since session
        12 (``experiments/view_cap.py``, rule written before: on the 32 clean nested validation cuts,
        10 000-vertex null shapes, 0.907 against 0.875 with 8000, the step 1.3x slower);
    min_partial_vertices, min_full_vertices: meshes with fewer vertices are fitted on midpoint-
        subdivided copies (the same surface, :func:`mmpartial.decimate.densify`), so that the fit's
        nearest-vertex distances measure the surfaces, not their sampling (0: never). 400 (the fit's
        sample size) and 2000, fixed before ``experiments/view_density.py`` adopted them on the 104
        pairs tau was chosen on, both shapes at 10 % of their vertices: the gate's decision agreed with
        full resolution on 89 pairs (54 without), no pair placed that full resolution does not place,
        and no pair at full resolution is below them (``view_density.json``);
    articulated_score: with ``views: gated``, the largest score of the piecewise-rigid refinement
        (:func:`mmpartial.articulate.articulate` to ``articulate_levels`` patches, scored by
        :func:`mmpartial.articulate.moved_score`) at which its image is the region, before the rigid
        gate is asked (None, the default: the refinement does not run). 0.0914, the 7th decile of those
        scores on the choosing half of 68 fresh validation pairs, passed its rule on the other half
        (0.709 against 0.664; ``experiments/articulated_fit.py``, ``articulated_fit.json``), but on
        CUTS it gave 0.710 against 0.811 (``views_articulated.json``), so it is not the default;
        docs/generalisation.md, "Session 12", says why and how that was decided;
    articulated_rigid_score: with ``articulated_score``, the refinement is tried only where the rigid
        fit is loose but nearly right: its score above ``rigid_score`` (a tight fit keeps its rigid
        image) and at most this (None: session 12's rule, tried on every pair, before the rigid gate).
        A patchwork fits almost anywhere locally, so only the rigid score can tell a wrong global fit
        (``experiments/articulated_tied.py``: +0.014 on 84 fresh validation pairs where +0.02 was
        asked; not a default);
    loose_choice: which continued hypothesis places a single view whose fit is loose (above the gate):
        "features" (the default since session 19): the lowest rank sum of the fit score and the network's
        feature agreement along the hypothesis' map (:mod:`mmpartial.view_choice`; the pipeline falls
        back to "fit" where it has no network features: init "multistart", a template adapter, an ONNX
        model exported without features), chosen on 29 fresh procedural validation pairs and confirmed on
        29 more (0.592 against 0.537; ``experiments/views_features.py``, ``views_features.json``); "fit":
        the lowest fit score;
    rigid_agreement: with ``views: gated`` and network features, a partial that is neither tightly fitted
        nor a single view gets the best rigid fit's image where the network's feature agreement along its
        map (:func:`mmpartial.view_choice.feature_agreement`, a cosine) is at least this (None: never, the
        network path decides; the pipeline also skips it where it has no network features, as for
        ``loose_choice``, and, with a warning, where the features' chance agreement
        (:func:`mmpartial.view_choice.chance_agreement`) reaches it: features that cannot tell maps apart,
        as an untrained network's, would pass every fit). 0.488 (the default since session 20): the
        decile 0.48826 of session 19's choosing pairs, rounded (no recorded agreement lies between),
        chosen there and confirmed overall (0.735 against 0.694) but not on its real-pose set (-0.0051,
        at most -0.005 allowed; ``experiments/rigid_features_gate.py``); session 20 asked that question
        alone on 80 network-path pairs of four fresh real-pose sets: 0.744 against 0.733 (rule +0.005;
        ``experiments/rigid_gate_real.py``, ``rigid_gate_real.json``, where the pipeline reproduces 4 of
        its records exactly);
    detect_directions: directions tried for the single-view share;
    n_views: camera directions on the full shape (Fibonacci sphere); n_angles: spins about each;
    n_points: partial and view points sampled for the fit;
    normal_weight: weight of the unit normals beside the positions in the nearest-point search, in
        units of sqrt(full area) (a point facing the other way is a far point);
    trim: share of the nearest pairs each ICP step and the score keep;
    screen_iterations: ICP steps for every hypothesis; keep: hypotheses continued; iterations: ICP
        steps for those.
    """

    detect_fraction: float = 0.85
    rigid_score: float = 0.0665
    rigid_score_densified: float = 0.0989
    max_partial_vertices: int = 4000
    max_full_vertices: int = 12000
    min_partial_vertices: int = 400
    min_full_vertices: int = 2000
    articulated_score: float | None = None
    articulated_rigid_score: float | None = None
    articulate_levels: tuple = (2, 4, 8, 16, 32)
    loose_choice: str = "features"
    rigid_agreement: float | None = 0.488
    detect_directions: int = 200
    n_views: int = 40
    n_angles: int = 12
    n_points: int = 400
    normal_weight: float = 0.1
    trim: float = 0.8
    screen_iterations: int = 3
    keep: int = 20
    iterations: int = 20

    def __post_init__(self):
        if not 0 < self.detect_fraction <= 1 or not 0 < self.trim <= 1:
            raise ViewError("detect_fraction and trim must be in (0, 1]")
        for k in ("rigid_score", "rigid_score_densified"):
            if getattr(self, k) < 0:
                raise ViewError(f"{k} must be >= 0, got {getattr(self, k)}")
        if self.normal_weight < 0:
            raise ViewError(f"normal_weight must be >= 0, got {self.normal_weight}")
        for k in ("detect_directions", "n_views", "n_angles", "n_points", "keep", "max_partial_vertices",
                  "max_full_vertices"):
            if getattr(self, k) < 1:
                raise ViewError(f"{k} must be >= 1, got {getattr(self, k)}")
        for lo, hi in (("min_partial_vertices", "max_partial_vertices"), ("min_full_vertices", "max_full_vertices")):
            if not 0 <= getattr(self, lo) <= getattr(self, hi):
                raise ViewError(f"{lo} must be in [0, {hi}], got {getattr(self, lo)}")
        if self.articulated_score is not None and self.articulated_score < 0:
            raise ViewError(f"articulated_score must be >= 0 or None, got {self.articulated_score}")
        if self.articulated_rigid_score is not None and self.articulated_rigid_score < self.rigid_score:
            raise ViewError(f"articulated_rigid_score must be >= rigid_score ({self.rigid_score}) or None, "
                            f"got {self.articulated_rigid_score}")
        if not self.articulate_levels or any(int(k) < 1 for k in self.articulate_levels):
            raise ViewError(f"articulate_levels must be patch counts >= 1, got {self.articulate_levels}")
        object.__setattr__(self, "articulate_levels", tuple(int(k) for k in self.articulate_levels))
        if self.screen_iterations < 0 or self.iterations < 0:
            raise ViewError("screen_iterations and iterations must be >= 0")
        if self.rigid_agreement is not None and not -1 <= self.rigid_agreement <= 1:
            raise ViewError(f"rigid_agreement must be a cosine in [-1, 1] or None, got {self.rigid_agreement}")
        if self.loose_choice not in LOOSE_CHOICES:
            raise ViewError(f"loose_choice must be one of {LOOSE_CHOICES}, got {self.loose_choice!r}")

    def gate(self, n_full: int) -> float:
        """The rigid gate's threshold for a full shape of ``n_full`` vertices (``rigid_score_densified``
        where it is fitted on a densified copy, else ``rigid_score``)."""
        return self.rigid_score_densified if n_full < self.min_full_vertices else self.rigid_score

    @classmethod
    def from_dict(cls, d: dict | None) -> "ViewConfig":
        d = dict(d or {})
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ViewError(f"unknown view settings {unknown}; known: {sorted(known)}")
        return cls(**d)


def working_copies(partial, full, config: ViewConfig | None = None):
    """(partial, full) :class:`~mmpartial.mesh.Mesh` es the fit runs on: quadric-decimated above
    ``max_*_vertices``, midpoint-subdivided below ``min_*_vertices``, else the meshes themselves."""
    from .decimate import densify, simplify

    config = config or ViewConfig()
    return (densify(simplify(partial, config.max_partial_vertices), config.min_partial_vertices),
            densify(simplify(full, config.max_full_vertices), config.min_full_vertices))


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = np.pi * (1 + 5 ** 0.5) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


class MeshViews:
    """Camera views of one mesh (``V`` (n, 3), ``F`` (m, 3)): the engine's depth buffer
    (:class:`mmpartial.data.partiality.DepthBuffer`) and the adjacency computed once, for the many
    directions the view search looks from."""

    def __init__(self, V: np.ndarray, F: np.ndarray, areas: np.ndarray | None = None):
        from .data.partiality import DepthBuffer, PartialitySettings

        self.V, self.F = V, F
        self.areas = face_areas(V, F) if areas is None else areas
        self.buffer = DepthBuffer(V, F, PartialitySettings(), self.areas)
        self._adjacency = None

    def faces(self, direction: np.ndarray) -> np.ndarray:
        """(m,) bool: the faces a camera looking along ``direction`` (3,) sees."""
        return self.buffer.visible(direction)

    def region(self, direction: np.ndarray) -> np.ndarray:
        """(n,) bool vertices of the faces seen along ``direction``, cut to the largest edge-connected piece."""
        m = np.zeros(self.V.shape[0], bool)
        m[self.F[self.faces(direction)].ravel()] = True
        if not m.any():
            return m
        if self._adjacency is None:
            self._adjacency = adjacency(self.F, self.V.shape[0])
        labels = components(self._adjacency, m)
        return labels == np.bincount(labels[m]).argmax()


def view_faces(V: np.ndarray, F: np.ndarray, direction: np.ndarray, areas: np.ndarray | None = None) -> np.ndarray:
    """(m,) bool: the faces a camera looking along ``direction`` (3,) sees (the engine's depth buffer)."""
    return MeshViews(V, F, areas).faces(direction)


def single_view(V: np.ndarray, F: np.ndarray, config: ViewConfig | None = None) -> tuple[float, np.ndarray]:
    """(fraction, direction): the largest visible share of the area over ``detect_directions`` camera
    directions, and that direction (3,). A scan gives about 1; a shape with holes about 0.5."""
    config = config or ViewConfig()
    views = MeshViews(V, F)
    best, best_d = -1.0, None
    for d in fibonacci_sphere(config.detect_directions):
        frac = float(views.areas[views.faces(d)].sum() / views.areas.sum())
        if frac > best:
            best, best_d = frac, d
    return best, best_d


def view_region(V: np.ndarray, F: np.ndarray, direction: np.ndarray, areas: np.ndarray | None = None) -> np.ndarray:
    """(n,) bool vertices of the faces seen along ``direction``, cut to the largest edge-connected piece."""
    return MeshViews(V, F, areas).region(direction)


def _rotation_onto(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) proper rotation taking unit vector ``a`` onto unit vector ``b``."""
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-9:  # opposite: half a turn about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def _spin(rotvec: np.ndarray) -> np.ndarray:
    """(3, 3) rotation about ``rotvec`` (3,) by its length (radians; scipy's Rodrigues formula)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(rotvec).as_matrix()


def _sample(n_total: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` of ``n_total`` items (all of them when there are fewer)."""
    return np.arange(n_total) if n_total <= n else np.sort(rng.choice(n_total, n, replace=False))


def _oriented(X: np.ndarray, N: np.ndarray, w: float) -> np.ndarray:
    """(..., 6) points with their normals, weighted by ``w``, for the nearest-point searches."""
    return np.concatenate([X, w * N], axis=-1)


def _moved(P: np.ndarray, R: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
    """(B, k, 3): points ``P`` (k, 3) under the B rotations ``R`` (B, 3, 3) and translations ``t`` (B, 3)."""
    X = P @ R.transpose(0, 2, 1)
    return X if t is None else X + t[:, None, :]


def _icp(P: np.ndarray, NP: np.ndarray, tree, Nf: np.ndarray, R: np.ndarray, t: np.ndarray, steps: int,
         trim: float, w: float) -> tuple[np.ndarray, np.ndarray]:
    """Trimmed point-to-plane ICP of points ``P`` (k, 3) with normals ``NP`` onto the tree of the full
    shape's oriented points (:func:`_oriented`) with normals ``Nf``, for B hypotheses at once:
    rotations ``R`` (B, 3, 3) and translations ``t`` (B, 3) in, the fitted ones out.

    Each step linearises the rotation (Chen and Medioni 1991): ``min sum ((x_i - q_i) . n_i + (x_i x n_i)
    . omega + n_i . t)^2`` over each hypothesis' kept pairs (its ``trim`` share of nearest ones), the
    minimum-norm solution of the 6 x 6 normal equations, then ``R <- exp(omega) R``."""
    Q = tree.data[:, :3]
    B, k = R.shape[0], P.shape[0]
    for _ in range(steps):
        X = _moved(P, R, t)
        d, j = tree.query(_oriented(X, _moved(NP, R), w).reshape(B * k, 6), workers=-1)
        d, j = d.reshape(B, k), j.reshape(B, k)
        keep = (d <= np.quantile(d, trim, axis=1, keepdims=True))[..., None]
        n = Nf[j]
        J = np.concatenate([np.cross(X, n), n], axis=-1) * keep                # (B, k, 6)
        r = np.einsum("bki,bki->bk", X - Q[j], n)[..., None] * keep            # (B, k, 1)
        delta = -np.linalg.pinv(J.transpose(0, 2, 1) @ J, hermitian=True) @ (J.transpose(0, 2, 1) @ r)
        dR = _spin(delta[:, :3, 0])
        R, t = dR @ R, np.einsum("bij,bj->bi", dR, t) + delta[:, 3:, 0]
    return R, t


def _trimmed(d: np.ndarray, trim: float) -> np.ndarray:
    """Mean of the ``trim`` share of smallest values along the last axis of ``d``."""
    return np.sort(d, axis=-1)[..., : max(1, int(np.ceil(trim * d.shape[-1])))].mean(axis=-1)


def _score(X: np.ndarray, tree_f, seen: list, trim: float) -> np.ndarray:
    """(B,) the fit score of B moved partials ``X`` (B, k, 6) (oriented points, :func:`_oriented`):
    the trimmed distances of their points to the full shape's (``tree_f``) plus those of each
    hypothesis' full-shape points ``seen[b]`` (m, 6) to them (inf where there are none)."""
    from scipy.spatial import cKDTree

    there = _trimmed(tree_f.query(X.reshape(-1, 6), workers=-1)[0].reshape(X.shape[:2]), trim)
    back = [_trimmed(cKDTree(x).query(s)[0], trim) if len(s) else np.inf for x, s in zip(X, seen)]
    return there + np.asarray(back)


@dataclass(frozen=True)
class ViewMatch:
    """The chosen rigid fit: ``rotation`` (3, 3) and ``translation`` (3,) take partial coordinates to
    the full shape's; ``camera`` (3,) the partial's viewing direction in the full shape's frame;
    ``score`` the trimmed distances (full-shape units); ``region`` (n_full,) bool, the full shape's
    view from ``camera``, largest piece; ``fraction`` the partial's single-view share."""

    rotation: np.ndarray
    translation: np.ndarray
    camera: np.ndarray
    score: float
    region: np.ndarray
    fraction: float

    def move(self, V: np.ndarray, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Partial points ``V`` (k, 3) and normals ``N`` (k, 3) in the full shape's frame."""
        return V @ self.rotation.T + self.translation, N @ self.rotation.T


def match_view(Vp: np.ndarray, Fp: np.ndarray, Vf: np.ndarray, Ff: np.ndarray,
               config: ViewConfig | None = None, seed: int = 0, camera: tuple | None = None) -> ViewMatch:
    """Fit a single-view partial (Vp (k, 3), Fp) rigidly to the full shape (Vf (n, 3), Ff) by its views.

    ``camera``: the partial's (share, direction) from :func:`single_view` when already known.
    Returns the :class:`ViewMatch` of the lowest score: the trimmed mean distance (positions and
    weighted normals) of the fitted partial to the full shape plus that of the fitted camera's view of
    the full shape to the fitted partial.
    """
    return fit_views(Vp, Fp, Vf, Ff, config, seed, camera)[0]


def fit_views(Vp: np.ndarray, Fp: np.ndarray, Vf: np.ndarray, Ff: np.ndarray,
              config: ViewConfig | None = None, seed: int = 0, camera: tuple | None = None) -> list[ViewMatch]:
    """The ``keep`` continued fits of :func:`match_view` as :class:`ViewMatch` es, lowest score first."""
    from scipy.spatial import cKDTree

    from .operators import vertex_normals

    config = config or ViewConfig()
    rng = np.random.default_rng(seed)
    fraction, cam_p = single_view(Vp, Fp, config) if camera is None else camera
    areas_f = face_areas(Vf, Ff)
    w = config.normal_weight * float(np.sqrt(areas_f.sum()))
    Nf = vertex_normals(Vf, Ff)
    tree_f = cKDTree(_oriented(Vf, Nf, w))
    ip = _sample(Vp.shape[0], config.n_points, rng)
    P, NP = Vp[ip], vertex_normals(Vp, Fp)[ip]
    cp = P.mean(axis=0)
    dirs = fibonacci_sphere(config.n_views)

    def view_points(region: np.ndarray) -> np.ndarray:
        idx = np.flatnonzero(region)
        idx = idx[_sample(idx.size, config.n_points, rng)]
        return _oriented(Vf[idx], Nf[idx], w)

    cams = MeshViews(Vf, Ff, areas_f)
    views = [view_points(cams.region(d)) for d in dirs]

    def score(R: np.ndarray, t: np.ndarray, seen: list) -> np.ndarray:
        return _score(_oriented(_moved(P, R, t), _moved(NP, R), w), tree_f, seen, config.trim)

    spins = np.arange(config.n_angles) * 2 * np.pi / config.n_angles
    R, t, seen = [], [], []   # every hypothesis, direction by direction, spin by spin
    for i, d in enumerate(dirs):
        if not len(views[i]):
            continue
        R0 = _rotation_onto(cam_p, d)
        for a in spins:
            R.append(_spin(a * d) @ R0)
            t.append(views[i][:, :3].mean(axis=0) - R[-1] @ cp)
            seen.append(views[i])
    if not R:
        raise ViewError("the full shape shows no face from any camera direction")
    R, t = _icp(P, NP, tree_f, Nf, np.array(R), np.array(t), config.screen_iterations, config.trim, w)
    best = np.argsort(score(R, t, seen), kind="stable")[: config.keep]
    # the best are continued, then scored against the view from the fitted camera
    R, t = _icp(P, NP, tree_f, Nf, R[best], t[best], config.iterations, config.trim, w)
    regions = [cams.region(r @ cam_p) for r in R]
    final = score(R, t, [view_points(reg) for reg in regions])
    out = [ViewMatch(R[b], t[b], R[b] @ cam_p, float(final[b]), regions[b], fraction)
           for b in np.argsort(final, kind="stable")]
    log.debug("single view %.3f, fit score %.4f", fraction, out[0].score)
    return out


def fit_region(Vp: np.ndarray, Fp: np.ndarray, full, match, config: ViewConfig | None = None) -> np.ndarray:
    """(n_full,) bool: the region of the fitted partial's image on ``full`` (a :class:`~mmpartial.mesh.Mesh`
    in the partial's units): each partial vertex, moved by ``match`` (a :class:`ViewMatch` or anything
    with its ``move``, e.g. :class:`mmpartial.articulate.Articulation`), goes to the nearest full vertex
    by position and weighted normal, and the ground-truth rule
    (:func:`mmpartial.data.groundtruth.region_from_image`) makes the region of that image, as for the
    engine's and SHREC'16's ground truth."""
    from .data.groundtruth import region_from_image

    config = config or ViewConfig()
    return region_from_image(full, full.V[image_vertices(Vp, Fp, full, [match], config.normal_weight)[0]], Fp)


def image_vertices(Vp: np.ndarray, Fp: np.ndarray, full, matches, normal_weight: float) -> list:
    """For each of ``matches`` (anything with :class:`ViewMatch`'s ``move``), the (k,) full vertex each
    partial vertex ``Vp`` (k, 3) lands on once moved: the nearest by position and normal, the normals
    weighted by ``normal_weight`` in units of sqrt(full area) (one search tree for all matches)."""
    from scipy.spatial import cKDTree

    from .operators import vertex_normals

    w = normal_weight * float(np.sqrt(face_areas(full.V, full.F).sum()))
    tree = cKDTree(_oriented(full.V, vertex_normals(full.V, full.F), w))
    Np = vertex_normals(Vp, Fp)
    return [tree.query(_oriented(*m.move(Vp, Np), w))[1] for m in matches]
