"""`mmpartial localize` and `mmpartial demo` end to end, and bad input: clear error, exit 2, and no
output folder left that looks complete."""
import json
import shutil

import numpy as np
import pytest

from mmpartial.cli import main as cli_main
from mmpartial.data.synthetic import make_benchmark
from mmpartial.export import export_onnx, untrained_net, write_checkpoint
from mmpartial.io import read_mesh, write_off
from mmpartial.localize import LocalizeError, localize
from mmpartial.models.dataset import DataSettings
from mmpartial.scores import iou
from mmpartial.views import ViewConfig

SMALL = dict(width=16, n_blocks=2, head_blocks=1, n_attention=1, heads=2, n_hks=8)
FAST = ["--set", "max_iter=8", "--set", "n_work=500", "--set", "k=10", "--cache", "none", "--quiet"]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    ckpt = write_checkpoint(d / "m.ckpt", untrained_net(seed=0, **SMALL),
                            DataSettings(n_full=500, n_partial=300, k=24, n_samples=48))
    export_onnx(ckpt, d / "m.onnx", check=False)
    return d / "m.onnx"


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("pair")
    s = make_benchmark(seed=1, n_classes=1, poses_per_class=1, partials_per_pose=1, n_vertices=700)[0]
    write_off(d / "partial.off", s.partial.V * 250.0, s.partial.F)  # another unit: normalisation must cope
    write_off(d / "full.off", s.full.V * 250.0, s.full.F)
    np.save(d / "gt.npy", s.gt_full)
    return d, s


def leftovers(parent):
    return [p.name for p in parent.iterdir() if p.name.startswith(".")]


def test_localize_writes_all_outputs(model, pair, tmp_path, capsys):
    d, s = pair
    out = tmp_path / "out"
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model),
                   "--gt", str(d / "gt.npy"), *FAST])
    assert rc == 0, capsys.readouterr().err
    assert "IoU" in capsys.readouterr().out
    mask = np.load(out / "mask.npy")
    assert mask.dtype == bool and mask.shape == (s.full.n_vertices,) and mask.any()
    ply = read_mesh(out / "mask.ply")
    assert np.allclose(ply.V, s.full.V * 250.0) and np.array_equal(ply.F, s.full.F)  # original units and order
    summ = json.loads((out / "summary.json").read_text())
    m = np.load(out / "mask.npy")
    from mmpartial.operators import lumped_mass

    assert summ["iou"] == pytest.approx(iou(m, s.gt_full, lumped_mass(s.full.V, s.full.F)), abs=1e-9)
    assert summ["scale"] == pytest.approx(1 / np.sqrt(summ["full"]["area"]))
    assert set(summ["stage_seconds"]) >= {"load the network", "write outputs"}
    assert any(k.startswith("localise: network initialisation, zoomout") for k in summ["stage_seconds"])
    # a cut of a 700-vertex full shape: fitted on a densified copy, so gated by rigid_score_densified, and placed
    assert set(summ["pipeline_seconds"]) == {"views"}
    assert summ["views"] == "gated" and summ["views_region"] == "rigid" and summ["view_share"] < 0.85
    assert ViewConfig().rigid_score < summ["view_fit_score"] <= ViewConfig().rigid_score_densified
    assert (out / "view.png").stat().st_size > 10_000
    assert leftovers(tmp_path) == []
    # an existing folder is not replaced without --force
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model),
                   *FAST])
    assert rc == 2 and "--force" in capsys.readouterr().err
    # without the view step the network's steps decide
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model),
                   "--views", "off", "--force", *FAST])
    assert rc == 0, capsys.readouterr().err
    summ = json.loads((out / "summary.json").read_text())
    assert set(summ["pipeline_seconds"]) == {"init", "refine", "second_opinion"} and summ["views"] == "off"
    assert summ["second_opinion"] == "proposals" and set(summ["second_opinion_record"]) == {
        "fit_network", "fit_proposals", "taken"}
    # without the second opinion, the network's steps alone
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model),
                   "--views", "off", "--second-opinion", "off", "--force", *FAST])
    assert rc == 0, capsys.readouterr().err
    summ = json.loads((out / "summary.json").read_text())
    assert set(summ["pipeline_seconds"]) == {"init", "refine"} and summ["second_opinion_record"] is None


