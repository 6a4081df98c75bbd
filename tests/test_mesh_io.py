"""Mesh reading/writing and validation: round trips keep vertex order exactly; every bad-input case
gives the documented error, or warning plus repair, and never re-indexes vertices."""
import os
import warnings

import numpy as np
import pytest

from mmpartial.io import MeshReadError, read_mesh, weld_corners, write_mesh
from mmpartial.mesh import Mesh, MeshError, MeshWarning, validate_mesh
from mmpartial.primitives import disk, grid, icosphere


@pytest.fixture(scope="module")
def shuffled_sphere():
    """An icosphere with vertices in random order and coordinates that need all 17 digits."""
    rng = np.random.default_rng(0)
    V, F = icosphere(2)
    perm = rng.permutation(V.shape[0])
    inv = np.argsort(perm)
    V = V[perm] * (1 + 1e-9 * rng.random(V.shape)) + 1e-13
    return V, inv[F]


def _read(path, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = read_mesh(path, **kw)
    return mesh, [str(w.message) for w in caught if issubclass(w.category, MeshWarning)]


@pytest.mark.parametrize("ext", ["off", "ply", "obj"])
def test_round_trip_is_exact(tmp_path, shuffled_sphere, ext):
    V, F = shuffled_sphere
    path = tmp_path / f"m.{ext}"
    write_mesh(path, V, F)
    mesh, warns = _read(path)
    assert warns == []
    assert mesh.V.dtype == np.float64 and mesh.F.dtype == np.int64
    assert np.array_equal(mesh.V, V)  # bit-exact: %.17g / double PLY
    assert np.array_equal(mesh.F, F)
    assert mesh.report.clean


def test_ply_with_colours_and_quality(tmp_path, shuffled_sphere):
    V, F = shuffled_sphere
    n = V.shape[0]
    mask = V[:, 2] > 0
    colors = np.where(mask[:, None], [255, 0, 0], [200, 200, 200]).astype(np.uint8)
    path = tmp_path / "mask.ply"
    write_mesh(path, V, F, colors=colors, quality=mask.astype(float))
    text = path.read_text().splitlines()
    header = text[: text.index("end_header") + 1]
    assert "property uchar red" in header and "property float quality" in header
    first = text[len(header)].split()
    assert [int(x) for x in first[3:7]] == colors[0].tolist() + [255]
    assert float(first[7]) == float(mask[0])
    mesh, _ = _read(path)  # still readable, same geometry and order
    assert np.array_equal(mesh.V, V) and np.array_equal(mesh.F, F)
    with pytest.raises(ValueError, match="colors"):
        write_mesh(path, V, F, colors=colors[:-1])
    with pytest.raises(ValueError, match="quality"):
        write_mesh(path, V, F, quality=np.zeros(n + 1))
    with pytest.raises(ValueError, match="only be written to .ply"):
        write_mesh(tmp_path / "m.off", V, F, quality=np.zeros(n))


def test_stl_is_welded_in_first_appearance_order(tmp_path):
    V, F = icosphere(2)
    # renumber so that vertices appear in F in increasing order: then welding restores them exactly
    _, first = np.unique(F.ravel(), return_index=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[np.unique(F.ravel())[order]] = np.arange(order.size)
    V2, F2 = V[np.argsort(rank)], rank[F]
    V2 = V2.astype(np.float32).astype(np.float64)  # STL stores float32
    path = tmp_path / "m.stl"
    write_mesh(path, V2, F2)
    mesh, warns = _read(path)
    assert any("welded 960 triangle corners into 162 vertices" in w for w in warns)
    assert np.array_equal(mesh.V, V2) and np.array_equal(mesh.F, F2)


def test_weld_corners_merges_only_identical_points():
    corners = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [0, 1, 0], [1, 1e-12, 0]]], float)
    V, F = weld_corners(corners)
    assert V.shape == (4, 3)
    assert F.tolist() == [[0, 1, 2], [1, 2, 3]]


# ---- unreadable / corrupt / missing ---------------------------------------------------------------

def test_missing_file(tmp_path):
    with pytest.raises(MeshReadError, match="no such file"):
        read_mesh(tmp_path / "nope.off")


def test_directory_and_unknown_suffix_and_empty(tmp_path):
    with pytest.raises(MeshReadError, match="not a regular file"):
        read_mesh(tmp_path)
    (tmp_path / "m.xyz").write_text("1 2 3\n")
    with pytest.raises(MeshReadError, match="unknown mesh format"):
        read_mesh(tmp_path / "m.xyz")
    (tmp_path / "e.off").write_text("")
    with pytest.raises(MeshReadError, match="empty file"):
        read_mesh(tmp_path / "e.off")


