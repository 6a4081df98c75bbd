"""The pair sets the session-9 studies run on, each as (name, kind, checkpoint, partial, full, gt_full):

* ``procedural``: engine partials of the 6 procedural subjects (``reports/generalisation/validate.py``'s
  synthetic set, 8 per subject, seed 1000), shipped model: subjects it never saw;
* ``noisy``: engine partials of every kind, with the engine's noise, 4 per subject of the procedural
  and the 8 real subjects (``refine_mode_noise.draws``), shipped model. Its 24 procedural pairs are
  the very pairs of ``procedural`` (same names and meshes): ``procedural`` + ``noisy`` are 80 distinct
  pairs, not 104; the choices made on them were re-made on the 80 in session 13
  (``experiments/distinct_pairs.py``), and new studies should drop the repeats
  (:func:`distinct_samples`);
* ``clean``: the 32 nested validation pairs (noise-free engine cuts of the SHREC'16 null shapes),
  nested fold-0 checkpoint;
* ``cuts``: the 120 SHREC'16 CUTS shapes, each with its fold's nested checkpoint (a test set: it
  reports, it chooses nothing).
"""
from __future__ import annotations

import functools
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "reports" / "generalisation"))

SETS = ("procedural", "noisy", "clean", "cuts")


@functools.lru_cache(maxsize=None)
def initializer(checkpoint):
    """The network of ``checkpoint``, loaded once per process."""
    from mmpartial.inference import make_initializer

    return make_initializer(checkpoint)


def samples(which: str):
    """The pairs of set ``which`` in a fixed order (see the module docstring)."""
    from mmpartial.inference import SHIPPED_DIR

    shipped = SHIPPED_DIR / "default.ckpt"
    if which == "procedural":
        from validate import validation_sets

        from mmpartial.cache import OperatorCache

        for s in validation_sets(REPO.parent / "shared" / "data", OperatorCache())["synthetic"]:
            yield s.name, s.meta["kind"], shipped, s.partial, s.full, s.gt_full
    elif which == "noisy":
        from validate import SETTINGS

        from experiments.refine_mode_noise import draws

        for _, s in draws(levels=(SETTINGS["noise"],)):
            yield s.name, s.meta["kind"], shipped, s.partial, s.full, s.gt_full
    elif which == "clean":
        from experiments.refine_k import CHECKPOINT, pairs

        for s in pairs():
            yield s.name, "cut", CHECKPOINT, s.partial, s.full, s.gt_full
    elif which == "cuts":
        for s, ckpt in cuts_items():
            yield s.name, "cut", ckpt, s.partial, s.full, s.gt_full
    else:
        raise ValueError(f"unknown pair set {which!r}; known: {SETS}")


def cuts_items():
    """(Sample, its fold's nested checkpoint) of the 120 SHREC'16 CUTS shapes, in ``list_cuts`` order (a test set)."""
    from mmpartial.data.shrec16 import list_cuts, load_sample

    root = REPO.parent / "shared" / "data" / "shrec16"
    for n in list_cuts(root):
        s = load_sample(root, n)
        yield s, REPO / "checkpoints" / f"nested_fold{s.fold}.ckpt"


KINDS = ("cut", "holes", "scan", "mixed")


def kind_of(name: str) -> str:
    """The partiality kind a pair's name carries (``<subject>_t6000_<kind><i>_s<seed>``, engine cuts
    ``<class>_cut<i>_s<seed>``); anything else (a CUTS shape) is a cut."""
    return next((k for k in KINDS if f"_{k}" in name), "cut")


def loso_items():
    """(Sample, its subject's leave-one-subject-out model) of the protocol's 128 test pairs
    (``runs/ood/<subject>``, subjects in alphabetical order; the models restored to ``runs/loso_v5/ckpt/`` by
    ``reports/generalisation/loso_checkpoints.py restore``). A test set."""
    from mmpartial.data.pairs import load_pairs

    for sub in sorted(p.name for p in (REPO / "runs" / "ood").iterdir() if p.is_dir()):
        ckpt = REPO / "runs" / "loso_v5" / "ckpt" / f"loso_{sub}.ckpt"
        for s in load_pairs(REPO / "runs" / "ood" / sub):
            yield s, ckpt


def distinct_samples(which: str) -> list:
    """The pairs of ``which`` (:func:`samples`); for ``noisy`` without its repeats of ``procedural`` pairs."""
    twice = {it[0] for it in samples("procedural")} if which == "noisy" else set()
    return [it for it in samples(which) if it[0] not in twice]


def as_sample(name, kind, partial, full, gt):
    """One pair of :func:`samples` (without its checkpoint) as a :class:`mmpartial.data.Sample`: ground
    truth on the full shape only (no correspondence), ``meta`` its kind."""
    import numpy as np

    from mmpartial.data import Sample

    n = partial.n_vertices
    return Sample(name=name, cls=kind, partial=partial, full=full, gt_full=gt, gt_partial=np.ones(n, bool),
                  corr=np.full(n, -1, np.int64), meta={"kind": kind})


def fresh_engine_pairs(procedural: bool, seed: int, procedural_seed: int, per_procedural: int, per_real: int):
    """Fresh training-side engine samples in a fixed order, with the validation sets' partiality
    settings: of the procedural subjects ``synthetic_subjects(procedural_seed)``, ``per_procedural`` a
    subject, or of the real TOSCA poses, ``per_real`` a subject (partial and full in different poses)."""
    from validate import SETTINGS

    from mmpartial.cache import OperatorCache
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, load_subjects, synthetic_subjects

    st = PartialitySettings.from_dict(SETTINGS)
    if procedural:
        return engine_pairs(synthetic_subjects(procedural_seed), per_procedural, seed, settings=st)
    data = REPO.parent / "shared" / "data"
    real = load_subjects(data / "tosca" / "tosca_hires_76.tar.xz", None, 6000, OperatorCache())
    return engine_pairs(real, per_real, seed, settings=st, null_share=0.0)
