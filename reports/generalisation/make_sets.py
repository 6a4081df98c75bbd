"""Write the out-of-distribution test sets of the generalisation protocol in the pair format.

    python reports/generalisation/make_sets.py --out runs/ood [--per-kind 4] [--seed 7]

For every subject: ``per_kind`` engine partials of each kind (cut, holes, scan, mixed) of a TOSCA
pose against *another* pose of the same subject (never the SHREC'16 null shape, never a CUTS shape),
drawn with ``seed`` (training uses seeds 0 and 1000: the draws differ). Each subject goes to
``OUT/<subject>/`` (shapes/ + maps/ + meta.jsonl, one line per pair: kind, area fraction, motion).
Under leave-one-subject-out the model tested on ``OUT/<subject>`` never saw that subject at all.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mmpartial.cache import OperatorCache
from mmpartial.data.pairs import write_pairs
from mmpartial.data.partiality import KINDS, PartialitySettings
from mmpartial.data.sources import SUBJECTS, engine_pairs, load_subjects

REPO = Path(__file__).resolve().parents[2]
# the test-side partiality: the engine's defaults plus a little noise, as in training
TEST_SETTINGS = {"n_vertices": [400, 3000], "noise": 0.1}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/ood")
    p.add_argument("--per-kind", type=int, default=4)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--subjects", default=",".join(SUBJECTS))
    p.add_argument("--data", default=str(REPO.parent / "shared" / "data"))
    a = p.parse_args(argv)
    subjects = load_subjects(Path(a.data) / "tosca" / "tosca_hires_76.tar.xz", None, 6000, OperatorCache(),
                             a.subjects.split(","))
    settings = PartialitySettings.from_dict(TEST_SETTINGS)
    for name, sub in subjects.items():
        samples = engine_pairs({name: sub}, a.per_kind * len(KINDS), a.seed, settings=settings, null_share=0.0)
        out = Path(a.out) / name
        write_pairs(out, samples)
        with open(out / "meta.jsonl", "w") as fh:
            for s in samples:
                fh.write(json.dumps({"name": s.name, "subject": name, **s.meta}) + "\n")
        print(f"{out}: {len(samples)} pairs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