@pytest.mark.skipif(os.geteuid() == 0, reason="root can read anything")
def test_unreadable_file(tmp_path):
    path = tmp_path / "m.off"
    write_mesh(path, *grid(2, 2))
    path.chmod(0)
    with pytest.raises(MeshReadError, match="not readable"):
        read_mesh(path)


@pytest.mark.parametrize(
    "name, text",
    [
        ("truncated.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n"),
        ("garbage.off", "hello world\nnot a mesh\n"),
        ("truncated.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                          "end_header\n0 0 0\n1 0\n"),
        ("garbage.stl", "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n"),
    ],
)
def test_corrupt_file(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MeshReadError) as info:
        read_mesh(path)
    assert str(path) in str(info.value)


def test_file_cut_in_the_middle(tmp_path):
    path = tmp_path / "m.off"
    write_mesh(path, *icosphere(2))
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(MeshReadError, match="cannot parse OFF"):
        read_mesh(path)


# ---- content problems ----------------------------------------------------------------------------

def test_quads_are_triangulated_with_warning(tmp_path):
    V, _ = grid(3, 2)
    quads = np.array([[i * 3 + j, (i + 1) * 3 + j, (i + 1) * 3 + j + 1, i * 3 + j + 1]
                      for i in range(3) for j in range(2)])
    path = tmp_path / "q.obj"
    path.write_text("".join("v %r %r %r\n" % tuple(map(float, p)) for p in V)
                    + "".join("f " + " ".join(str(i + 1) for i in q) + "\n" for q in quads))
    mesh, warns = _read(path)
    assert any("6 non-triangle faces fan-triangulated into 12 triangles" in w for w in warns)
    assert np.array_equal(mesh.V, V)
    assert mesh.F.tolist()[:2] == [quads[0, [0, 1, 2]].tolist(), quads[0, [0, 2, 3]].tolist()]
    assert mesh.report.triangulated_polygons == 6
    assert np.isclose(mesh.F.shape[0], 12) and np.isclose(_area(mesh), 1.0)
    # the same quads as arrays
    with pytest.warns(MeshWarning, match="6 quads split"):
        m2 = Mesh.from_arrays(V, quads)
    assert np.array_equal(m2.F, mesh.F)


def _area(mesh):
    from mmpartial.operators import face_areas

    return face_areas(mesh.V, mesh.F).sum()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_inf_coordinates(tmp_path, bad):
    V, F = grid(2, 2)
    V[4, 1] = bad
    with pytest.raises(MeshError, match=r"1 vertices have NaN/inf coordinates \(vertex 4\)"):
        validate_mesh(V, F)
    path = tmp_path / "nan.off"
    path.write_text(f"OFF\n3 1 0\n0 0 {bad}\n1 0 0\n0 1 0\n3 0 1 2\n")
    with pytest.raises(MeshError, match=f"{path}: 1 vertices have NaN/inf"):
        read_mesh(path)


@pytest.mark.parametrize("index", [9, -1])
def test_out_of_range_indices(tmp_path, index):
    V, F = grid(2, 2)
    F = F.copy()
    F[3, 2] = index
    with pytest.raises(MeshError, match=r"1 faces index vertices outside \[0, 8\] \(face 3"):
        validate_mesh(V, F)
    path = tmp_path / "oob.off"
    path.write_text(f"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 {index + 3 if index > 0 else -1}\n")
    with pytest.raises(MeshError, match=f"{path}: 1 faces index vertices outside"):
        read_mesh(path)


def test_bad_shapes_and_empty():
    with pytest.raises(MeshError, match="vertices must have shape"):
        validate_mesh(np.zeros((4, 2)), [[0, 1, 2]])
    with pytest.raises(MeshError, match="faces must have shape"):
        validate_mesh(np.zeros((5, 3)), np.zeros((2, 5), int))
    with pytest.raises(MeshError, match="empty mesh"):
        validate_mesh(np.zeros((3, 3)), np.zeros((0, 3), int))
    with pytest.raises(MeshError, match="integers"):
        validate_mesh(np.eye(3), [[0, 1, 1.5]])


def test_degenerate_faces():
    V, F = grid(2, 2)  # 9 vertices, 8 faces
    V = np.vstack([V, [[0.5, -0.5, 0], [1.5, -1.5, 0]]])  # two new vertices, collinear with vertex 0
    F_bad = np.vstack([F, [[2, 2, 5]], [[0, 9, 10]], F[[1]]])  # repeated vertex, zero area, duplicate
    with pytest.warns(MeshWarning) as rec:
        mesh = Mesh.from_arrays(V, F_bad)
    msgs = " | ".join(str(w.message) for w in rec)
    assert "removed 1 faces with a repeated vertex (face 8)" in msgs
    assert "1 duplicated faces kept" in msgs and "face 10" in msgs
    assert "1 zero-area faces kept" in msgs and "face 9" in msgs
    assert np.array_equal(mesh.V, V)  # vertex indexing untouched
    assert mesh.report.removed_faces.tolist() == [8]
    assert mesh.report.duplicate_faces.tolist() == [10]
    assert mesh.report.kept_faces.tolist() == list(range(8)) + [9, 10]
    assert mesh.report.zero_area_faces.tolist() == [9]  # index into the original faces
    assert np.array_equal(mesh.F, F_bad[mesh.report.kept_faces])
    # the zero-area face gets no stiffness and no mass: its two private vertices are pinned
    from mmpartial.cache import operator_bundle

    b = operator_bundle(mesh)
    assert np.all(b.mass[[9, 10]] == 0) and np.all(np.isfinite(b.W.data))
    assert abs(b.W[9, 10]) == 0
    evals, evecs = b.spectrum(3, "lbo", "neumann")
    assert np.all(evecs[[9, 10]] == 0) and np.all(np.isfinite(evals))


def test_all_faces_degenerate():
    with pytest.raises(MeshError, match="no valid faces left"):
        validate_mesh(np.eye(3), [[0, 0, 1], [1, 2, 2]])


def test_zero_total_area_and_overflow_are_refused():
    with pytest.raises(MeshError, match="zero total area: the only face is degenerate"):
        validate_mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], source="line.off")
    with pytest.raises(MeshError, match="zero total area: all 2 faces"):
        validate_mesh(np.zeros((4, 3)), [[0, 1, 2], [1, 2, 3]])
    with pytest.raises(MeshError, match="overflow"):
        validate_mesh(np.eye(3) * 1e200, [[0, 1, 2]])
    V, F, _ = validate_mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2], [0, 1, 3]], quiet=True)
    assert F.shape == (2, 3)  # one good face is enough: the zero-area one is kept (documented)


