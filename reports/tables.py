"""README tables generated from committed JSON.

    python reports/tables.py            # rewrite every generated block of README.md
    python reports/tables.py --check    # exit 1 if a block differs from what its JSON gives

A generated block sits between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->`` in README.md;
``TABLES[NAME]`` renders it from the JSON file it names. ``tests/test_readme_tables.py`` runs the
check, so a README number cannot drift from its JSON.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
KINDS = ("cut", "holes", "scan", "mixed")


def _f(x) -> str:
    return "" if x is None else f"{x:.3f}"


def _load(rel: str) -> dict:
    return json.loads((REPO / rel).read_text())


def generalisation() -> str:
    s = _load("reports/generalisation/summary.json")["settings"]
    rows = ["| setting | pairs | mean IoU | " + " | ".join(KINDS) + " | worst subject | all-ones | random region |",
            "| --- | --- | --- | " + " | ".join("---" for _ in KINDS) + " | --- | --- | --- |"]
    for name, v in s.items():
        kinds = [_f(v["per_kind"].get(k, {}).get("iou")) for k in KINDS]
        base = [_f(v["per_kind"].get(k, {}).get("all_ones_iou")) for k in KINDS]
        rows.append(f"| {name} | {v['n_pairs']} | **{_f(v['iou'])}** | " + " | ".join(kinds)
                    + f" | {_f(v['min_subject_iou'])} | {_f(v['all_ones_iou'])} | {_f(v['random_region_iou'])} |")
        rows.append(f"| ↳ all-ones per kind | | | " + " | ".join(base) + " | | | |")
    return "\n".join(rows)


def generalisation_subjects() -> str:
    s = _load("reports/generalisation/summary.json")["settings"]
    names = [n for n in ("loso_network", "loso_zoomout", "loso_dual") if n in s]
    subjects = sorted(s[names[0]]["per_subject"]) if names else []
    rows = ["| subject | " + " | ".join(names) + " | all-ones | random region |",
            "| --- | " + " | ".join("---" for _ in names) + " | --- | --- |"]
    for sub in subjects:
        first = s[names[0]]["per_subject"][sub]
        rows.append(f"| {sub} | " + " | ".join(_f(s[n]["per_subject"].get(sub, {}).get("iou")) for n in names)
                    + f" | {_f(first['all_ones_iou'])} | {_f(first['random_region_iou'])} |")
    return "\n".join(rows)


TABLES = {"generalisation": generalisation, "generalisation_subjects": generalisation_subjects}
_BLOCK = re.compile(r"(<!-- table:(?P<name>[\w-]+) -->\n)(?P<body>.*?)(\n<!-- /table:(?P=name) -->)", re.S)


def render(text: str) -> tuple[str, list[str]]:
    """(text with every block regenerated, names of blocks whose content changed)."""
    changed = []

    def sub(m):
        body = TABLES[m.group("name")]()
        if body != m.group("body"):
            changed.append(m.group("name"))
        return m.group(1) + body + m.group(4)

    return _BLOCK.sub(sub, text), changed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true")
    p.add_argument("--readme", default=str(REPO / "README.md"))
    a = p.parse_args(argv)
    path = Path(a.readme)
    text, changed = render(path.read_text())
    if a.check:
        if changed:
            print(f"{path}: generated tables out of date: {changed} (run python reports/tables.py)", file=sys.stderr)
            return 1
        return 0
    path.write_text(text)
    print(f"{path}: regenerated {changed or 'nothing (up to date)'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
