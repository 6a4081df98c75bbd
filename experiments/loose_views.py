"""What the session-18 view-choice studies share (``views_agreement.py``, ``views_scores.py``,
``views_consensus.py``): the view step's continued hypotheses of a pair it places by a loose single-view
fit, and their resumable run over a set of pairs."""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from experiments.records import done, pending

REPO = Path(__file__).resolve().parents[1]


@dataclass
class LooseFits:
    """Where the view step places a pair: ``share`` (single-view share), ``placed`` ("not single",
    "tight" or "view"), ``fit_score`` (the best fit's, None when not single); for "view" also the
    working copies ``p_w``, ``f_w`` the fits ran on, the ``fits`` (ViewMatch, lowest score first), their
    ``regions`` on the normalised full shape, and the ``config``; ``started``: the ``time.perf_counter()``
    at which the decision began (a record's seconds count from it)."""

    share: float
    placed: str
    fit_score: float | None = None
    p_w: object = None
    f_w: object = None
    fits: list = field(default_factory=list)
    regions: list = field(default_factory=list)
    config: object = None
    started: float = 0.0


def loose_fits(partial, full) -> LooseFits:
    """The view step's decision on the pair (as :func:`mmpartial.pipeline.localize_pair` makes it) and,
    where it places the pair by a loose single-view fit, the fit's continued hypotheses."""
    from mmpartial.pipeline import normalize_pair
    from mmpartial.views import ViewConfig, fit_views, single_view, view_region, working_copies

    started = time.perf_counter()
    vc = ViewConfig()
    p_n, f_n, _ = normalize_pair(partial, full)
    p_w, f_w = working_copies(p_n, f_n, vc)
    share, camera = single_view(p_w.V, p_w.F, vc)
    if share < vc.detect_fraction:
        return LooseFits(float(share), "not single", started=started)
    fits = fit_views(p_w.V, p_w.F, f_w.V, f_w.F, vc, camera=(share, camera))   # lowest score first
    if fits[0].score <= vc.gate(f_n.n_vertices):
        return LooseFits(float(share), "tight", fits[0].score, started=started)
    regions = [m.region if f_w is f_n else view_region(f_n.V, f_n.F, m.camera) for m in fits]
    return LooseFits(float(share), "view", fits[0].score, p_w, f_w, fits, regions, vc, started)


def record_head(lf: LooseFits, name: str, kind: str, model=None) -> tuple[dict, dict | None]:
    """(the head of a pair's record: name, kind, the ``model`` checkpoint relative to the repository when
    given, the single-view share; the whole record where the view step does not place the pair by a
    loose view, else None: the head, the placement, with a ``model`` the fit score where there is one,
    and the seconds since ``lf.started``)."""
    head = {"name": name, "kind": kind, **({"model": str(Path(model).relative_to(REPO))} if model else {}),
            "share": lf.share}
    if lf.placed == "view":
        return head, None
    extra = {"fit_score": lf.fit_score} if model is not None and lf.fit_score is not None else {}
    return head, {**head, "placed": lf.placed, **extra, "seconds": time.perf_counter() - lf.started}


def run_set(which: str, spec: str, lines, items, measure, shown) -> None:
    """Append ``{"set": which, **measure(item)}`` to ``lines`` for each pending item of this shard
    (items: (name, ...) tuples), printing the ``shown`` fields of each."""
    finished = done(lines, "set", "name")
    with lines.open("a") as f:
        for it in pending(items, spec, finished, lambda it: (which, it[0])):
            line = {"set": which, **measure(it)}
            print(json.dumps(line), file=f, flush=True)
            print(which, it[0], line["placed"], {k: round(line[k], 3) for k in shown if k in line}, flush=True)
