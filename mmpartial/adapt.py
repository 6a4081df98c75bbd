"""Template adaptation: the overlap network fine-tuned on partial shapes of the user's own full shape.

On SHREC'16 CUTS each class has one full shape, present in every training fold: the network learns
"which part of this mesh" and scores 0.83 there; on a full shape it has never seen it falls to about
the all-ones mask (issue 12, docs/generalisation.md "Memorisation"). The full shape is an input at
test time, so the network can be taught *that* mesh before it sees the partial: the partiality
engine (:func:`mmpartial.data.partiality.make_partial`) draws cuts, holes, single-view scans and
mixtures of the full shape itself, each re-meshed, noised and moved, with an exact ground truth
("self-pairs"), and a few hundred steps of the training loss on them (mask losses and the
correspondence loss of :class:`mmpartial.models.lightning.OverlapModule`, the checkpoint's own loss
settings) adapt a copy of the network. Neither the user's partial nor any ground truth of it enters
the adaptation; the network then predicts the pair as usual. One adaptation serves every partial
of the same full shape (memoised per process, and kept in an :class:`mmpartial.cache.OperatorCache`
entry keyed by the mesh, the checkpoint's sha256, the settings and this module's source).

* :class:`AdaptConfig`: the settings (validated; unknown keys refused by :meth:`AdaptConfig.from_dict`);
* :func:`self_pairs` ``(full, config) -> [Sample]``;
* :func:`adapt_net` ``(net, settings, full, config, hyper) -> OverlapNet`` (a copy; ``net`` is unchanged);
* :class:`TemplateAdapter` ``(checkpoint, config, cache).initializer(full) -> TorchInitializer``.

The defaults (24 self-pairs, 250 steps, lr 3e-4) were chosen on 16 procedural validation pairs
(``experiments/template_adapt_grid.py``; ``reports/eval/nested/template_adapt.json`` → ``grid``).
Cost (2-core machine, working resolution 2000 / 1000 vertices; the grid's records): about 0.2 s a
step and 0.17 s a self-pair; a median of 50-75 s a full shape for the defaults in the session-14 runs
(``template_adapt.json``, ``loso_v7_adapt.json``), once per full shape.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from .data.partiality import PartialitySettings, make_partial
from .data.sources import KINDS
from .inference import ModelError
from .mesh import Mesh

log = logging.getLogger(__name__)


class AdaptError(ModelError):
    """Settings or a model that template adaptation cannot use (says which and why)."""


@dataclass(frozen=True)
class AdaptConfig:
    """Settings of template adaptation.

    n_pairs: self-pairs drawn from the full shape (kinds cycled: cut, holes, scan, mixed);
    steps: optimiser steps, one self-pair each (drawn at random); lr, weight_decay: AdamW;
    seed: of the draws and of the step order (the result is deterministic for a seed);
    partiality: :class:`~mmpartial.data.partiality.PartialitySettings` of the self-pairs as a dict
    (default: the training recipe's, re-meshed to 400-3000 vertices with noise 0.1).
    """

    n_pairs: int = 24
    steps: int = 250
    lr: float = 3e-4
    weight_decay: float = 1e-4
    seed: int = 0
    partiality: dict = field(default_factory=lambda: {"n_vertices": [400, 3000], "noise": 0.1})

    def __post_init__(self):
        for name in ("n_pairs", "steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise AdaptError(f"adapt {name} must be a positive integer, got {v!r}")
        if not float(self.lr) > 0:
            raise AdaptError(f"adapt lr must be positive, got {self.lr!r}")
        if not float(self.weight_decay) >= 0:
            raise AdaptError(f"adapt weight_decay must be >= 0, got {self.weight_decay!r}")
        self.partiality_settings()  # validates

    def partiality_settings(self) -> PartialitySettings:
        try:
            return PartialitySettings.from_dict(dict(self.partiality))
        except (TypeError, ValueError) as exc:
            raise AdaptError(f"adapt partiality: {exc}") from exc

    @classmethod
    def from_dict(cls, d: dict | None) -> "AdaptConfig":
        d = dict(d or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise AdaptError(f"unknown adapt settings {sorted(unknown)} (known: {sorted(names)})")
        return cls(**d)

    def key(self) -> dict:
        """Everything the adapted weights depend on among the settings (for cache keys)."""
        return dataclasses.asdict(self)


def self_pairs(full: Mesh, config: AdaptConfig) -> list:
    """``config.n_pairs`` engine partials of ``full`` against ``full`` (exact ground truth), kinds
    cycled through :data:`~mmpartial.data.sources.KINDS`; deterministic for ``config.seed``."""
    st = config.partiality_settings()
    return [make_partial(full, KINDS[i % len(KINDS)], [config.seed, i], st, full=full,
                         name=f"{full.name}_self_{KINDS[i % len(KINDS)]}{i}", cls="self")
            for i in range(config.n_pairs)]


def adapt_net(net, settings, full: Mesh, config: AdaptConfig, hyper: dict | None = None):
    """A copy of ``net`` (OverlapNet) fine-tuned on :func:`self_pairs` of ``full``.

    ``settings``: the network's :class:`~mmpartial.models.dataset.DataSettings` (working resolution);
    ``hyper``: the checkpoint's ``hyper_parameters`` (its ``loss`` and ``augment`` sections are used;
    absent: the training defaults). Returns the adapted network in eval mode.
    """
    from .models.dataset import PairDataset
    from .models.lightning import OverlapModule

    hyper = hyper or {}
    t0 = time.perf_counter()
    data = PairDataset(self_pairs(full, config), settings)
    module = OverlapModule(dict(getattr(net, "init_kwargs", None) or hyper.get("model") or {}),
                           hyper.get("loss") or {}, hyper.get("optim") or {}, hyper.get("augment") or {})
    module.net = copy.deepcopy(net).train()
    opt = torch.optim.AdamW(module.net.parameters(), lr=float(config.lr), weight_decay=float(config.weight_decay))
    with torch.random.fork_rng():
        torch.manual_seed(config.seed)
        order = torch.randint(len(data), (config.steps,))
        for i in order.tolist():
            loss, _ = module.training_loss(data[i])
            opt.zero_grad()
            loss.backward()
            opt.step()
    log.info("adapted the network to %s: %d self-pairs, %d steps, %.1f s", full.name, config.n_pairs,
             config.steps, time.perf_counter() - t0)
    return module.net.eval()


@functools.lru_cache(maxsize=1)
def _fingerprint() -> str:
    """:func:`mmpartial.cache.source_fingerprint` of the code the adapted weights depend on (this
    module, the engine, the training loss and the network)."""
    import sys

    from .cache import source_fingerprint
    from .data import partiality
    from .models import dataset, diffusionnet, lightning, overlap

    return source_fingerprint(sys.modules[__name__], partiality, dataset, diffusionnet, lightning, overlap)


class TemplateAdapter:
    """The network of ``checkpoint`` adapted to each full shape it is asked about.

    ``initializer(full)`` returns a :class:`~mmpartial.inference.TorchInitializer` with the network
    adapted to ``full``: from this object's memo (one entry per mesh), else from ``cache`` (an
    :class:`~mmpartial.cache.OperatorCache`, verified entries), else computed by :func:`adapt_net`.
    """

    adapts = True  # what :func:`mmpartial.pipeline.localize_pair` recognises it by (an initializer may be
    # any object with ``predict``, so the pipeline asks for this flag instead of a method of all of them)

    def __init__(self, checkpoint, config: AdaptConfig | None = None, cache=None, threshold: float = 0.5):
        from .inference import load_checkpoint

        path = Path(checkpoint)
        if path.suffix.lower() == ".onnx":
            raise AdaptError(f"{path}: template adaptation fine-tunes the network in torch; give its "
                             "checkpoint (.ckpt), not the ONNX file")
        self.net, self.settings, info = load_checkpoint(path)
        self.hyper = torch.load(path, map_location="cpu", weights_only=False)["hyper_parameters"]
        self.config = config or AdaptConfig()
        self.info = {**info, "adapt": self.config.key()}  # what summaries record of the model
        self.cache, self.threshold = cache, float(threshold)
        self._memo: dict = {}

    def _params(self) -> dict:
        return {"checkpoint_sha256": self.info["checkpoint_sha256"], "adapt": self.config.key(),
                "data": dataclasses.asdict(self.settings), "code": _fingerprint()}

    def adapted(self, full: Mesh):
        """The adapted OverlapNet for ``full`` (eval mode)."""
        from .cache import mesh_hash

        key = mesh_hash(full.V, full.F)
        if key in self._memo:
            return self._memo[key]

        def compute():
            net = adapt_net(self.net, self.settings, full, self.config, self.hyper)
            return {k: v.detach().cpu().numpy() for k, v in net.state_dict().items()}

        if self.cache is None:
            state = compute()
        else:
            names = set(self.net.state_dict())
            state = self.cache.get(full.V, full.F, "adapted_net", self._params(), compute,
                                   validate=lambda a: set(a) == names)
        net = copy.deepcopy(self.net)
        net.load_state_dict({k: torch.as_tensor(v) for k, v in state.items()})
        self._memo[key] = net.eval()
        return self._memo[key]

    def initializer(self, full: Mesh):
        """A :class:`~mmpartial.inference.TorchInitializer` of the network adapted to ``full``."""
        from .inference import TorchInitializer

        init = TorchInitializer(net=self.adapted(full), settings=self.settings, cache=self.cache,
                                threshold=self.threshold)
        init.info = {**self.info, "adapted_to": full.path or full.name}
        return init
