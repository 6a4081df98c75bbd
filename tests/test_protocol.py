"""The nested protocol (issue 16): for every CUTS fold, the validation set that chooses the checkpoint
shares no partial shape with the test fold and holds no CUTS partial at all."""
import functools
import json
from pathlib import Path

import pytest

from mmpartial.data.sources import SUBJECTS
from mmpartial.models import datamodule
from mmpartial.models.datamodule import split_roles, validation_mode
from mmpartial.models.train_settings import ConfigError, DataConfig, load_settings

REPO = Path(__file__).resolve().parents[1]
NESTED = REPO / "configs" / "train" / "nested.yaml"
DEFAULT = REPO / "configs" / "train" / "default.yaml"


def test_configs_name_their_protocol():
    assert validation_mode(load_settings(NESTED).data) == "engine"
    assert validation_mode(load_settings(DEFAULT).data) == "test_fold"  # historical, kept (see its comment)
    assert validation_mode(DataConfig(dataset="shrec16")) == "engine"  # a new config without the key is nested
    assert validation_mode(DataConfig(dataset="synthetic", validation="engine")) == "test_fold"
    with pytest.raises(ConfigError, match="data: validation must be one of"):
        load_settings(None, ["--data.validation", "fold"])


def test_nested_seed_is_used_by_no_other_draw():
    seed = load_settings(NESTED).data.nested.seed
    used = set()
    for path in (REPO / "configs" / "train").glob("*.yaml"):
        cfg = load_settings(path)
        if cfg.data.dataset == "sources":
            src = cfg.data.sources
            used |= {int(src.seed), int(src.seed) + 1000}  # engine training and validation draws
    assert used and seed not in used


def _hash(mesh):
    from mmpartial.cache import mesh_hash

    return mesh_hash(mesh.V, mesh.F)


@pytest.mark.parametrize("classes", [pytest.param(["cat", "wolf"], id="two-classes"),
                                     pytest.param(None, id="all-classes", marks=pytest.mark.slow)])
def test_nested_validation_never_touches_a_test_partial(shrec_root, monkeypatch, classes):
    """Default suite: two classes (30 cuts, about 15 s); slow: all 120 cuts (about 1 min)."""
    cfg = load_settings(NESTED, ["--data.root", str(shrec_root), "--data.classes", json.dumps(classes)])
    n_cls = len(classes or SUBJECTS)
    original = datamodule.load_samples
    loaded = functools.lru_cache(maxsize=1)(lambda: original(cfg.data, progress=False))
    monkeypatch.setattr(datamodule, "load_samples", lambda data, progress=True: loaded())
    all_cuts = {_hash(s.partial) for s in loaded()}
    assert len(all_cuts) == 15 * n_cls
    for fold in (0, 1, 2):
        train, val, test = split_roles(cfg.data, fold, progress=False)
        assert val is not test and len(test) == 5 * n_cls and len(train) == 10 * n_cls
        assert {s.fold for s in test} == {fold} and fold not in {s.fold for s in train}
        assert len(val) == 4 * n_cls and sorted({s.cls for s in val}) == sorted({s.cls for s in test})
        assert all(s.fold is None and not s.name.startswith("cuts") for s in val)
        assert all(s.meta["kind"] == "cut" for s in val)
        val_partials = {_hash(s.partial) for s in val}
        assert not val_partials & {_hash(s.partial) for s in test}  # no partial shared with the test fold
        assert not val_partials & all_cuts  # no CUTS partial of any fold
        # validation fulls are the null shapes, which every fold trains on anyway
        assert {_hash(s.full) for s in val} <= {_hash(s.full) for s in train}


def test_nested_refinement_settings_are_what_its_validation_chose():
    """configs/refine/nested.yaml holds the optimiser, working resolution and mask rule that
    reports/eval/nested/choices.py chose on the nested validation pairs (no CUTS partial)."""
    from mmpartial.align_settings import RefineConfig
    from mmpartial.settings import load

    cfg = load(RefineConfig, REPO / "configs" / "refine" / "nested.yaml")
    choices = json.loads((REPO / "reports" / "eval" / "nested" / "choices.json").read_text())
    assert "no CUTS partial" in choices["made_on"]
    chosen = choices["working_resolution_and_optimiser"]["chosen"]  # e.g. "adam_1500"
    assert f"{cfg.optimizer.replace('-', '_')}_{cfg.n_work}" == chosen
    rule = choices["mask_rule"]["chosen"]
    assert (cfg.threshold, cfg.min_component, cfg.rings) == (rule["threshold"], rule["min_component"], rule["rings"])
