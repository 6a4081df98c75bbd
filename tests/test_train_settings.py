"""Typed training settings: the same effective values as the nested-dict configs they replace, unknown
keys refused, checkpoints in the same form (and every stored checkpoint still loads)."""
import json
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from mmpartial.data.partiality import PartialitySettings
from mmpartial.models.datamodule import split_roles, validation_mode
from mmpartial.models.dataset import DataSettings
from mmpartial.models.train_settings import (ConfigError, DataConfig, LossSettings, ModelSettings, TrainConfig,
                                             load_settings)
from mmpartial.settings import to_dict

REPO = Path(__file__).resolve().parents[1]
BEFORE = json.loads((REPO / "tests" / "data" / "train_configs_before.json").read_text())
# the old code's fallbacks where a key was absent (mmpartial/models/training.py at af4304a)
OLD_NESTED = {"per_class": 4, "seed": 2000, "kinds": ["cut"],
              "partiality": {"n_vertices": [400, 3000], "rotate": False, "translate": 0.0}}


def old_effective(cfg: dict) -> dict:
    """What the code before the typed settings read from a resolved config dict."""
    d, src = cfg["data"], cfg["data"].get("sources") or {}
    kind = d.get("dataset", "shrec16")
    mode = "test_fold" if kind != "shrec16" else d.get("validation", "engine")
    out = {"seed": cfg.get("seed", 0), "threads": cfg.get("threads"), "dataset": kind, "cache": d.get("cache"),
           "working": DataSettings(n_full=int(d["n_full"]), n_partial=int(d["n_partial"]), k=int(d["k"]),
                                   n_samples=int(d["n_samples"]), prescale=bool(d.get("prescale", False))),
           "num_workers": int(d.get("num_workers", 0)), "validation": mode,
           "model": cfg["model"], "loss": cfg["loss"], "optim": cfg["optim"], "augment": cfg["augment"],
           "trainer": cfg["trainer"], "export_dir": cfg["checkpoint"].get("export_dir"), "output": cfg["output"]["dir"],
           "names": [(cfg["checkpoint"].get("name") or ("all.ckpt" if f == "all" else "fold{fold}.ckpt")).format(fold=f)
                     for f in (0, "all")]}
    if kind == "shrec16":
        out.update(root=d["root"], classes=d.get("classes"))
    if kind == "synthetic":
        out["synthetic"] = d.get("synthetic", {})
    if kind == "shrec16" and mode == "engine":
        n = {**OLD_NESTED, **(d.get("nested") or {})}
        out["nested"] = {"per_class": int(n["per_class"]), "seed": int(n["seed"]), "kinds": tuple(n["kinds"]),
                         "null": n.get("null"), "partiality": PartialitySettings.from_dict(n["partiality"])}
    if kind == "sources":
        out["holdout"] = set(d.get("holdout_subjects") or [])
        out["sources"] = {"shrec16": src.get("shrec16"), "tosca": src.get("tosca"), "null": src.get("null"),
                          "template_vertices": int(src.get("template_vertices", 6000)),
                          "pairs": int(src.get("pairs_per_subject", 0)),
                          "val_pairs": int(src.get("validation_pairs_per_subject", 0)),
                          "validation": src.get("validation", "engine"),
                          "synthetic_seed": int(src.get("synthetic_seed", 1)), "seed": int(src.get("seed", 0)),
                          "partiality": PartialitySettings.from_dict(src.get("partiality"))}
    return out


# settings added after the typed settings, at their defaults the old recipe's behaviour (an absent key
# in an old checkpoint means the same): left out of the comparison with the old code
ADDED_SINCE = {"model": {"input_norm": False}}


