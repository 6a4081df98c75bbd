"""What the resumable experiment scripts share: their per-pair JSON-lines records and their command line.

A script writes one JSON line per (pair, setting) as it goes, skips what its lines already hold when
it is run again, and is sharded by ``--shard i/n`` (pair j goes to shard j mod n).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def shard(spec: str) -> tuple[int, int]:
    """``"i/n"`` -> (i, n) with 0 <= i < n."""
    i, n = (int(x) for x in spec.split("/"))
    if not 0 <= i < n:
        raise SystemExit(f"--shard {spec}: need 0 <= i < n")
    return i, n


def done(lines: Path, *fields: str) -> set:
    """The ``fields`` tuples of the records already in ``lines`` (empty when it does not exist)."""
    if not lines.is_file():
        return set()
    return {tuple(r[f] for f in fields) for r in map(json.loads, lines.open())}


def run_summary_main(doc: str, run, summary, argv=None) -> int:
    """``SCRIPT run [--shard i/n]`` calls ``run(shard)``; ``SCRIPT summary`` prints ``summary()``."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary"])
    p.add_argument("--shard", default="0/1")
    a = p.parse_args(argv)
    if a.command == "run":
        run(a.shard)
    else:
        print(json.dumps(summary(), indent=1))
    return 0