def test_localize_zoomout_from_checkpoint_or_onnx(model, pair, tmp_path, capsys):
    """ZoomOut runs from the checkpoint and from the ONNX file (exported with features) alike; an
    ONNX file without feature outputs is refused in one line naming it."""
    from mmpartial.inference import LOGIT_OUTPUTS, ModelError, OnnxInitializer
    from mmpartial.localize import localize

    d, s = pair
    masks = []
    for m, name in ((model.with_suffix(".ckpt"), "zo"), (model, "zo_onnx")):
        out = tmp_path / name
        rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(m),
                       "--refine", "zoomout", "--views", "off", "--gt", str(d / "gt.npy"), "--cache", "none",
                       "--quiet"])
        assert rc == 0, capsys.readouterr().err
        summ = json.loads((out / "summary.json").read_text())
        assert summ["refine"] == "zoomout" and 0.0 <= summ["iou"] <= 1.0
        assert any("zoomout refinement" in k for k in summ["stage_seconds"])
        masks.append(np.load(out / "mask.npy"))
        assert masks[-1].shape == (s.full.n_vertices,)
    assert np.mean(masks[0] == masks[1]) > 0.99
    old = OnnxInitializer(model)
    old.outputs = list(LOGIT_OUTPUTS)  # as an ONNX file exported before the feature outputs
    with pytest.raises(ModelError, match="without feature outputs"):
        localize(d / "partial.off", d / "full.off", tmp_path / "zo2", initializer=old, refine="zoomout", views="off",
                 quiet=True)
    assert not (tmp_path / "zo2").exists()


def test_demo_runs_end_to_end(model, tmp_path, capsys):
    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--model", str(model), "--n-vertices", "700", *FAST]
    assert cli_main(argv) == 0
    line = capsys.readouterr().out
    assert "IoU" in line and "all-ones" in line and "random region" in line
    s = json.loads((out / "summary.json").read_text())
    assert 0 <= s["iou"] <= 1 and 0 <= s["baselines"]["all_ones_iou"] <= 1
    assert (out / "view.png").is_file() and (out / "inputs" / "full.off").is_file()
    assert s["second_opinion"] == "proposals"
    assert cli_main(argv) == 0  # a demo folder may be re-used by the demo
    assert cli_main(argv + ["--second-opinion", "off"]) == 0  # the option is shared with localize
    assert json.loads((out / "summary.json").read_text())["second_opinion"] == "off"


def _bad(tmp_path, capsys, partial, full, model, what):
    out = tmp_path / "bad_out"
    rc = cli_main(["localize", str(partial), str(full), "--out", str(out), "--model", str(model), *FAST])
    err = capsys.readouterr().err
    assert rc == 2 and "error" in err and what in err, err
    assert not out.exists() and leftovers(tmp_path) == []
    return err


def test_unreadable_file(model, pair, tmp_path, capsys):
    d, _ = pair
    junk = tmp_path / "junk.off"
    junk.write_text("this is not a mesh\n1 2 3\n")
    _bad(tmp_path, capsys, junk, d / "full.off", model, "junk.off")
    _bad(tmp_path, capsys, tmp_path / "missing.ply", d / "full.off", model, "missing.ply")


def test_invalid_mesh(model, pair, tmp_path, capsys):
    d, s = pair
    V = s.partial.V.copy()
    V[3] = np.nan
    nan = tmp_path / "nan.off"
    nan.write_text("OFF\n%d %d 0\n" % (len(V), len(s.partial.F))
                   + "".join(f"{a} {b} {c}\n" for a, b, c in V)
                   + "".join(f"3 {a} {b} {c}\n" for a, b, c in s.partial.F))
    _bad(tmp_path, capsys, nan, d / "full.off", model, "nan.off")


def test_partial_larger_than_full(model, pair, tmp_path, capsys):
    d, _ = pair
    err = _bad(tmp_path, capsys, d / "full.off", d / "partial.off", model, "larger")
    assert "full.off" in err


