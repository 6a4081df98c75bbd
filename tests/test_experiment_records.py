"""experiments/records.py: the resumable, sharded per-pair runner the experiment scripts share."""
import json
import sys
from pathlib import Path
from types import SimpleNamespace

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from experiments.records import run_pairs  # noqa: E402


def _items(n):
    return [(SimpleNamespace(name=f"pair{j}"), "model.ckpt") for j in range(n)]


def _record(which, s, ckpt):
    return {"set": which, "name": s.name, "checkpoint": ckpt}


def test_run_pairs_shards_and_resumes(tmp_path, capsys):
    lines = tmp_path / "rows.jsonl"
    run_pairs(lines, "demo", _items(5), _record, "1/2", lambda row: (row["checkpoint"],))
    assert [json.loads(x)["name"] for x in lines.open()] == ["pair1", "pair3"]
    run_pairs(lines, "demo", _items(5), _record, "0/1", lambda row: ())
    names = [json.loads(x)["name"] for x in lines.open()]
    assert sorted(names) == [f"pair{j}" for j in range(5)] and len(names) == 5
    assert "demo pair1 model.ckpt" in capsys.readouterr().out