def test_unreferenced_vertices_are_kept_and_pinned():
    V, F = grid(4, 4)
    V = np.vstack([V[:5], [[7.0, 7.0, 7.0]], V[5:]])  # insert an unreferenced vertex at index 5
    F = np.where(F >= 5, F + 1, F)
    with pytest.warns(MeshWarning, match=r"1 unreferenced vertices kept .*\(vertex 5\)"):
        mesh = Mesh.from_arrays(V, F)
    assert np.array_equal(mesh.V, V) and np.array_equal(mesh.F, F)
    assert mesh.report.unreferenced_vertices.tolist() == [5]
    from mmpartial.cache import operator_bundle

    b = operator_bundle(mesh)
    for bc in ("neumann", "dirichlet"):
        for metric in ("lbo", "si"):
            evals, evecs = b.spectrum(4, metric, bc)
            assert np.all(evecs[5] == 0) and np.all(np.isfinite(evals))
    # the spectrum equals that of the mesh without the extra vertex
    ref = operator_bundle(Mesh.from_arrays(*grid(4, 4)))
    assert np.allclose(b.spectrum(4, "lbo", "neumann")[0], ref.spectrum(4, "lbo", "neumann")[0], atol=1e-8)


def test_nonmanifold_edges_are_reported_and_not_boundary():
    # three squares sharing the edge (0, 1): a "book" with three pages
    V = np.array([[0, 0, 0], [0, 0, 1], [1, 0, 0], [1, 0, 1], [-1, 0, 0], [-1, 0, 1], [0, 1, 0], [0, 1, 1]],
                 float)
    F = np.array([[0, 2, 3], [0, 3, 1], [0, 1, 5], [0, 5, 4], [0, 1, 7], [0, 7, 6]])
    with pytest.warns(MeshWarning, match=r"1 non-manifold edges .*\[0, 1\]"):
        mesh = Mesh.from_arrays(V, F)
    assert mesh.report.nonmanifold_edges.tolist() == [[0, 1]]
    from mmpartial.operators import boundary_vertices

    bnd = boundary_vertices(mesh.F, 8)
    assert bnd.all()  # 0 and 1 are corners of the pages' free edges; every other vertex is a page corner
    # an inner non-manifold edge whose ends are not on any boundary edge is not boundary
    Vs, Fs = icosphere(1)
    e = Fs[0, :2]
    far = np.argmax(np.linalg.norm(Vs - Vs[e].mean(0), axis=1))
    Vx = np.vstack([Vs, Vs[far] * 2])
    Fx = np.vstack([Fs, [[e[0], e[1], Vs.shape[0]]]])
    with pytest.warns(MeshWarning, match="non-manifold"):
        mx = Mesh.from_arrays(Vx, Fx)
    bx = boundary_vertices(mx.F, mx.n_vertices)
    assert bx[Vs.shape[0]] and bx[e].all()  # the fin's edges to the new vertex are boundary
    assert bx.sum() == 3