def test_empty_result_writes_nothing(pair, tmp_path):
    d, s = pair

    class Zero:  # an initializer that finds nothing
        info = {"model": "zero"}

        def predict(self, partial, full):
            from mmpartial.inference import InitResult

            z = np.zeros(full.n_vertices)
            return InitResult(z, np.zeros(partial.n_vertices), z >= 0.5, 0.0, 0.0)

    out = tmp_path / "empty"
    with pytest.raises(LocalizeError, match="empty result"):
        localize(d / "partial.off", d / "full.off", out, refine="off", initializer=Zero(), quiet=True, cache=None,
                 views="off", second_opinion="off")
    assert not out.exists() and leftovers(tmp_path) == []
    # the second opinion: an empty network region fits nothing (no score), so a tight search region replaces it
    summ = localize(d / "partial.off", d / "full.off", out, refine="off", initializer=Zero(), quiet=True, cache=None,
                    views="off")
    rec = summ["second_opinion_record"]
    assert rec["fit_network"] is None and rec["taken"] and np.load(out / "mask.npy").any()
    assert any("axiomatic search" in w for w in summ["warnings"])
    shutil.rmtree(out)
    # with refinement, an empty network mask falls back to the top-probability region (documented)
    summ = localize(d / "partial.off", d / "full.off", out, refine="dual", initializer=Zero(), quiet=True,
                    cache=None, refine_overrides={"max_iter": 3, "n_work": 400, "k": 8}, views="off")
    assert summ["warnings"] and np.load(out / "mask.npy").any()


def test_multistart_needs_no_model(pair, tmp_path):
    d, s = pair
    out = tmp_path / "ms"
    summ = localize(d / "partial.off", d / "full.off", out, init="multistart", gt=d / "gt.npy", quiet=True, cache=None,
                    refine_overrides={"proposal_directions": 4, "proposal_balls": 2, "proposal_refined": 2,
                                      "max_iter": 3, "n_work": 400, "k": 8})
    assert summ["init_scores"] is None and 0 <= summ["iou"] <= 1 and np.load(out / "mask.npy").any()
    with pytest.raises(LocalizeError, match="multistart"):
        localize(d / "partial.off", d / "full.off", tmp_path / "ms2", init="multistart", refine="off", quiet=True)


def test_demo_without_a_model_falls_back_to_multistart(tmp_path, monkeypatch, capsys):
    import mmpartial.inference

    monkeypatch.setattr(mmpartial.inference, "shipped_model", lambda *a, **k: None)
    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--n-vertices", "600", *FAST, "--set", "proposal_directions=4",
            "--set", "proposal_balls=2", "--set", "proposal_refined=2"]
    assert cli_main(argv) == 0
    cap = capsys.readouterr()
    assert "no shipped model" in cap.err and "IoU" in cap.out
    assert json.loads((out / "summary.json").read_text())["init"] == "multistart"


# ----------------------------------------------------------------------------- output folder safety (issue 15)

DEMO = ["--n-vertices", "700", *FAST]


