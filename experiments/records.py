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


def pending(items, spec: str, finished: set, key):
    """The items of this shard (``spec`` "i/n": item j goes to shard j mod n) whose ``key(item)`` is
    not yet among ``finished`` records."""
    i, n = shard(spec)
    for j, item in enumerate(items):
        if j % n == i and key(item) not in finished:
            yield item


def run_pairs(lines: Path, which: str, items, record, spec: str, shown) -> None:
    """Append ``record(which, sample, checkpoint)`` for each pending (sample, checkpoint) of ``items`` in
    this shard to ``lines``, one JSON line a pair, and log ``shown(row)`` (a tuple) beside its name."""
    finished = done(lines, "set", "name")
    with lines.open("a") as f:
        for s, ckpt in pending(items, spec, finished, lambda t: (which, t[0].name)):
            row = record(which, s, ckpt)
            print(json.dumps(row), file=f, flush=True)
            print(which, s.name, *shown(row), flush=True)


def choose_on_grid(grid, rows: list, value) -> tuple[float, dict]:
    """(the grid value ``t`` of highest mean ``value(row, t)`` over ``rows``, ties to the smaller; the
    mean at each grid value) -- how the experiments choose a bound on their choosing pairs."""
    import numpy as np

    means = {t: float(np.mean([value(r, t) for r in rows])) for t in grid}
    return max(grid, key=lambda t: (round(means[t], 12), -t)), means


def group_rule(groups: dict, per_set: dict, candidates, base: str, gain: float, loss: float) -> tuple[str, dict]:
    """(the candidate of highest mean in ``groups["choosing"]``, the rule: {"<group> gain >= <gain>": its
    mean at least ``gain`` above ``base``'s in each group, "<set> loss <= <loss>": at most ``loss`` below
    it in each set}); ``groups`` / ``per_set``: name -> {candidate or ``base``: mean IoU}."""
    pick = max(candidates, key=lambda v: groups["choosing"][v])
    rule = {f"{g} gain >= {gain}": b[pick] - b[base] >= gain for g, b in groups.items()}
    rule |= {f"{s} loss <= {loss}": b[pick] - b[base] >= -loss for s, b in per_set.items()}
    return pick, rule


def write_summary(out: dict, rule: dict, rows: list, path: Path) -> dict:
    """``out`` with its ``rule`` (name -> met), ``adopted`` (all met) and the median seconds of the
    records ``rows``, written to ``path`` as JSON; returns ``out``."""
    import numpy as np

    out["rule"], out["adopted"] = rule, all(rule.values())
    out["median_seconds"] = float(np.median([r["seconds"] for r in rows]))
    path.write_text(json.dumps(out, indent=1) + "\n")
    return out


def run_summary_main(doc: str, run, summary, argv=None, sets=None, allowed=None, extra=None) -> int:
    """``SCRIPT run [--shard i/n]`` calls ``run(shard)``; ``SCRIPT summary`` prints ``summary()``.

    With ``sets`` (names), ``run --set NAME`` calls ``run(NAME, shard)``; ``allowed(NAME)``, when
    given, returns None or the reason a set may not run yet (a test set before validation chose).
    ``extra``: {command: function of no arguments} for a script's other commands (e.g. ``baselines``)."""
    extra = extra or {}
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("command", choices=["run", "summary", *extra])
    p.add_argument("--shard", default="0/1")
    if sets:
        p.add_argument("--set", choices=list(sets), default=sets[0])
    a = p.parse_args(argv)
    if a.command in extra:
        extra[a.command]()
        return 0
    if a.command == "summary":
        print(json.dumps(summary(), indent=1))
        return 0
    if not sets:
        run(a.shard)
        return 0
    reason = allowed(a.set) if allowed else None
    if reason:
        raise SystemExit(reason)
    run(a.set, a.shard)
    return 0


def validation_gate(summary: Path, *keys: str, test: str = "cuts"):
    """An ``allowed`` for :func:`run_summary_main`: set ``test`` runs only once the JSON ``summary``
    holds a true value at ``keys`` (the validation's verdict, written by the script's ``summary``)."""

    def allowed(which: str):
        if which != test:
            return None
        value = json.loads(summary.read_text()) if summary.is_file() else {}
        for k in keys:
            value = value.get(k, {}) if isinstance(value, dict) else {}
        return None if value is True else f"{test} runs only after the validation passed ({summary.name}: " \
                                           f"{'.'.join(keys)} is not true; run summary first)"

    return allowed


def verdict_gate(summary: Path, key: str, test: str):
    """An ``allowed`` for :func:`run_summary_main`: set ``test`` runs only once the JSON ``summary`` holds
    the validation's verdict under ``key`` (whatever it is: a test reading after the decision)."""

    def allowed(which: str):
        if which != test or (summary.is_file() and key in json.loads(summary.read_text())):
            return None
        return f"{test} runs only after the validation's verdict (run the validation sets, then summary)"

    return allowed
