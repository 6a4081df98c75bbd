"""Reader/validator fuzz corpus through the commands (issue 15): malformed OFF/PLY/OBJ/STL files give
either a clear error (exit 2, one message on stderr naming the file and the fault) or a documented
repair (docs/foundation.md, "Mesh validation"), never a Python exception out of the command.

The corpus is generated here in ``tmp_path`` from an octahedron (6 vertices, 8 faces): NaN/inf and
overflowing coordinates, out-of-range and negative indices, degenerate, duplicated and non-manifold
faces, zero area, several components, huge counts in headers (which must be refused before anything
is allocated), truncated files, binary garbage, empty files and wrong magic words."""
import contextlib
import io
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from mmpartial.cli import main as cli_main
from mmpartial.io import read_mesh, write_off
from mmpartial.mesh import MeshError
from mmpartial.primitives import icosphere

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore::mmpartial.mesh.MeshWarning")

V0 = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
F0 = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])


def _off(V, F):
    return (f"OFF\n{len(V)} {len(F)} 0\n" + "".join(" ".join(map(str, v)) + "\n" for v in V)
            + "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in F)).encode()


def _obj(V, F):
    return ("".join("v " + " ".join(map(str, v)) + "\n" for v in V)
            + "".join("f " + " ".join(map(str, f)) + "\n" for f in F)).encode()


def _ply_header(fmt, nv, nf):
    return ("\n".join(["ply", f"format {fmt} 1.0", f"element vertex {nv}", "property float x", "property float y",
                       "property float z", f"element face {nf}", "property list uchar int vertex_indices",
                       "end_header"]) + "\n").encode()


def _ply_ascii(V, F, nv=None, nf=None):
    return (_ply_header("ascii", len(V) if nv is None else nv, len(F) if nf is None else nf)
            + "".join(" ".join(map(str, v)) + "\n" for v in V).encode()
            + "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in F).encode())


def _ply_bin(V, F, nv=None, nf=None):
    b = _ply_header("binary_little_endian", len(V) if nv is None else nv, len(F) if nf is None else nf)
    b += np.asarray(V, "<f4").tobytes()
    for f in F:
        b += struct.pack("<B", len(f)) + np.asarray(f, "<i4").tobytes()
    return b


def _stl_bin(V, F, count=None):
    b = b"\0" * 80 + struct.pack("<I", len(F) if count is None else count)
    for f in F:
        b += struct.pack("<12fH", 0, 0, 0, *V[f[0]], *V[f[1]], *V[f[2]], 0)
    return b


def _stl_ascii(V, F):
    s = "solid t\n"
    for f in F:
        s += " facet normal 0 0 0\n  outer loop\n" + "".join(f"   vertex {V[i][0]} {V[i][1]} {V[i][2]}\n" for i in f)
        s += "  endloop\n endfacet\n"
    return (s + "endsolid t\n").encode()


def corpus():
    """[(name, suffix, bytes, expected)]: expected is "error: <words of the message>" or
    "repair: <words of the validation warning>" ("" for a clean file)."""
    V, F = V0, F0
    Vn = V.copy()
    Vn[2, 1] = np.nan
    Vi = V.copy()
    Vi[3, 0] = np.inf
    F_oor, F_neg = F.copy(), F.copy()
    F_oor[1, 2], F_neg[1, 2] = 6, -1
    F_rep = np.vstack([F, [[0, 0, 1]]])
    F_dup = np.vstack([F, F[:2]])
    V_nm, F_nm = np.vstack([V, [[0.5, 0.5, 1.5]]]), np.vstack([F, [[0, 2, 6]]])  # edge 0-2 in three faces
    V_2c, F_2c = np.vstack([V, V + 5]), np.vstack([F, F + 6])
    Vz = np.zeros((6, 3))
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]])
    garbage = np.random.default_rng(0).integers(0, 256, 300, dtype=np.uint8).tobytes()
    c = [
        ("clean", "off", _off(V, F), "repair: "),
        ("nan", "off", _off(Vn, F), "error: NaN/inf"),
        ("inf", "off", _off(Vi, F), "error: NaN/inf"),
        ("overflow", "off", _off(V * 1e200, F), "error: overflow"),
        ("index_out_of_range", "off", _off(V, F_oor), "error: outside [0, 5]"),
        ("index_negative", "off", _off(V, F_neg), "error: outside [0, 5]"),
        ("index_too_big_for_int64", "off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999999999999\n",
         "error: 64 bits"),
        ("repeated_vertex_face", "off", _off(V, F_rep), "repair: removed 1 faces with a repeated vertex"),
        ("duplicate_faces", "off", _off(V, F_dup), "repair: 2 duplicated faces kept"),
        ("nonmanifold_edge", "off", _off(V_nm, F_nm), "repair: non-manifold edges"),
        ("two_components", "off", _off(V_2c, F_2c), "repair: 2 connected components kept"),
        ("zero_area", "off", _off(Vz, F), "error: zero total area"),
        ("collinear_only_face", "off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n", "error: zero total area"),
        ("all_faces_repeated", "off", _off(V, [[0, 0, 1], [2, 2, 3]]), "error: no valid faces left"),
        ("single_triangle", "off", _off(*tri), "repair: "),
        ("huge_vertex_count", "off", b"OFF\n999999999 1 0\n0 0 0\n1 0 0\n0 1 0\n", "error: truncated"),
        ("huge_face_count", "off", b"OFF\n3 999999999 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "error: truncated"),
        ("huge_polygon", "off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n999999999 0 1 2\n", "error: announces"),
        ("negative_counts", "off", b"OFF\n-3 1 0\n0 0 0\n", "error: bad OFF counts"),
        ("two_corner_face", "off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "error: need at least 3"),
        ("float_index", "off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0.5 1 2\n", "error: cannot parse face"),
        ("words_in_coordinates", "off", b"OFF\n3 1 0\n0 0 x\n1 0 0\n0 1 0\n3 0 1 2\n", "error: cannot parse vertex"),
        ("header_only", "off", b"OFF\n", "error: no vertex/face counts"),
        ("truncated", "off", _off(V, F)[:70], "error: truncated"),
        ("garbage", "off", garbage, "error: not a text file"),
        ("empty", "off", b"", "error: empty file"),
        ("wrong_magic", "off", b"PLY\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "error: first word is not OFF"),
    ]
    for tag, write in (("ascii", _ply_ascii), ("bin", _ply_bin)):
        c += [
            (f"ply_{tag}_clean", "ply", write(V, F), "repair: "),
            (f"ply_{tag}_nan", "ply", write(Vn, F), "error: NaN/inf"),
            (f"ply_{tag}_index_out_of_range", "ply", write(V, F_oor), "error: outside [0, 5]"),
            (f"ply_{tag}_index_negative", "ply", write(V, F_neg), "error: outside [0, 5]"),
            (f"ply_{tag}_duplicate_faces", "ply", write(V, F_dup), "repair: 2 duplicated faces kept"),
            (f"ply_{tag}_zero_area", "ply", write(Vz, F), "error: zero total area"),
            (f"ply_{tag}_huge_vertex_count", "ply", write(*tri, nv=999999999), "error: promises 999999999 vertex"),
            (f"ply_{tag}_huge_face_count", "ply", write(V, F[:1], nf=999999999), "error: promises 6 vertex, 999999999"),
            (f"ply_{tag}_truncated", "ply", write(V, F)[:-7], "error: cannot parse PLY"),
        ]
    c += [
        ("ply_bin_huge_list_length", "ply", _ply_bin(V, F)[:-13] + b"\xff" + b"\0" * 12, "error: cannot parse PLY"),
        ("ply_wrong_magic", "ply", b"plx\n" + _ply_ascii(V, F)[4:], "error: expected 'ply'"),
        ("ply_no_faces", "ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
         b"property float z\nend_header\n0 0 0\n", "error: no 'face' element"),
        ("ply_garbage", "ply", b"ply\n" + garbage, "error: cannot parse PLY"),
        ("ply_empty", "ply", b"", "error: empty file"),
        ("ply_header_only", "ply", b"ply\nformat ascii 1.0\n", "error: cannot parse PLY"),
        ("obj_clean", "obj", _obj(V, F + 1), "repair: "),
        ("obj_relative_indices", "obj", _obj(V, F - 6), "repair: "),
        ("obj_nan", "obj", _obj(Vn, F + 1), "error: NaN/inf"),
        ("obj_index_out_of_range", "obj", _obj(V, F_oor + 1), "error: outside [0, 5]"),
        ("obj_index_zero", "obj", _obj(V, F), "error: 1-based"),
        ("obj_relative_index_too_far", "obj", _obj(V, np.vstack([F + 1, [[-10, 1, 2]]])), "error: outside [0, 5]"),
        ("obj_index_too_big_for_int64", "obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
         "error: 64 bits"),
        ("obj_zero_area", "obj", _obj(Vz, F + 1), "error: zero total area"),
        ("obj_no_faces", "obj", _obj(V, []), "error: no faces could be read"),
        ("obj_two_coordinates", "obj", b"v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "error: need 3"),
        ("obj_garbage", "obj", garbage, "error: not a text file"),
        ("obj_empty", "obj", b"", "error: empty file"),
        ("stl_bin_clean", "stl", _stl_bin(V, F), "repair: STL: welded 24 triangle corners into 6 vertices"),
        ("stl_ascii_clean", "stl", _stl_ascii(V, F), "repair: STL: welded"),
        ("stl_nan", "stl", _stl_bin(Vn, F), "error: NaN/inf"),
        ("stl_zero_area", "stl", _stl_bin(Vz, F), "error: no valid faces left"),
        ("stl_collinear", "stl", _stl_bin(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float), [[0, 1, 2]]),
         "error: zero total area"),
        ("stl_huge_count", "stl", _stl_bin(V, F[:1], count=999999999), "error: promises 999999999 triangles"),
        ("stl_truncated", "stl", _stl_bin(V, F)[:-30], "error: promises 8 triangles"),
        ("stl_ascii_truncated", "stl", _stl_ascii(V, F)[:200], "error: no triangles"),
        ("stl_garbage", "stl", garbage, "error: cannot parse STL"),
        ("stl_empty", "stl", b"", "error: empty file"),
        ("stl_too_short", "stl", b"\0" * 40, "error: too short"),
    ]
    return c


CORPUS = corpus()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    paths = {}
    for name, suffix, data, _ in CORPUS:
        paths[name] = d / f"{name}.{suffix}"
        paths[name].write_bytes(data)
    V, F = icosphere(2)
    write_off(d / "good_full.off", V * 3.0, F)  # area ~ 113, the octahedron's ~ 3.5
    write_off(d / "good_partial.off", V0[[0, 2, 4]] * 0.5, [[0, 1, 2]])
    return d, paths


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    from mmpartial.inference import shipped_model

    m = shipped_model("onnx")
    if m is not None:
        return m
    from mmpartial.export import export_onnx, untrained_net, write_checkpoint
    from mmpartial.models.dataset import DataSettings

    d = tmp_path_factory.mktemp("model")
    ckpt = write_checkpoint(d / "m.ckpt", untrained_net(seed=0, width=16, n_blocks=2, head_blocks=1, n_attention=1,
                                                        heads=2, n_hks=8),
                            DataSettings(n_full=500, n_partial=300, k=24, n_samples=48))
    return export_onnx(ckpt, d / "m.onnx", check=False) or d / "m.onnx"


def run_cli(argv, main=cli_main):
    """(exit code, stderr) of the command run in-process; any exception out of it fails the test."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code
        except BaseException as exc:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{argv}: {type(exc).__name__} out of the command: {exc}")
    return rc, err.getvalue()


def check_error(rc, err, path, words):
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and str(path) in lines[0] and words in lines[0], err
    assert "Traceback" not in err


def test_the_corpus_reads_as_documented(files):
    """Reading stage alone: MeshError naming the file, or a mesh with the documented warning."""
    _, paths = files
    for name, _, _, expected in CORPUS:
        kind, words = expected.split(": ", 1)
        if kind == "error":
            with pytest.raises(MeshError) as exc:
                read_mesh(paths[name], quiet=True)
            assert str(paths[name]) in str(exc.value) and words in str(exc.value), (name, str(exc.value))
        else:
            mesh = read_mesh(paths[name], quiet=True)
            assert np.isfinite(mesh.V).all() and 0 <= mesh.F.min() and mesh.F.max() < mesh.n_vertices
            assert (not words and not mesh.report.warnings) or any(words in w for w in mesh.report.warnings), \
                (name, mesh.report.warnings)


@pytest.mark.parametrize("name", [c[0] for c in CORPUS])
def test_spectrum_command(files, name):
    _, paths = files
    expected = dict((c[0], c[3]) for c in CORPUS)[name]
    kind, words = expected.split(": ", 1)
    rc, err = run_cli(["spectrum", str(paths[name]), "--k", "5"])
    if kind == "error":
        check_error(rc, err, paths[name], words)
    elif rc != 0:  # a repaired mesh may still be too small for 5 eigenvalues: said clearly
        check_error(rc, err, paths[name], "too few for 5 eigenvalues")


def test_localize_command(files, model, tmp_path):
    """Every corpus file as the partial (and each refused file as the full shape): a clear error that
    names it, or a run (an empty region is a clear error too); no output folder after an error."""
    d, paths = files
    for name, _, _, expected in CORPUS:
        kind, words = expected.split(": ", 1)
        roles = [(paths[name], d / "good_full.off")]
        if kind == "error":
            roles.append((d / "good_partial.off", paths[name]))
        for partial, full in roles:
            out = tmp_path / f"out_{name}_{'p' if partial == paths[name] else 'f'}"
            rc, err = run_cli(["localize", str(partial), str(full), "--out", str(out), "--refine", "off",
                               "--model", str(model), "--cache", "none", "--quiet"])
            if kind == "error":
                check_error(rc, err, paths[name], words)
            elif rc != 0:
                check_error(rc, err, "", "empty result")
            assert rc == 0 or not out.exists(), name
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_huge_counts_are_refused_before_the_parsers_allocate(files, monkeypatch):
    """A header promising a billion rows over a few bytes never reaches plyfile / trimesh."""
    import plyfile
    import trimesh

    def forbidden(*a, **k):
        raise AssertionError("parser called for a file whose header cannot be true")

    monkeypatch.setattr(plyfile.PlyData, "read", forbidden)
    monkeypatch.setattr(trimesh, "load_mesh", forbidden)
    _, paths = files
    for name in ("ply_ascii_huge_vertex_count", "ply_ascii_huge_face_count", "ply_bin_huge_vertex_count",
                 "ply_bin_huge_face_count", "stl_huge_count"):
        with pytest.raises(MeshError, match="promises"):
            read_mesh(paths[name], quiet=True)


# ----------------------------------------------------------------------------- eval.py on a pair-format folder

@pytest.fixture(scope="module")
def pairs_root(tmp_path_factory):
    from mmpartial.data.pairs import write_pairs
    from mmpartial.data.synthetic import make_benchmark

    root = tmp_path_factory.mktemp("pairs") / "ok"
    write_pairs(root, make_benchmark(seed=1, n_classes=1, poses_per_class=1, partials_per_pose=1, n_vertices=300))
    return root


@pytest.mark.parametrize("name", ["collinear_only_face", "garbage", "truncated", "huge_vertex_count", "nan",
                                  "index_out_of_range", "empty", "bad_map", "no_maps"])
def test_eval_on_pairs_with_a_malformed_file(pairs_root, tmp_path, name):
    import shutil

    sys.path.insert(0, str(REPO))
    import eval as eval_script

    root = tmp_path / "pairs"
    shutil.copytree(pairs_root, root)
    if name == "bad_map":
        bad = sorted((root / "maps").iterdir())[0]
        bad.write_text("1\nx\n")
        words = "not a list of integers"
    elif name == "no_maps":
        shutil.rmtree(root / "maps")
        bad, words = root, "expected shapes/ and maps/"
    else:
        bad = sorted((root / "shapes").iterdir())[0]
        data, expected = next((c[2], c[3]) for c in CORPUS if c[0] == name)
        bad.write_bytes(data)
        words = expected.split(": ", 1)[1]
    rc, err = run_cli(["--config", str(REPO / "configs" / "eval" / "pairs.yaml"), "--root", str(root),
                       "--init", "none", "--refine", "off", "--out", str(tmp_path / "eval"), "--no-progress"],
                      main=eval_script.main)
    check_error(rc, err, bad, words)