def test_demo_never_deletes_files_it_did_not_write(model, tmp_path, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["demo", "--out", str(out), "--model", str(model), *DEMO]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert "notes.txt" in err and "--force" in err and "Traceback" not in err
    assert (out / "notes.txt").read_text() == "mine" and sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    # --force (now accepted by demo): outputs written beside the user's file, which is kept
    assert cli_main(argv + ["--force"]) == 0, capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    assert {"mask.ply", "mask.npy", "summary.json", "view.png", "inputs"} <= {p.name for p in out.iterdir()}
    assert leftovers(tmp_path) == []
    # that folder is no longer only a demo's: without --force it is refused again
    assert cli_main(argv) == 2 and "notes.txt" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_demo_replaces_only_a_folder_of_its_own_outputs(model, tmp_path, capsys):
    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--model", str(model), *DEMO]
    assert cli_main(argv) == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["command"] == "demo" and "inputs/full.off" in first["files"] and "baselines" in first
    assert cli_main(argv) == 0  # documented: a folder holding only a demo's outputs is replaced
    assert leftovers(tmp_path) == []
    (out / "inputs" / "my.off").write_text("OFF\n")  # a user's file, even inside inputs/, stops that
    assert cli_main(argv) == 2 and "--force" in capsys.readouterr().err
    assert (out / "inputs" / "my.off").is_file()
    # a localize folder is not the demo's either
    loc = tmp_path / "loc"
    assert cli_main(["localize", str(out / "inputs" / "partial.off"), str(out / "inputs" / "full.off"),
                     "--out", str(loc), "--model", str(model), *FAST]) == 0
    assert cli_main(["demo", "--out", str(loc), "--model", str(model), *DEMO]) == 2
    assert json.loads((loc / "summary.json").read_text())["command"] == "localize"


def test_localize_force_replaces_its_outputs_and_keeps_other_files(model, pair, tmp_path, capsys):
    d, _ = pair
    out = tmp_path / "out"
    argv = ["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model), *FAST]
    assert cli_main(argv) == 0
    (out / "mask.npy").write_bytes(b"stale")
    assert cli_main(argv + ["--force"]) == 0  # a folder of its own outputs: replaced whole
    assert np.load(out / "mask.npy").dtype == bool and leftovers(tmp_path) == []
    (out / "notes.txt").write_text("mine")
    (out / "mask.npy").write_bytes(b"stale")
    assert cli_main(argv) == 2 and "notes.txt" in capsys.readouterr().err
    assert cli_main(argv + ["--force"]) == 0
    assert (out / "notes.txt").read_text() == "mine" and np.load(out / "mask.npy").dtype == bool
    assert leftovers(tmp_path) == []
    empty = tmp_path / "empty"  # an existing empty folder (a mount point, say) is filled, not renamed onto
    empty.mkdir()
    assert cli_main(argv[:4] + [str(empty)] + argv[5:]) == 0
    assert sorted(p.name for p in empty.iterdir()) == sorted(["mask.ply", "mask.npy", "summary.json", "view.png"])
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("where", [".", "..", "sub/..", "/", "~"])
def test_out_may_not_be_the_current_folder_an_ancestor_root_or_home(model, pair, tmp_path, monkeypatch, capsys,
                                                                    where):
    d, _ = pair
    sub = tmp_path / "a" / "b"
    (sub / "sub").mkdir(parents=True)
    (tmp_path / "a" / "keep.txt").write_text("x")
    (tmp_path / "home").mkdir()
    monkeypatch.chdir(sub)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", where, "--model", str(model),
                   "--force", *FAST])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert any(w in err for w in ("current folder", "filesystem root", "home folder")), err
    assert (tmp_path / "a" / "keep.txt").is_file() and leftovers(tmp_path / "a") == [] and leftovers(tmp_path) == []
    assert not any((tmp_path / "home").iterdir())


