"""eval.py end to end on a tiny synthetic fold: outputs, scores against independent truths,
resume, --force, shards + merge, joblib jobs, ONNX init, bad settings."""
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
import eval as eval_script  # noqa: E402


def test_learned_init_end_to_end(eval_run, fold_models, tmp_path, capsys):
    out = tmp_path / "learned"
    assert eval_run(out, "--fold", "0", "--init", "learned", "--refine", "dual",
               "--checkpoint", str(fold_models / "fold{fold}.ckpt")) == 0
    brief = json.loads(capsys.readouterr().out)
    files = sorted(p.name for p in (out / "per_shape").glob("*.json"))
    assert files == ["syn_biped_0.json", "syn_quadruped_0.json"]  # fold 0 = i % 3 == 0
    for name in ("summary.json", "per_class.md", "cumulative_iou.png", "settings.json"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert s["n_shapes"] == 2 and s["missing"] == [] and brief["n_shapes"] == 2
    for f in files:
        r = json.loads((out / "per_shape" / f).read_text())
        for k in ("iou", "precision", "recall", "init_iou", "all_ones_iou", "random_region_iou"):
            assert 0.0 <= r[k] <= 1.0, k
        assert r["init_s"] > 0 and r["refine_s"] > 0 and r["fold"] == 0 and r["model"].endswith("fold0.ckpt")
    assert "| **all** | 2 |" in (out / "per_class.md").read_text()
    # resume: nothing recomputed
    before = {p.name: p.stat().st_mtime_ns for p in (out / "per_shape").glob("*.json")}
    assert eval_run(out, "--fold", "0", "--init", "learned", "--checkpoint", str(fold_models / "fold{fold}.ckpt")) == 0
    assert "0 to do" in capsys.readouterr().err
    assert before == {p.name: p.stat().st_mtime_ns for p in (out / "per_shape").glob("*.json")}
    # other settings into the same folder: refused; --force recomputes
    assert eval_run(out, "--fold", "0", "--init", "none", "--refine", "off") == 2
    assert "other settings" in capsys.readouterr().err
    assert eval_run(out, "--fold", "0", "--init", "learned", "--checkpoint", str(fold_models / "fold{fold}.ckpt"), "--force") == 0
    assert all(before[p.name] != p.stat().st_mtime_ns for p in (out / "per_shape").glob("*.json"))


def test_trivial_settings_reproduce_independent_truths(eval_run, tmp_path):
    from mmpartial.data.synthetic import make_benchmark
    from mmpartial.operators import lumped_mass

    out = tmp_path / "none"
    assert eval_run(out, "--init", "none", "--refine", "off") == 0
    samples = {s.name: s for s in make_benchmark(seed=0, n_classes=2, poses_per_class=1, partials_per_pose=3,
                                                  n_vertices=700)}
    recs = [json.loads(p.read_text()) for p in (out / "per_shape").glob("*.json")]
    assert len(recs) == 6
    for r in recs:
        s = samples[r["name"]]
        m = lumped_mass(s.full.V, s.full.F)
        truth = m[s.gt_full].sum() / m.sum()  # IoU of the whole shape = the region's area fraction
        assert r["iou"] == pytest.approx(truth, abs=1e-9) and r["all_ones_iou"] == pytest.approx(truth, abs=1e-9)
        assert r["recall"] == pytest.approx(1.0)
    out = tmp_path / "dilate"
    assert eval_run(out, "--init", "gt-corrupt", "--refine", "off", "--gt_corrupt.kind", "dilate") == 0
    for p in (out / "per_shape").glob("*.json"):
        r = json.loads(p.read_text())
        assert r["recall"] == pytest.approx(1.0) and r["precision"] < 1.0  # a dilation contains the truth


def test_shards_and_jobs_merge_to_the_whole(eval_run, tmp_path, capsys):
    whole, a, b = tmp_path / "whole", tmp_path / "a", tmp_path / "b"
    common = ["--init", "gt-corrupt", "--gt_corrupt.kind", "blob", "--refine", "dual"]
    assert eval_run(whole, *common) == 0
    assert eval_run(a, *common, "--shard", "0/2", "--jobs", "2") == 0
    assert eval_run(b, *common, "--shard", "1/2") == 0
    assert "shard done" in capsys.readouterr().out
    na, nb = len(list((a / "per_shape").glob("*.json"))), len(list((b / "per_shape").glob("*.json")))
    assert (na, nb) == (3, 3) and not (a / "summary.json").exists()
    merged = tmp_path / "merged"
    assert eval_script.main(["--merge", str(a), str(b), "--out", str(merged)]) == 0
    sw = json.loads((whole / "summary.json").read_text())
    sm = json.loads((merged / "summary.json").read_text())
    assert sm["n_shapes"] == 6 and sm["missing"] == []
    for k in ("iou", "init_iou", "random_region_iou"):
        assert sm["mean"][k] == pytest.approx(sw["mean"][k], abs=1e-6), k
    report = tmp_path / "report"
    assert eval_script.main(["--collect", str(whole), str(merged), "--labels", "w", "m", "--out", str(report)]) == 0
    rep = json.loads((report / "summary.json").read_text())
    assert set(rep["settings"]) == {"w", "m"} and rep["settings"]["m"]["n_shapes"] == 6
    assert (report / "cumulative_iou.png").is_file() and (report / "w" / "per_class.md").is_file()
    # panels: one per argument; a label that was not collected is a clear error
    assert eval_script.main(["--collect", str(whole), str(merged), "--labels", "w", "m", "--panels", "w", "m",
                             "--out", str(tmp_path / "report2")]) == 0
    from PIL import Image

    w1 = Image.open(report / "cumulative_iou.png").size[0]
    assert Image.open(tmp_path / "report2" / "cumulative_iou.png").size[0] > 1.8 * w1
    assert eval_script.main(["--collect", str(whole), "--labels", "w", "--panels", "w,x",
                             "--out", str(tmp_path / "report3")]) == 2


def test_onnx_init_and_bad_settings(eval_run, fold_models, tmp_path, capsys):
    out = tmp_path / "onnx"
    assert eval_run(out, "--fold", "1", "--init", "onnx", "--refine", "off", "--onnx", str(fold_models / "fold{fold}.onnx")) == 0
    r = json.loads((out / "summary.json").read_text())
    assert r["n_shapes"] == 2 and r["mean"]["iou"] == pytest.approx(r["mean"]["init_iou"])
    assert eval_run(tmp_path / "x", "--init", "learned", "--checkpoint", str(tmp_path / "none{fold}.ckpt")) == 2
    assert "no such model file" in capsys.readouterr().err
    assert eval_run(tmp_path / "x", "--init", "multistart", "--refine", "off") == 2
    assert eval_run(tmp_path / "x", "--fold", "5") == 2
    assert eval_run(tmp_path / "x", "--no_such_key", "1") == 2
    assert "unknown setting" in capsys.readouterr().err


def test_folds_can_be_added_to_a_folder(eval_run, fold_models, tmp_path, capsys):
    out = tmp_path / "grow"
    ck = ["--init", "learned", "--refine", "off", "--checkpoint", str(fold_models / "fold{fold}.ckpt")]
    assert eval_run(out, "--fold", "0", *ck) == 0
    capsys.readouterr()
    assert eval_run(out, "--fold", "all", *ck) == 0
    assert "2 already done, 4 to do" in capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    assert s["n_shapes"] == 6 and sorted(s["per_fold"]) == ["0", "1", "2"] and s["missing"] == []
    # a different model for fold 1: its shapes are recomputed, the others kept
    import shutil

    other = tmp_path / "m"
    other.mkdir()
    for f in range(3):
        shutil.copyfile(fold_models / f"fold{f}.ckpt", other / f"fold{f}.ckpt")
    shutil.copyfile(fold_models / "fold2.ckpt", other / "fold1.ckpt")
    assert eval_run(out, "--fold", "all", "--init", "learned", "--refine", "off",
               "--checkpoint", str(other / "fold{fold}.ckpt")) == 0
    assert "4 already done, 2 to do" in capsys.readouterr().err


def test_dask_cluster_gives_the_same_records(eval_run, fold_models, tmp_path):
    """backend dask on a local 2-worker cluster (processes): per-shape records equal the serial run's."""
    pytest.importorskip("dask.distributed")
    serial, dask = tmp_path / "serial", tmp_path / "dask"
    common = ["--init", "learned", "--checkpoint", str(fold_models / "fold{fold}.ckpt"), "--refine", "off",
              "--fold", "all"]
    assert eval_run(serial, *common) == 0
    assert eval_run(dask, *common, "--backend", "dask", "--scheduler", "local:2") == 0
    skip = {"init_s", "refine_s", "total_s", "init_operator_s", "init_network_s"}
    a = {p.name: json.loads(p.read_text()) for p in (serial / "per_shape").glob("*.json")}
    b = {p.name: json.loads(p.read_text()) for p in (dask / "per_shape").glob("*.json")}
    assert a.keys() == b.keys() and len(a) == 6
    for name in a:
        assert {k: v for k, v in a[name].items() if k not in skip} == {k: v for k, v in b[name].items()
                                                                      if k not in skip}, name
    assert eval_run(tmp_path / "x", *common, "--backend", "ray") == 2  # unknown backend: a clear error


def test_a_spectral_refinement_after_the_view_step_records_what_placed_each_pair(eval_run, tmp_path):
    """``--refine dual`` with the view step (as ``mmpartial localize --init multistart`` runs it): a pair
    the view step places has no refinement record, only the view step's (session 13: this crashed)."""
    out = tmp_path / "views"
    assert eval_run(out, "--init", "gt-corrupt", "--refine", "dual", "--views", "rigid",
                    "--view", "{n_views: 8, n_angles: 4}") == 0
    recs = [json.loads(p.read_text()) for p in (out / "per_shape").glob("*.json")]
    assert len(recs) == 6
    for r in recs:
        assert r["views_region"] in ("rigid", "view") and "refine_cost" not in r and 0.0 <= r["iou"] <= 1.0
