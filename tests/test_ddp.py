"""Lightning DDP on CPU (gloo, 2 processes) trains exactly like one process with the same global batch."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tests" / "scripts" / "ddp_toy.py"


def _train(out: Path, *args):
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
    r = subprocess.run([sys.executable, str(SCRIPT), str(out), *args], capture_output=True, text=True, env=env,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]


@pytest.mark.slow
def test_ddp_two_processes_match_one_process_with_the_same_global_batch(tmp_path):
    _train(tmp_path / "ddp", "--devices", "2", "--strategy", "ddp")
    _train(tmp_path / "one", "--devices", "1", "--accumulate", "2")
    ddp = [json.loads((tmp_path / "ddp" / f"losses_rank{r}.json").read_text()) for r in (0, 1)]
    one = json.loads((tmp_path / "one" / "losses_rank0.json").read_text())
    assert ddp[0]["start"] == pytest.approx(one["start"], abs=1e-9)  # the same initial weights
    # rank r takes pairs r, r + 2, ...; one process sees them in order (each loss divided by 2)
    assert [i for i, _ in ddp[0]["steps"]] == [0, 2, 4, 6] and [i for i, _ in ddp[1]["steps"]] == [1, 3, 5, 7]
    by_pair = {i: v for r in ddp for i, v in r["steps"]}
    for i, v in one["steps"]:
        assert 2 * v == pytest.approx(by_pair[i], rel=1e-5, abs=1e-5), f"loss of pair {i}"
    a = torch.load(tmp_path / "ddp" / "weights.pt")
    b = torch.load(tmp_path / "one" / "weights.pt")
    assert max(float((a[k] - b[k]).abs().max()) for k in a) < 1e-5
    from mmpartial.models.lightning import OverlapModule

    m = OverlapModule.load_from_checkpoint(tmp_path / "ddp" / "last.ckpt", map_location="cpu")
    assert all(torch.equal(m.state_dict()[k], a[k]) for k in a)