def test_several_components_are_kept():
    V1, F1 = icosphere(1)
    V2, F2 = disk(3)
    V = np.vstack([V1, V2 + [5, 0, 0]])
    F = np.vstack([F1, F2 + V1.shape[0]])
    with pytest.warns(MeshWarning, match=r"2 connected components kept \(vertex counts 42, 37\)"):
        mesh = Mesh.from_arrays(V, F)
    assert mesh.report.n_components == 2
    assert np.array_equal(mesh.V, V) and np.array_equal(mesh.F, F)
    from mmpartial.cache import operator_bundle

    evals, _ = operator_bundle(mesh).spectrum(3, "lbo", "neumann")
    assert np.sum(np.abs(evals) < 1e-8) == 2  # one constant mode per component


def test_quiet_collects_warnings_in_report():
    V, F = grid(2, 2)
    V = np.vstack([V, [[3.0, 3.0, 3.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mesh = Mesh.from_arrays(V, F, quiet=True)
    assert len(mesh.report.warnings) == 1 and not mesh.report.clean


def test_read_validate_false_returns_raw(tmp_path):
    path = tmp_path / "m.off"
    path.write_text("OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n5 5 5\n3 0 1 2\n3 1 1 2\n")
    mesh = read_mesh(path, validate=False)
    assert mesh.F.shape == (2, 3) and mesh.report is None
    mesh, warns = _read(path)
    assert mesh.F.shape == (1, 3) and len(warns) == 2  # repeated vertex; unreferenced vertex 3


@pytest.mark.parametrize("ext, text, message", [
    ("off", "OFF\n3 1 0\n0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n", "line 4: cannot parse vertex 1"),
    ("off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "face 0 announces 4 vertices but lists 3"),
    ("obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "1-based"),
    ("obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", "line 2: cannot parse vertex"),
])
def test_parsers_are_strict(tmp_path, ext, text, message):
    """Tokens that are not numbers are errors, never silently 0 (what potpourri3d's reader does)."""
    path = tmp_path / f"m.{ext}"
    path.write_text(text)
    with pytest.raises(MeshReadError, match=message):
        read_mesh(path)


def test_obj_relative_indices_and_extra_records(tmp_path):
    path = tmp_path / "m.obj"
    path.write_text("# c\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nvt 0 0\nvn 0 0 1\nv 0 1 0\n"
                    "g grp\nusemtl m\ns off\nf -3/1/1 -2/1/1 -1/1/1\n")
    mesh, warns = _read(path)
    assert warns == [] and mesh.F.tolist() == [[0, 1, 2]] and mesh.V[1].tolist() == [1, 0, 0]


def test_off_variants(tmp_path):
    path = tmp_path / "m.off"
    path.write_text("COFF 3 1 0\n# comment\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
                    "3 0 1 2 0.5 0.5 0.5\n")
    mesh, _ = _read(path)
    assert mesh.V.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]] and mesh.F.tolist() == [[0, 1, 2]]


@pytest.mark.parametrize("ext", ["off", "obj", "ply", "stl"])
def test_fuzzed_files_fail_cleanly(tmp_path, ext):
    """Truncated, overwritten or cut files: a MeshError or a valid mesh, never another exception
    (nor a crash of the interpreter, which potpourri3d's PLY reader did)."""
    rng = np.random.default_rng(7)
    V, F = icosphere(1)
    src = tmp_path / f"src.{ext}"
    write_mesh(src, V, F)
    data = src.read_bytes()
    outcomes = {"error": 0, "ok": 0}
    for i in range(60):
        d = bytearray(data)
        if i % 3 == 0:
            d = d[: rng.integers(1, len(d))]
        elif i % 3 == 1:
            for _ in range(5):
                d[rng.integers(len(d))] = rng.integers(32, 127)
        else:
            a = int(rng.integers(len(d)))
            d = d[:a] + d[a + int(rng.integers(1, 50)):]
        path = tmp_path / f"case.{ext}"
        path.write_bytes(bytes(d))
        try:
            mesh = read_mesh(path, quiet=True)
            assert np.isfinite(mesh.V).all() and mesh.F.max() < mesh.n_vertices
            outcomes["ok"] += 1
        except MeshError:
            outcomes["error"] += 1
    assert outcomes["error"] > 10