def test_write_errors_are_one_line_and_keep_the_old_outputs(model, pair, tmp_path, monkeypatch, capsys):
    import errno

    import mmpartial.localize as loc

    d, _ = pair
    # the output's parent is a file: an OSError while creating the folder
    (tmp_path / "afile").write_text("x")
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(tmp_path / "afile" / "o"),
                   "--model", str(model), *FAST])
    err = capsys.readouterr().err
    assert rc == 2 and "afile" in err and "cannot" in err and "Traceback" not in err, err
    # the output is a file: refused, the file is kept
    rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(tmp_path / "afile"),
                   "--model", str(model), "--force", *FAST])
    assert rc == 2 and "not a folder" in capsys.readouterr().err and (tmp_path / "afile").read_text() == "x"
    # a disk that fills up while writing: the earlier outputs survive untouched
    out = tmp_path / "out"
    argv = ["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(model), *FAST]
    assert cli_main(argv) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def full_disk(path, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(loc, "render_view", full_disk)
    rc = cli_main(argv + ["--force"])
    err = capsys.readouterr().err
    assert rc == 2 and "No space left on device" in err and "view.png" in err and "Traceback" not in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert leftovers(tmp_path) == []


def test_partial_scale(model, pair, tmp_path, capsys):
    d, s = pair
    mm = tmp_path / "partial_mm.off"
    write_off(mm, s.partial.V * 250.0 * 1000.0, s.partial.F)  # the pair's partial in "millimetres"
    data = mm.read_bytes()
    rc = cli_main(["localize", str(mm), str(d / "full.off"), "--out", str(tmp_path / "o1"), "--model", str(model),
                   *FAST])
    err = capsys.readouterr().err
    assert rc == 2 and "different units" in err and "--partial-scale 0.001" in err, err
    # an exact factor (2 * 0.5) gives the very same problem as the original partial
    twice = tmp_path / "partial_x2.off"
    write_off(twice, s.partial.V * 250.0 * 2.0, s.partial.F)
    common = ["--model", str(model), "--gt", str(d / "gt.npy"), *FAST]
    assert cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(tmp_path / "ref"),
                     *common]) == 0
    assert cli_main(["localize", str(twice), str(d / "full.off"), "--out", str(tmp_path / "o2"),
                     "--partial-scale", "0.5", *common]) == 0
    ref, got = (json.loads((tmp_path / n / "summary.json").read_text()) for n in ("ref", "o2"))
    assert got["partial_scale"] == 0.5 and ref["partial_scale"] == 1.0
    assert got["partial"]["area"] == pytest.approx(ref["partial"]["area"], rel=1e-12)
    assert np.array_equal(np.load(tmp_path / "o2" / "mask.npy"), np.load(tmp_path / "ref" / "mask.npy"))
    ply = read_mesh(tmp_path / "o2" / "mask.ply")
    assert np.allclose(ply.V, s.full.V * 250.0)  # outputs on the full shape: its own units
    # the millimetre partial with 0.001 runs, and its file is not rewritten
    assert cli_main(["localize", str(mm), str(d / "full.off"), "--out", str(tmp_path / "o3"),
                     "--partial-scale", "0.001", *common]) == 0
    assert mm.read_bytes() == data
    assert json.loads((tmp_path / "o3" / "summary.json").read_text())["partial_scale"] == 0.001
    for bad in ("0", "-1", "nan"):
        assert cli_main(["localize", str(mm), str(d / "full.off"), "--out", str(tmp_path / "o4"),
                         "--partial-scale", bad, *common]) == 2
        assert "--partial-scale" in capsys.readouterr().err
    assert not (tmp_path / "o4").exists()


def test_a_model_trained_on_the_input_says_so_and_baselines_are_printed(pair, tmp_path, capsys):
    from mmpartial.cache import mesh_hash

    d, s = pair
    part = read_mesh(d / "partial.off")
    ckpt = write_checkpoint(tmp_path / "trained_on_it.ckpt", untrained_net(seed=0, **SMALL),
                            DataSettings(n_full=500, n_partial=300, k=24, n_samples=48),
                            extra={"training_set": [mesh_hash(part.V, part.F)[:16]]})
    onnx_path = tmp_path / "trained_on_it.onnx"
    export_onnx(ckpt, onnx_path, check=False)
    for m in (ckpt, onnx_path):  # the hashes travel into the ONNX metadata too
        out = tmp_path / f"out_{m.suffix[1:]}"
        rc = cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model", str(m),
                       "--gt", str(d / "gt.npy"), "--refine", "off", "--threshold", "0", "--cache", "none",
                       "--quiet"])
        cap = capsys.readouterr()
        assert rc == 0, cap.err
        assert "trained on this partial shape" in cap.err
        assert "all-ones" in cap.out and "random region" in cap.out
        summ = json.loads((out / "summary.json").read_text())
        assert any("training scores" in w for w in summ["warnings"])
        assert summ["model"]["training_set_size"] == 1 and "training_set" not in summ["model"]
        assert 0 < summ["baselines"]["all_ones_iou"] <= 1
    # a model that never saw it says nothing
    out = tmp_path / "clean"
    onnx_clean = tmp_path / "clean.onnx"
    export_onnx(write_checkpoint(tmp_path / "clean.ckpt", untrained_net(seed=0, **SMALL),
                                 DataSettings(n_full=500, n_partial=300, k=24, n_samples=48),
                                 extra={"training_set": ["0" * 16]}), onnx_clean, check=False)
    assert cli_main(["localize", str(d / "partial.off"), str(d / "full.off"), "--out", str(out), "--model",
                     str(onnx_clean), "--refine", "off", "--threshold", "0", "--cache", "none", "--quiet"]) == 0
    assert "trained on this partial" not in capsys.readouterr().err
