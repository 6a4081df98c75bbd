"""The verified on-disk cache: hits are trusted only when key and checksum match; stale, corrupt,
tampered or malformed entries are detected, recomputed and rewritten."""
import warnings
import zipfile

import numpy as np
import pytest

from mmpartial.cache import (
    CacheWarning,
    OperatorCache,
    _entry_key,
    implementation_fingerprint,
    mesh_hash,
    operator_bundle,
)
from mmpartial.mesh import Mesh
from mmpartial.primitives import disk, icosphere


@pytest.fixture()
def mesh():
    return Mesh.from_arrays(*disk(6))


class Counter:
    def __init__(self, value):
        self.calls, self.value = 0, value

    def __call__(self):
        self.calls += 1
        return {"x": self.value.copy()}


def _no_warnings(fn):
    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheWarning)
        return fn()


def test_hit_after_miss(tmp_path, mesh):
    cache = OperatorCache(tmp_path)
    compute = Counter(np.arange(5.0))
    a = _no_warnings(lambda: cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute))
    b = _no_warnings(lambda: cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute))
    assert compute.calls == 1 and cache.hits == 1 and cache.misses == 1
    assert np.array_equal(a["x"], b["x"])
    assert not list(tmp_path.glob("*.part"))  # atomic write leaves no temporary files
    # another parameter, kind or mesh is another entry
    cache.get(mesh.V, mesh.F, "demo", {"p": 2}, compute)
    cache.get(mesh.V, mesh.F, "other", {"p": 1}, compute)
    cache.get(mesh.V * 2, mesh.F, "demo", {"p": 1}, compute)
    assert compute.calls == 4 and len(list(tmp_path.glob("*.npz"))) == 4


def test_key_depends_on_every_bit():
    V, F = disk(3)
    h = mesh_hash(V, F)
    V2 = V.copy()
    V2[3, 1] = np.nextafter(V2[3, 1], 1)
    F2 = F.copy()
    F2[0] = F2[0, [1, 2, 0]]
    assert len({h, mesh_hash(V2, F), mesh_hash(V, F2)}) == 3
    assert _entry_key(h, "a", {"k": 1}) != _entry_key(h, "a", {"k": 2})


def _entry(cache, mesh, kind="demo", params=None):
    return cache.path(_entry_key(mesh_hash(mesh.V, mesh.F), kind, params or {"p": 1}))


def test_stale_entry_is_recomputed(tmp_path, mesh):
    cache = OperatorCache(tmp_path)
    cache.get(mesh.V, mesh.F, "demo", {"p": 1}, Counter(np.zeros(3)))
    # an entry of other parameters sits under this key's file name (e.g. copied or renamed)
    other = Counter(np.ones(3))
    cache.get(mesh.V, mesh.F, "demo", {"p": 2}, other)
    _entry(cache, mesh, params={"p": 2}).replace(_entry(cache, mesh))
    compute = Counter(np.full(3, 7.0))
    with pytest.warns(CacheWarning, match="stale cache entry"):
        out = cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute)
    assert compute.calls == 1 and np.all(out["x"] == 7)
    assert _no_warnings(lambda: cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute))["x"][0] == 7


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_corrupt_file_is_recomputed(tmp_path, mesh, damage):
    cache = OperatorCache(tmp_path)
    cache.get(mesh.V, mesh.F, "demo", {"p": 1}, Counter(np.arange(1000.0)))
    path = _entry(cache, mesh)
    data = path.read_bytes()
    path.write_bytes({"truncate": data[: len(data) // 2], "garbage": b"\x00junk" * 50, "empty": b""}[damage])
    compute = Counter(np.arange(1000.0))
    with pytest.warns(CacheWarning, match="unreadable cache entry"):
        out = cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute)
    assert compute.calls == 1 and np.array_equal(out["x"], np.arange(1000.0))
    _no_warnings(lambda: cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute))
    assert compute.calls == 1


def test_tampered_arrays_are_detected(tmp_path, mesh):
    cache = OperatorCache(tmp_path)
    cache.get(mesh.V, mesh.F, "demo", {"p": 1}, Counter(np.arange(4.0)))
    path = _entry(cache, mesh)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["x"][2] = 99.0  # change a value but keep the stored key and checksum
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    compute = Counter(np.arange(4.0))
    with pytest.warns(CacheWarning, match="checksum mismatch"):
        out = cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute)
    assert compute.calls == 1 and out["x"][2] == 2.0


def test_entry_without_key_is_rejected(tmp_path, mesh):
    cache = OperatorCache(tmp_path)
    path = _entry(cache, mesh)
    with open(path, "wb") as fh:
        np.savez(fh, x=np.zeros(3))
    assert zipfile.is_zipfile(path)
    with pytest.warns(CacheWarning, match="unreadable"):
        cache.get(mesh.V, mesh.F, "demo", {"p": 1}, Counter(np.ones(3)))


def test_malformed_entry_fails_validation(tmp_path, mesh):
    cache = OperatorCache(tmp_path)
    cache.get(mesh.V, mesh.F, "demo", {"p": 1}, Counter(np.full(3, np.nan)))
    compute = Counter(np.zeros(3))
    with pytest.warns(CacheWarning, match="malformed"):
        out = cache.get(mesh.V, mesh.F, "demo", {"p": 1}, compute,
                        validate=lambda a: np.isfinite(a["x"]).all())
    assert compute.calls == 1 and np.all(out["x"] == 0)


def test_bundle_spectra_through_the_cache(tmp_path):
    mesh = Mesh.from_arrays(*icosphere(2))
    b1 = operator_bundle(mesh, cache=tmp_path)
    ev1, phi1 = b1.spectrum(6, "si", "neumann")
    b2 = operator_bundle(mesh, cache=tmp_path)
    ev2, phi2 = _no_warnings(lambda: b2.spectrum(6, "si", "neumann"))
    assert b2.cache.hits == 1 and b2.cache.misses == 0
    assert np.array_equal(ev1, ev2) and np.array_equal(phi1, phi2)
    # another alpha is another SI entry; the LBO entry does not depend on alpha
    b3 = operator_bundle(mesh, alpha=0.5, cache=tmp_path)
    b3.spectrum(6, "si", "neumann")
    assert b3.cache.misses == 1
    b1.spectrum(6, "lbo", "neumann")
    b3.spectrum(6, "lbo", "neumann")
    assert b3.cache.hits == 1
    assert len(implementation_fingerprint()) == 16


def test_bundle_rejects_tampered_spectrum(tmp_path):
    """A cached spectrum whose eigenvector is nonzero on a pinned vertex is malformed, even with a
    consistent checksum (e.g. written by a buggy older version under the same key)."""
    mesh = Mesh.from_arrays(*disk(6))
    b = operator_bundle(mesh, cache=tmp_path)
    ev, phi = b.spectrum(4, "lbo", "dirichlet")
    key = next(tmp_path.glob("*.npz")).stem
    bad = {"evals": ev, "evecs": phi + 1.0}
    b.cache.save(key, bad)
    b2 = operator_bundle(mesh, cache=tmp_path)
    with pytest.warns(CacheWarning, match="malformed"):
        ev2, phi2 = b2.spectrum(4, "lbo", "dirichlet")
    assert np.allclose(ev2, ev) and np.all(phi2[b2.boundary] == 0)
