"""Real data: every SHREC'16 mesh (8 null + 120 cuts) loads, validates with the warnings that apply
and gets both spectra (k = 20, Dirichlet boundary). Prints a one-line summary per class.
The full sweep is marked slow; a fast variant on three shapes stays in the default suite."""
import time
from collections import defaultdict

import numpy as np
import pytest

from mmpartial.cache import operator_bundle
from mmpartial.io import read_mesh

CLASSES = ["cat", "centaur", "david", "dog", "horse", "michael", "victoria", "wolf"]
K = 20


def _files(root):
    files = [root / "null" / f"{c}.off" for c in CLASSES]
    files += sorted((root / "cuts").glob("cuts_*_shape_*.off"))
    return files


def _same_as_potpourri3d(path):
    """The strict OFF parser gives exactly potpourri3d's arrays on well-formed files."""
    import potpourri3d as pp3d

    mesh = read_mesh(path, validate=False)
    V, P = pp3d.read_polygon_mesh(str(path))
    return np.array_equal(mesh.V, V) and np.array_equal(mesh.F, np.asarray(P))


def _check(path):
    assert _same_as_potpourri3d(path), path
    mesh = read_mesh(path, quiet=True)
    b = operator_bundle(mesh)
    out = {"n": mesh.n_vertices, "n_faces": mesh.n_faces, "warnings": list(mesh.report.warnings), "boundary": int(b.boundary.sum()),
           "nonmanifold": len(mesh.report.nonmanifold_edges), "area": float(b.mass.sum())}
    for metric in ("lbo", "si"):
        ev, phi = b.spectrum(K, metric, "dirichlet")
        M = b.metric_mass(metric)
        assert ev.shape == (K,) and np.all(np.isfinite(ev)) and np.all(np.diff(ev) >= -1e-9 * ev[-1])
        assert np.abs(phi.T @ (M[:, None] * phi) - np.eye(K)).max() < 1e-6
        assert not phi[b.boundary].any()
        if out["boundary"]:
            assert ev[0] > 0  # Dirichlet on a cut: no zero mode
        else:
            assert abs(ev[0]) < 1e-6 * ev[1]  # closed: the constant
        out[metric] = ev
    return out


def _class_of(path):
    stem = path.stem
    return stem.split("_")[1] if stem.startswith("cuts_") else stem


def _summary(results):
    by_class = defaultdict(list)
    for path, r in results.items():
        by_class[_class_of(path)].append((path, r))
    for cls in CLASSES:
        rows = by_class.get(cls, [])
        if not rows:
            continue
        ns = [r["n"] for _, r in rows]
        # dimensionless first Dirichlet eigenvalue lambda_1 * area for the cuts
        cuts = [r for p, r in rows if p.stem.startswith("cuts_")]
        lam = [r["lbo"][0] * r["area"] for r in cuts] or [np.nan]
        si = [r["si"][0] for r in cuts] or [np.nan]
        nwarn = sum(bool(r["warnings"]) for _, r in rows)
        print(f"{cls:>9}: {len(rows):>2} meshes, {min(ns)}-{max(ns)} vertices, {nwarn} with warnings, "
              f"cuts lambda_1*area median {np.median(lam):.2f}, SI lambda_1 median {np.median(si):.3g}")


def test_shrec_fast(shrec_root):
    """cat (non-manifold edges, boundary), wolf (4344 vertices) and a cut."""
    files = [shrec_root / "null" / "cat.off", shrec_root / "null" / "wolf.off",
             shrec_root / "cuts" / "cuts_wolf_shape_1.off"]
    results = {p: _check(p) for p in files}
    cat = results[files[0]]
    # cat.off repeats 12 faces; their edges are then used by three or more faces
    assert cat["nonmanifold"] == 12 and any("non-manifold" in w for w in cat["warnings"])
    assert any("12 duplicated faces kept" in w for w in cat["warnings"])
    assert cat["n_faces"] == 19940  # face indexing of the file kept (ground truth uses it)
    assert results[files[2]]["boundary"] > 0
    _summary(results)


@pytest.mark.slow
def test_shrec_all(shrec_root):
    files = _files(shrec_root)
    assert len(files) == 128
    t0 = time.perf_counter()
    results = {p: _check(p) for p in files}
    kinds = defaultdict(int)
    for r in results.values():
        for w in r["warnings"]:
            kinds[w.split(" ", 1)[1].split("(")[0].strip()] += 1
    # the only problems in SHREC'16: cat's 12 duplicated faces and the non-manifold edges they make
    assert set(kinds) == {"duplicated faces kept", "non-manifold edges"}, dict(kinds)
    # every cut is a surface with boundary
    assert all(r["boundary"] > 0 for p, r in results.items() if p.stem.startswith("cuts_"))
    assert sum(bool(r["warnings"]) for r in results.values()) >= 1
    _summary(results)
    print(f"warning kinds: {dict(kinds)}; {time.perf_counter() - t0:.0f} s for 128 meshes")
