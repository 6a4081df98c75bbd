"""Training and validation sources beyond SHREC'16 CUTS: every TOSCA pose and the SHREC'16 null
shapes, turned into partial/full pairs by the partiality engine (:mod:`mmpartial.data.partiality`).

**Subjects.** TOSCA and SHREC'16 hold the same 8 subjects (cat, centaur, david, dog, horse, michael,
victoria, wolf). The TOSCA poses of one subject share vertex order and triangles (some with another corner order), so a partial of pose A against
the full pose B has an exact map. The poses are large (up to 52k vertices); each subject is brought
to a *template* resolution once: its first pose is quadric-decimated to ``template_vertices``, every
coarse vertex is placed on the first pose's surface (barycentric coordinates in an original
triangle) and every pose is evaluated at those coordinates, so all poses of a subject share the
coarse mesh's faces and vertex order (:func:`subject_poses`; cached). The SHREC'16 null shapes are
one more "pose" per subject at their own resolution, paired only with themselves.

**Pairs** (:func:`engine_pairs`): per subject, ``n_pairs`` draws cycle through the kinds; each draw
takes a random source pose and a random *other* full pose of the subject (``cross_pose``), or the
null shape against itself.

**Subjects are never split across roles**: a leave-one-subject-out protocol drops every source of
the held-out subject (its CUTS partials, its null shape and its TOSCA poses) from training.
"""
from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from ..mesh import Mesh, face_areas
from .partiality import KINDS, PartialitySettings, make_partial

log = logging.getLogger(__name__)

SUBJECTS = ("cat", "centaur", "david", "dog", "horse", "michael", "victoria", "wolf")
TEMPLATE_KIND = "data.subject_template"


def _template(first: Mesh, n_vertices: int, cache=None) -> dict:
    """Coarse faces and, per coarse vertex, (original face, barycentric weights) on ``first``
    (:func:`mmpartial.decimate.decimate`'s ``to_fine`` map; identity when ``first`` is small enough)."""
    from ..decimate import decimate

    def compute():
        d = decimate(first, n_vertices=n_vertices)
        return {"F": d.coarse.F, "faces": d.to_fine.faces, "weights": d.to_fine.weights}

    if cache is None:
        return compute()
    return cache.get(first.V, first.F, TEMPLATE_KIND, {"n_vertices": int(n_vertices)}, compute,
                     lambda a: "F" in a and a["weights"].shape[1] == 3)


def subject_poses(shapes, n_vertices: int = 6000, cache=None) -> dict[str, list[Mesh]]:
    """{subject: [pose meshes at template resolution, sharing faces and vertex order]}.

    Args:
        shapes: :class:`mmpartial.data.tosca.Shape` list (``cls`` = subject).
        n_vertices: template resolution (a subject with fewer vertices keeps its own mesh).
    """
    by = {}
    for s in sorted(shapes, key=lambda s: s.name):
        by.setdefault(s.cls, []).append(s)
    out = {}
    for subject, poses in by.items():
        first = poses[0].mesh
        t = _template(first, n_vertices, cache)
        F0 = first.F
        meshes = []
        for p in poses:
            if p.mesh.F.shape != F0.shape or not np.array_equal(np.sort(p.mesh.F, 1), np.sort(F0, 1)):
                raise ValueError(f"{p.name}: its triangles differ from {poses[0].name}'s; poses of a subject "
                                 "must share vertex order and triangles")
            W = t["weights"][:, :, None]
            V = (p.mesh.V[F0[t["faces"]]] * W).sum(axis=1)
            meshes.append(Mesh.from_arrays(V, t["F"], name=f"{p.name}_t{n_vertices}", quiet=True))
        out[subject] = meshes
    return out


def load_subjects(tosca=None, null_root=None, n_vertices: int = 6000, cache=None,
                  subjects=None) -> dict[str, dict[str, list[Mesh]]]:
    """{subject: {"poses": [...TOSCA poses...], "null": [SHREC'16 null shape]}} for the chosen subjects."""
    subjects = set(subjects or SUBJECTS)
    out = {s: {"poses": [], "null": []} for s in sorted(subjects)}
    if tosca is not None:
        from .tosca import class_from_name, list_shapes, load_tosca

        names = [p.stem for p in list_shapes(tosca) if class_from_name(p.stem) in subjects]
        shapes = load_tosca(tosca, names=names)
        for subject, meshes in subject_poses(shapes, n_vertices, cache).items():
            out[subject]["poses"] = meshes
    if null_root is not None:
        from ..io import read_mesh

        for subject in sorted(subjects):
            path = Path(null_root) / f"{subject}.off"
            if path.is_file():
                out[subject]["null"] = [read_mesh(path, quiet=True)]
    return {s: v for s, v in out.items() if v["poses"] or v["null"]}


def subject_index(subject: str) -> int:
    """A stable integer per subject name (its index in :data:`SUBJECTS`, else a hash) for seeding."""
    if subject in SUBJECTS:
        return SUBJECTS.index(subject)
    import hashlib

    return int(hashlib.sha256(subject.encode()).hexdigest()[:8], 16)


