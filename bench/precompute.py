"""Operator precompute of a training's pairs in one process against ``data.precompute_jobs`` processes.

    python bench/precompute.py [--pairs 24] [--jobs 2]      # -> bench/results/precompute.json

Builds a :class:`~mmpartial.models.dataset.PairDataset` of ``--pairs`` engine pairs (toy pairs when
the data is absent; TOSCA poses of the engine recipe's subjects, stretch 0.15, pair seed 9000, at
``configs/train/engine.yaml``'s working resolution) twice, each into its own empty operator cache:
with ``jobs=1`` (the baseline) and with ``--jobs``, in the same run, and records the seconds, the
ratio, the load average and the machine. The pairs themselves (the engine's partial shapes) are made
once, before either timing.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mmpartial.cache import OperatorCache  # noqa: E402
from mmpartial.models.dataset import PairDataset  # noqa: E402
from mmpartial.models.training import load_settings, machine  # noqa: E402

CONFIG = REPO / "configs" / "train" / "engine.yaml"


def samples(cfg, n: int):
    """``n`` engine pairs of the recipe's subjects (toy pairs without the data)."""
    from mmpartial.data.sources import engine_pairs
    from mmpartial.models.datamodule import source_subjects

    try:
        subjects = source_subjects(cfg.data)
    except (OSError, FileNotFoundError):
        subjects = {}
    if not subjects:
        from mmpartial.models.toy import toy_samples

        return toy_samples(n), "toy pairs (no TOSCA data)"
    per = max(1, -(-n // len(subjects)))
    return engine_pairs(subjects, per, 9000, settings=cfg.data.sources.partiality, stretch=0.15)[:n], \
        "engine pairs of the TOSCA subjects (seed 9000, stretch 0.15)"


def timed(pairs, settings, jobs: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        PairDataset(pairs, settings, OperatorCache(Path(d)), jobs=jobs)
        return time.perf_counter() - t0


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pairs", type=int, default=24)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", default=str(REPO / "bench" / "results" / "precompute.json"))
    a = p.parse_args(argv)
    cfg = load_settings(CONFIG, [])
    pairs, what = samples(cfg, a.pairs)
    settings = cfg.data.working()
    base = timed(pairs, settings, 1)
    par = timed(pairs, settings, a.jobs)
    out = {"command": "python bench/precompute.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "pairs": len(pairs), "what": what, "working": {"n_full": settings.n_full, "n_partial": settings.n_partial,
                                                          "k": settings.k},
           "seconds_one_process": base, f"seconds_{a.jobs}_processes": par, "ratio": par / base,
           "seconds_per_pair_one_process": base / len(pairs), "loadavg_at_end": os.getloadavg(), "machine": machine()}
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
