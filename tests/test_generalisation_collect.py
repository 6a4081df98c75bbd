"""reports/generalisation/collect.py keeps the committed rows of settings whose runs are not here."""
import importlib.util
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _collect():
    spec = importlib.util.spec_from_file_location("collect", REPO / "reports" / "generalisation" / "collect.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _record(name, iou):
    return {"name": name, "iou": iou, "precision": 1.0, "recall": iou, "init_iou": iou, "all_ones_iou": 0.5,
            "random_region_iou": 0.4, "total_s": 1.0, "model": "m.ckpt"}


def _tree(tmp_path):
    runs, sets, out = tmp_path / "runs" / "eval", tmp_path / "ood", tmp_path / "out"
    folder = runs / "loso_v7" / "cat" / "learned-off" / "per_shape"
    folder.mkdir(parents=True)
    (folder / "cat0_cut0.json").write_text(json.dumps(_record("cat0_cut0", 0.7)))
    (sets / "cat").mkdir(parents=True)
    (sets / "cat" / "meta.jsonl").write_text(json.dumps({"name": "cat0_cut0", "kind": "cut"}) + "\n")
    out.mkdir()
    old = {"setting": "loso_network", "subject": "dog", "kind": "scan", **_record("dog0_scan0", 0.3)}
    (out / "per_shape.jsonl").write_text(json.dumps(old) + "\n")
    (out / "validation_curves.json").write_text(json.dumps({"curves": {"loso/train/dog": [{"epoch": 0, "val_iou": 0.5}]}}))
    return ["--runs", str(runs), "--sets", str(sets), "--out", str(out)], out


def test_settings_without_runs_keep_their_committed_rows(tmp_path):
    args, out = _tree(tmp_path)
    assert _collect().main(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kept"] == ["loso_network"]
    assert summary["settings"]["loso_network"]["iou"] == 0.3
    assert summary["settings"]["loso_v7_network"]["per_kind"]["cut"]["iou"] == 0.7
    rows = [json.loads(line) for line in (out / "per_shape.jsonl").read_text().splitlines()]
    assert {r["setting"] for r in rows} == {"loso_network", "loso_v7_network"}
    curves = json.loads((out / "validation_curves.json").read_text())["curves"]
    assert "loso/train/dog" in curves


def test_fresh_rebuilds_from_the_runs_alone(tmp_path):
    args, out = _tree(tmp_path)
    assert _collect().main(args + ["--fresh"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert "loso_network" in summary["missing"] and summary["kept"] == []
    assert "loso/train/dog" not in json.loads((out / "validation_curves.json").read_text())["curves"]