def new_effective(cfg: TrainConfig, like: dict) -> dict:
    d = cfg.data
    out = {"seed": cfg.seed, "threads": cfg.threads, "dataset": d.dataset, "cache": d.cache, "working": d.working(),
           "num_workers": d.num_workers, "validation": validation_mode(d), "model": to_dict(cfg.model),
           "loss": to_dict(cfg.loss), "optim": to_dict(cfg.optim), "augment": to_dict(cfg.augment),
           "trainer": cfg.trainer.kwargs(), "export_dir": cfg.checkpoint.export_dir, "output": cfg.output.dir,
           "names": [cfg.checkpoint.filename(f) for f in (0, "all")], "root": d.root, "classes": d.classes,
           "synthetic": d.synthetic, "holdout": set(d.holdout_subjects)}
    n, s = d.nested, d.sources
    out["nested"] = {"per_class": n.per_class, "seed": n.seed, "kinds": n.kinds, "null": n.null,
                     "partiality": n.partiality}
    out["sources"] = {"shrec16": s.shrec16, "tosca": s.tosca, "null": s.null, "template_vertices": s.template_vertices,
                      "pairs": s.pairs_per_subject, "val_pairs": s.validation_pairs_per_subject,
                      "validation": s.validation, "synthetic_seed": s.synthetic_seed, "seed": s.seed,
                      "partiality": s.partiality}
    return {k: out[k] for k in like}


@pytest.mark.parametrize("case", sorted(BEFORE["cases"]))
def test_configs_and_commands_give_the_old_effective_values(case):
    c = BEFORE["cases"][case]
    old = old_effective(c["resolved"])
    new = new_effective(load_settings(REPO / c["config"], c["overrides"]), old)
    for sec, added in ADDED_SINCE.items():
        for key, default in added.items():
            assert new[sec].pop(key) == default, (sec, key)
    assert new == old
    # the dicts stored as hyper-parameters keep their keys, in the same order
    for sec in ("model", "loss", "optim", "augment"):
        assert list(new[sec]) == list(c["resolved"][sec]), sec


def test_the_defaults_are_the_documented_recipe():
    """What the three configs shared, and the old code's fallbacks where it had one."""
    cfg = TrainConfig()
    shared = BEFORE["cases"]["default"]["resolved"]
    for sec in ("model", "loss", "optim", "augment", "trainer"):
        d = {k: v for k, v in to_dict(getattr(cfg, sec)).items() if v is not None}
        for key, default in ADDED_SINCE.get(sec, {}).items():
            assert d.pop(key) == default, (sec, key)
        assert d == shared[sec], sec
    assert cfg.data.validation == "engine" and cfg.data.prescale is False  # absent keys, as before
    assert to_dict(cfg.data.nested) == {**OLD_NESTED, "null": None,
                                        "partiality": to_dict(PartialitySettings.from_dict(OLD_NESTED["partiality"]))}
    assert (cfg.seed, cfg.threads, cfg.output.dir, cfg.checkpoint.export_dir) == (0, 1, "runs/train", "checkpoints")


def test_config_files_hold_only_what_differs_from_the_defaults():
    """The decision written in mmpartial/models/train_settings.py: the defaults live in the dataclasses."""
    defaults = to_dict(TrainConfig())

    def check(raw, base, where):
        for k, v in raw.items():
            if isinstance(v, dict) and isinstance(base.get(k), dict) and k not in ("partiality", "synthetic"):
                check(v, base[k], f"{where}.{k}")
            else:
                assert v != base.get(k), f"{where}.{k} restates its default {v!r}"

    for path in sorted((REPO / "configs" / "train").glob("*.yaml")):
        check(yaml.safe_load(path.read_text()) or {}, defaults, path.name)
        load_settings(path)  # and every key is known


