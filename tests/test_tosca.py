"""The TOSCA / labelled-collection reader (mmpartial.data.tosca)."""
import tarfile

import numpy as np
import pytest

from mmpartial import primitives as P
from mmpartial.data import tosca
from mmpartial.io import write_off

# class sizes and vertex counts from shared/data/tosca/README.md (76 shapes, 8 classes, no gorilla)
README_CLASSES = {"cat": (11, 27894), "centaur": (6, 15768), "david": (7, 52565), "dog": (9, 25290),
                  "horse": (8, 19248), "michael": (20, 52565), "victoria": (12, 45659), "wolf": (3, 4344)}


@pytest.mark.parametrize("name,cls", [("michael12", "michael"), ("cat_3", "cat"), ("wolf", "wolf"),
                                      ("horse0.off", "horse"), ("dog-10", "dog"), ("7", "7")])
def test_class_from_name(name, cls):
    assert tosca.class_from_name(name) == cls


def _make_archive(tmp_path, members):
    src = tmp_path / "src"
    src.mkdir()
    V, F = P.icosphere(1)
    archive = tmp_path / "mini.tar.xz"
    with tarfile.open(archive, "w:xz") as tar:
        for arcname in members:
            path = src / arcname.replace("/", "_")
            write_off(path, V, F)
            tar.add(path, arcname=arcname)
    return archive


def test_archive_is_unpacked_once_and_read_in_natural_order(tmp_path):
    archive = _make_archive(tmp_path, ["tosca/cat10.off", "tosca/cat2.off", "tosca/dog0.off", "tosca/README.txt"])
    dest = tmp_path / "x"
    shapes = tosca.load_shapes(archive, extract_dir=dest)
    assert [s.name for s in shapes] == ["cat2", "cat10", "dog0"]
    assert [s.cls for s in shapes] == ["cat", "cat", "dog"]
    assert shapes[0].mesh.n_vertices == 42
    assert (dest / ".extracted").exists() and not (dest / "README.txt").exists()
    (dest / "cat2.off").unlink()  # the marker says done: not unpacked again
    assert [p.stem for p in tosca.list_shapes(archive, extract_dir=dest)] == ["cat10", "dog0"]
    only = tosca.load_shapes(archive, names=["dog0"], extract_dir=tmp_path / "y")
    assert [s.name for s in only] == ["dog0"]
    with pytest.raises(tosca.ToscaError, match="no shape named gorilla0"):
        tosca.load_shapes(archive, names=["gorilla0"], extract_dir=dest)


def test_unsafe_or_empty_archives_are_refused(tmp_path):
    bad = _make_archive(tmp_path, ["../evil0.off"])
    with pytest.raises(tosca.ToscaError, match="unsafe"):
        tosca.extract_archive(bad, tmp_path / "x")
    assert not (tmp_path / "evil0.off").exists()
    with pytest.raises(tosca.ToscaError, match="no such archive"):
        tosca.extract_archive(tmp_path / "missing.tar.xz", tmp_path / "z")
    with pytest.raises(tosca.ToscaError, match="neither a folder"):
        tosca.shape_folder(tmp_path / "nothing.off")


def test_folder_source_and_labels(tmp_path):
    V, F = P.icosphere(1)
    for name in ("a1", "b1"):
        write_off(tmp_path / f"{name}.off", V, F)
    shapes = tosca.load_shapes(tmp_path, labels={"a1": "x", "b1": "y"})
    assert [s.cls for s in shapes] == ["x", "y"]
    with pytest.raises(tosca.ToscaError, match="no label"):
        tosca.load_shapes(tmp_path, labels={"a1": "x"})


@pytest.fixture(scope="module")
def tosca_dir(tosca_archive, tmp_path_factory):
    return tosca.extract_archive(tosca_archive, tmp_path_factory.mktemp("tosca"))


@pytest.mark.realdata
def test_tosca_archive_matches_readme(tosca_archive, tosca_dir):
    paths = tosca.list_shapes(tosca_dir)
    assert len(paths) == 76
    counts = {}
    for p in paths:
        counts[tosca.class_from_name(p.stem)] = counts.get(tosca.class_from_name(p.stem), 0) + 1
    assert counts == {c: n for c, (n, _) in README_CLASSES.items()}
    assert "gorilla" not in counts


@pytest.mark.realdata
def test_tosca_wolves_read_with_readme_vertex_counts(tosca_dir):
    shapes = tosca.load_tosca(tosca_dir, names=["wolf0", "wolf1", "wolf2"])
    for s in shapes:
        assert s.cls == "wolf" and s.mesh.n_vertices == README_CLASSES["wolf"][1]
        assert s.mesh.report.n_components == 1
        assert np.isfinite(s.mesh.V).all()


@pytest.mark.realdata
def test_si_eigenvalues_on_tosca_match_a_dense_solver(tosca_dir):
    """The sparse shift-invert solve with the strongly varying SI mass of a real shape (alpha = 1)
    against scipy's dense generalized eigensolver, on a wolf decimated to ~700 vertices."""
    import scipy.linalg

    from mmpartial import descriptors as d

    wolf = tosca.load_tosca(tosca_dir, names=["wolf0"])[0].mesh
    coarse = d.coarse_mesh(wolf, 700)
    shape = d.SpectralShape(coarse)
    b = shape.bundle(1.0)
    assert b.mass_si.max() / b.mass_si.min() > 100  # a hard case: mass varies over orders of magnitude
    ours = shape.eigenvalues(12, "si", 1.0)
    dense = scipy.linalg.eigh(b.W.toarray(), np.diag(b.mass_si), eigvals_only=True)[:12]
    np.testing.assert_allclose(ours[1:], dense[1:], rtol=1e-6)
    assert abs(ours[0]) < 1e-8 * ours[1]


@pytest.mark.realdata
def test_tosca_cats_dogs_wolves_separate(tosca_dir, tmp_path):
    """The paper's claim on a subset: cats, dogs and wolves, dual spectrum at alpha = 0.33
    (3 shapes per class, decimated to 2000 vertices to stay fast)."""
    from mmpartial import descriptors as d
    from mmpartial import retrieval_scores as rs

    names = ["cat0", "cat3", "cat7", "dog0", "dog3", "dog7", "wolf0", "wolf1", "wolf2"]
    shapes = tosca.load_tosca(tosca_dir, names=names)
    data = d.compute_collection(shapes, k=20, alphas=[0.33], alpha=0.33, n_vertices=2000, cache=tmp_path / "c")
    D = rs.descriptor_distances(d.combine(data["lbo"], data["si"][0.33]))
    assert rs.nearest_neighbour_accuracy(D, data["labels"]) == 1.0
    assert rs.cluster_agreement(D, data["labels"])["exact"]