def stretched(mesh: Mesh, rng: np.random.Generator, amount: float) -> Mesh:
    """``mesh`` stretched about its centroid along three random orthogonal axes by factors
    ``exp(U(-amount, amount))``: a smooth, non-isometric change of proportions (a thinner, longer or
    flatter body) that keeps vertex order and faces, so a ground truth by vertex index stays exact."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    axes = q * np.sign(np.diag(r))
    factors = np.exp(rng.uniform(-amount, amount, size=3))
    c = mesh.V.mean(axis=0)
    V = c + ((mesh.V - c) @ axes) * factors @ axes.T
    return dataclasses.replace(mesh, V=V)


def warped(mesh: Mesh, rng: np.random.Generator, amount: float, n_bumps: int = 8, radius: float = 0.3) -> Mesh:
    """``mesh`` moved by a smooth random warp of space: ``V + u(V)``, ``u(x) = s sum_k w_k exp(-|x - c_k|^2 /
    (2 r^2))`` with ``n_bumps`` centres ``c_k`` at random vertices, random directions ``w_k`` (standard
    normal), ``r = radius * sqrt(area)``, and ``s`` set so that the largest spectral norm of the warp's
    Jacobian at the vertices is ``amount`` (< 1): local lengths change by up to about ``amount``, by
    different amounts in different parts (longer legs, a larger head), as between two subjects, and
    since ``I + du`` stays invertible the surface does not fold onto itself. Vertex order and faces are
    kept, so a ground truth by vertex index stays exact (a spatially varying :func:`stretched`)."""
    if not 0.0 <= amount < 1.0:
        raise ValueError(f"warp amount must be in [0, 1), got {amount!r}")
    V = np.asarray(mesh.V, float)
    r = radius * np.sqrt(face_areas(V, mesh.F).sum())
    c = V[rng.choice(len(V), size=n_bumps, replace=False)]
    w = rng.normal(size=(n_bumps, 3))
    d = V[:, None, :] - c[None, :, :]  # (n, K, 3)
    phi = np.exp(-(d ** 2).sum(axis=2) / (2 * r * r))  # (n, K)
    u = phi @ w
    # Jacobian of u at each vertex: sum_k w_k (grad phi_k)^T, grad phi_k = -phi_k d_k / r^2
    J = np.einsum("ka,nkb->nab", w, -(phi[:, :, None] * d) / (r * r))
    top = float(np.linalg.norm(J, ord=2, axis=(1, 2)).max())
    scale = amount / top if top > 0 else 0.0
    return dataclasses.replace(mesh, V=V + scale * u)


def engine_pairs(subjects: dict, n_pairs: int, seed: int, kinds=KINDS, settings: PartialitySettings | None = None,
                 cross_pose: bool = True, null_share: float = 0.2, stretch: float = 0.0, first: int = 0,
                 warp: float = 0.0) -> list:
    """Engine samples, ``n_pairs`` per subject, deterministic for ``seed``: draws ``first`` to
    ``first + n_pairs - 1`` of each subject's stream (a draw depends on its index, never on how many
    are asked for, so ``first=N`` continues where ``n_pairs=N`` stopped).

    Args:
        subjects: as returned by :func:`load_subjects`.
        kinds: partiality kinds, cycled through.
        cross_pose: pair each partial with another pose of its subject (when it has one).
        null_share: probability that a draw uses the SHREC'16 null shape (against itself).
        stretch: when > 0, the source and the full shape of every draw are each :func:`stretched`
            independently by up to ``exp(+-stretch)`` per axis, so the two differ in proportions as
            two subjects do (training augmentation; its own random stream, so the draws are otherwise
            those of ``stretch = 0``).
        warp: when > 0, the source and the full shape of every draw are each :func:`warped`
            independently (local lengths changed by up to about ``warp``, differently in each part;
            after the stretch; its own random stream too).

    Returns:
        :class:`~mmpartial.data.Sample` list, ``cls`` = subject, named ``<source>_<kind><i>``.
    """
    out = []
    for subject in sorted(subjects):
        poses, null = subjects[subject]["poses"], subjects[subject]["null"]
        si = subject_index(subject)  # draws of a subject do not depend on which others are loaded
        rng = np.random.default_rng([seed, si])
        for i in range(first + n_pairs):
            kind = kinds[i % len(kinds)]
            use_null = bool(null) and (not poses or rng.random() < null_share)
            if use_null:
                source = full = null[0]
            else:
                a = int(rng.integers(len(poses)))
                b = a
                if cross_pose and len(poses) > 1:
                    b = int(rng.choice([j for j in range(len(poses)) if j != a]))
                source, full = poses[a], poses[b]
            if i < first:  # the pose choices above advance the stream; the partial is not made
                continue
            if stretch > 0:
                srng = np.random.default_rng([seed, si, i, 7])
                source, full = stretched(source, srng, stretch), stretched(full, srng, stretch)
            if warp > 0:
                wrng = np.random.default_rng([seed, si, i, 11])
                source, full = warped(source, wrng, warp), warped(full, wrng, warp)
            name = f"{source.name}_{kind}{i}_s{seed}"
            out.append(make_partial(source, kind, [seed, si, i], settings, full=full, name=name, cls=subject))
    return out


def synthetic_subjects(seed: int, n_classes: int = 6, n_poses: int = 3, n_vertices: int = 3000) -> dict:
    """Procedural subjects of :mod:`mmpartial.data.synthetic` (none of the 8 real ones), in the form
    of :func:`load_subjects`: the rest pose and ``n_poses - 1`` skinned poses per class, sharing
    vertex order. Used as validation that no real subject's data ever touches."""
    from .synthetic import TEMPLATES, make_class, pose, skin_weights

    out = {}
    for c, template in enumerate(sorted(TEMPLATES)[:n_classes]):
        sk, full = make_class(template, template, seed, n_vertices)
        W = skin_weights(full.V, sk)
        meshes = [dataclasses.replace(full, name=f"syn{seed}_{template}0")]
        for p in range(1, n_poses):
            rng = np.random.default_rng([seed, c, p, 2])
            meshes.append(Mesh.from_arrays(pose(full.V, sk, W, rng), full.F, name=f"syn{seed}_{template}{p}",
                                           quiet=True))
        out[f"syn{seed}_{template}"] = {"poses": meshes, "null": []}
    return out