def test_unknown_keys_are_refused_naming_the_file_or_the_flag(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("data: {sources: {pairs_per_subjct: 3}}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: unknown setting 'data\.sources\.pairs_per_subjct'; known in "
                                          r"data\.sources: "):
        load_settings(bad)
    bad.write_text("modle: {}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: unknown setting 'modle'"):
        load_settings(bad)
    bad.write_text("data: {sources: {null: x}}\n")  # YAML reads a bare null key as None
    with pytest.raises(ConfigError, match=r"bad\.yaml: a key data\.sources\.null is YAML's null"):
        load_settings(bad)
    default = REPO / "configs/train/default.yaml"
    with pytest.raises(ConfigError, match=r"--trainer\.max_epoch: unknown setting 'trainer\.max_epoch'"):
        load_settings(default, ["--trainer.max_epoch", "3"])
    with pytest.raises(ConfigError, match=r"--data\.nested\.partiality\.rotat: unknown setting"):
        load_settings(default, ["--data.nested.partiality.rotat", "true"])
    with pytest.raises(ConfigError, match="unexpected argument"):  # train.py's flags: no bare key=value
        load_settings(default, ["trainer.max_epochs=3"])
    with pytest.raises(ConfigError, match="no value"):
        load_settings(default, ["--trainer.max_epochs"])
    with pytest.raises(ConfigError, match="no such config"):
        load_settings(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match=r"data: validation must be one of"):
        load_settings(default, ["--data.validation", "fold"])
    with pytest.raises(ConfigError, match=r"data: holdout_subjects: unknown subjects \['cow'\]"):
        load_settings(default, ["--data.holdout_subjects", "[cow]"])
    with pytest.raises(ConfigError, match=r"model: features must be one of"):
        load_settings(default, ["--model.features", "shot"])
    with pytest.raises(ConfigError, match=r"data\.sources\.partiality: .*noise"):
        load_settings(default, ["--data.sources.partiality.noise", "-1"])
    with pytest.raises(ConfigError, match=r"synthetic_train_seeds \[1, 11\] contains the validation seed"):
        load_settings(default, ["--data.sources.synthetic_train_seeds", "[1, 11]"])
    with pytest.raises(ConfigError, match=r"needs synthetic_pairs_per_subject >= 1"):
        load_settings(default, ["--data.sources.synthetic_train_seeds", "[11]"])


def test_a_partial_section_override_keeps_the_section_default():
    cfg = load_settings(REPO / "configs/train/nested.yaml", ["--data.nested.partiality.noise", "0.1"])
    p = cfg.data.nested.partiality
    assert (p.noise, p.rotate, p.translate, p.n_vertices) == (0.1, False, 0.0, (400, 3000))
    assert cfg.data.sources.partiality == PartialitySettings()  # the other section: its class's defaults


def test_the_training_sets_are_the_old_ones_synthetic():
    """The synthetic generator's meshes change in their last bits between installs (the fixture's notes), so
    its samples are compared by hashes of their vertices rounded to 1e-6."""
    ref = BEFORE["training_sets"]["default_synthetic"]
    cfg = load_settings(REPO / ref["config"], ref["overrides"])
    train, val, test = split_roles(cfg.data, ref["fold"], progress=False)
    assert sorted({_rounded(s.partial) for s in train} | {_rounded(s.full) for s in train}) == ref["rounded"]["training_set"]
    assert [_rounded(s.partial) for s in val] == ref["rounded"]["validation"]
    assert [_rounded(s.partial) for s in test] == ref["rounded"]["test"]


def _rounded(mesh) -> str:
    import hashlib

    h = hashlib.sha256(np.round(np.asarray(mesh.V, np.float64), 6).tobytes())
    h.update(np.asarray(mesh.F, np.int64).tobytes())
    return h.hexdigest()[:16]


def test_the_training_sets_are_the_old_ones_nested_two_classes(shrec_root):
    ref = BEFORE["training_sets"]["nested_two_classes"]
    ov = list(ref["overrides"])
    ov[ov.index("--data.root") + 1] = str(shrec_root)
    _check_training_set(ref, load_settings(REPO / ref["config"], ov))


def _check_training_set(ref, cfg):
    from mmpartial.cache import mesh_hash
    from mmpartial.models.training import training_set

    train, val, test = split_roles(cfg.data, ref["fold"], progress=False)
    assert training_set(train) == ref["training_set"]
    assert [mesh_hash(s.partial.V, s.partial.F)[:16] for s in val] == ref["validation"]
    assert [mesh_hash(s.partial.V, s.partial.F)[:16] for s in test] == ref["test"]


def test_the_module_takes_typed_settings_and_saves_plain_dicts(tmp_path):
    import pytorch_lightning as pl

    from mmpartial.inference import load_checkpoint
    from mmpartial.models.datamodule import make_loader
    from mmpartial.models.dataset import PairDataset
    from mmpartial.models.lightning import OverlapModule
    from mmpartial.models.toy import toy_samples
    from mmpartial.models.training import export_checkpoint

    cfg = load_settings(REPO / "configs/train/default.yaml",
                        ["--model.width", "16", "--model.n_blocks", "1", "--model.head_blocks", "1",
                         "--model.n_attention", "1", "--model.heads", "2", "--model.n_hks", "8", "--data.n_full", "300",
                         "--data.n_partial", "200", "--data.k", "16", "--data.n_samples", "32"])
    module = OverlapModule(cfg.model, cfg.loss, cfg.optim, cfg.augment)
    assert isinstance(module.loss_cfg, LossSettings)
    data = PairDataset(toy_samples(2, subdivisions=2), cfg.data.working())
    trainer = pl.Trainer(max_steps=1, accelerator="cpu", logger=False, enable_progress_bar=False,
                         enable_model_summary=False, enable_checkpointing=False, default_root_dir=tmp_path)
    trainer.fit(module, make_loader(data, True))
    trainer.save_checkpoint(tmp_path / "full.ckpt")
    export_checkpoint(tmp_path / "full.ckpt", tmp_path / "small.ckpt", {"data": to_dict(cfg.data), "fold": 0})
    ck = torch.load(tmp_path / "small.ckpt", map_location="cpu", weights_only=False)
    hp = ck["hyper_parameters"]
    assert list(hp) == ["model", "loss", "optim", "augment"] and all(type(v) is dict for v in hp.values())
    assert hp["model"] == to_dict(cfg.model) and hp["loss"] == to_dict(cfg.loss)
    assert type(ck["mmpartial"]["data"]) is dict
    net, settings, _ = load_checkpoint(tmp_path / "small.ckpt")
    assert settings == cfg.data.working()
    again = OverlapModule.load_from_checkpoint(tmp_path / "small.ckpt", map_location="cpu")
    assert again.optim_cfg == cfg.optim and again.augment_cfg == cfg.augment
    assert all(torch.equal(a, b) for a, b in zip(net.state_dict().values(), again.net.state_dict().values()))


STORED = sorted((REPO / "checkpoints").glob("*.ckpt")) + sorted((REPO / "mmpartial/models/shipped").glob("*.ckpt"))


@pytest.mark.skipif(not STORED, reason="no stored checkpoints")
@pytest.mark.parametrize("path", STORED, ids=[p.name for p in STORED])
def test_every_stored_checkpoint_loads_unchanged(path):
    from mmpartial.inference import load_checkpoint, settings_from
    from mmpartial.models.lightning import OverlapModule

    ck = torch.load(path, map_location="cpu", weights_only=False)
    net, settings, info = load_checkpoint(path)
    assert settings == settings_from(ck["mmpartial"]["data"]) and info["model"] == ck["hyper_parameters"]["model"]
    weights = {k[4:]: v for k, v in ck["state_dict"].items() if k.startswith("net.")}
    assert all(torch.equal(net.state_dict()[k], v) for k, v in weights.items())
    module = OverlapModule.load_from_checkpoint(path, map_location="cpu")
    assert dict(module.hparams) == ck["hyper_parameters"]  # the stored dicts, complete, read back the same
    assert all(torch.equal(module.net.state_dict()[k], v) for k, v in weights.items())
    assert isinstance(module.loss_cfg, LossSettings) and ModelSettings(**ck["hyper_parameters"]["model"])


def test_data_config_is_a_plain_section():
    assert DataConfig().working() == DataSettings(n_full=2000, n_partial=1000, k=64, n_samples=256, prescale=False)


def test_procedural_training_subjects_are_added_to_the_sources():
    from mmpartial.models.datamodule import load_sources

    cfg = load_settings(REPO / "configs/train/engine.yaml",
                        ["--data.sources.tosca", "null", "--data.sources.shrec16", "null",
                         "--data.sources.synthetic_train_seeds", "[11]", "--data.sources.synthetic_pairs_per_subject", "1",
                         "--data.sources.validation_pairs_per_subject", "0"])
    train, val = load_sources(cfg.data, progress=False)
    assert sorted(s.cls for s in train) == [f"syn11_{c}" for c in
                                            ("biped", "hexapod", "quadruped", "snake", "star", "tripod")]
    assert val == [] and all(s.gt_full.any() for s in train)


def test_redraw_blocks_follow_the_epochs_and_cycle():
    from mmpartial.models.train_settings import SourcesSettings

    assert [SourcesSettings().draw_block(e) for e in range(3)] == [0, 0, 0]
    assert [SourcesSettings(redraw=True).draw_block(e) for e in range(3)] == [0, 1, 2]
    assert [SourcesSettings(redraw=True, redraw_cycle=2).draw_block(e) for e in range(5)] == [0, 1, 0, 1, 0]
    with pytest.raises(ConfigError, match="redraw_cycle"):
        SourcesSettings(redraw_cycle=2)
    with pytest.raises(ConfigError, match="redraw must be true or false"):
        SourcesSettings(redraw="yes")
