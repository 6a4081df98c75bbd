"""Training: a tiny run lowers the loss, checkpoints round-trip, resume continues, configs are checked."""
from pathlib import Path

import pytest
import pytorch_lightning as pl
import torch
import yaml

from mmpartial.models.dataset import DataSettings, PairDataset
from mmpartial.models.lightning import OverlapModule
from mmpartial.models.toy import toy_samples
from mmpartial.models.train_settings import AugmentSettings, LossSettings, OptimSettings
from mmpartial.models.training import ConfigError, evaluate, export_checkpoint, load_settings, make_loader

REPO = Path(__file__).resolve().parents[1]
MODEL = dict(features="hks", width=16, n_blocks=2, head_blocks=1, n_attention=1, heads=2, n_hks=8)  # OverlapNet kwargs
LOSS = LossSettings(bce=1.0, dice=1.0, partial_weight=0.5, correspondence=0.0)
OPTIM = OptimSettings(lr=1e-2, weight_decay=0.0, scheduler="none")
AUG = AugmentSettings(rotation="none", independent=True)


@pytest.fixture(scope="module")
def data():
    return PairDataset(toy_samples(4), DataSettings(n_full=400, n_partial=300, k=24, n_samples=48))


def _trainer(tmp_path, **kw):
    args = dict(accelerator="cpu", devices=1, logger=False, enable_progress_bar=False, enable_model_summary=False,
                deterministic=True, num_sanity_val_steps=0, default_root_dir=tmp_path)
    args.update(kw)
    return pl.Trainer(**args)


def _mean_loss(module, data):
    with torch.no_grad():
        return sum(module.pair_loss(data[i])[0].item() for i in range(len(data))) / len(data)


def test_tiny_training_run_lowers_the_loss(data, tmp_path):
    pl.seed_everything(0)
    module = OverlapModule(MODEL, LOSS, OPTIM, AUG)
    before = _mean_loss(module, data)
    _trainer(tmp_path, max_steps=40, enable_checkpointing=False).fit(module, make_loader(data, True))
    after = _mean_loss(module, data)
    assert after < 0.7 * before, (before, after)


def test_checkpoint_save_load_gives_identical_outputs(data, tmp_path):
    pl.seed_everything(0)
    module = OverlapModule({**MODEL, "features": "hks+xyz", "match_score": True}, LOSS, OPTIM, AUG)
    trainer = _trainer(tmp_path, max_steps=3, enable_checkpointing=False)
    trainer.fit(module, make_loader(data, True))
    path = tmp_path / "m.ckpt"
    trainer.save_checkpoint(path)
    small = tmp_path / "small.ckpt"
    export_checkpoint(path, small, {"note": "test"})
    module.eval()
    with torch.no_grad():
        ref = module(data[1])
    for p in (path, small):
        loaded = OverlapModule.load_from_checkpoint(p, map_location="cpu").eval()
        with torch.no_grad():
            out = loaded(data[1])
        assert all(torch.equal(a, b) for a, b in zip(ref, out))
    assert small.stat().st_size < path.stat().st_size  # no optimiser state
    rows = evaluate(loaded, data)
    assert len(rows) == len(data) and all(0 <= r["iou"] <= 1 for r in rows)


def test_resume_continues_the_step_count(data, tmp_path):
    from pytorch_lightning.callbacks import ModelCheckpoint

    pl.seed_everything(0)
    ck = ModelCheckpoint(dirpath=tmp_path / "ck", save_last=True)
    t1 = _trainer(tmp_path, max_epochs=1, callbacks=[ck])
    t1.fit(OverlapModule(MODEL, LOSS, OPTIM, AUG), make_loader(data, True))
    assert t1.global_step == len(data)
    last = tmp_path / "ck" / "last.ckpt"
    assert last.is_file()
    steps = []

    class Record(pl.Callback):
        def on_train_batch_start(self, trainer, *args):
            steps.append(trainer.global_step)

    t2 = _trainer(tmp_path, max_epochs=2, callbacks=[Record()], enable_checkpointing=False)
    t2.fit(OverlapModule(MODEL, LOSS, OPTIM, AUG), make_loader(data, True), ckpt_path=str(last))
    assert steps[0] == len(data) and t2.global_step == 2 * len(data)


def test_default_config_has_every_section_and_overrides_apply():
    cfg = load_settings(REPO / "configs/train/default.yaml", ["--trainer.max_epochs", "3", "--model.width=32"])
    assert cfg.trainer.max_epochs == 3 and cfg.model.width == 32
    OverlapModule(cfg.model, cfg.loss, cfg.optim, cfg.augment)  # every model key is accepted


def test_bad_config_and_overrides_are_rejected(tmp_path):
    with pytest.raises(ConfigError, match="no such config"):
        load_settings(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"modle": {}}))
    with pytest.raises(ConfigError, match="bad.yaml: unknown setting 'modle'"):
        load_settings(bad)
    with pytest.raises(ConfigError, match="--nope.x: unknown setting 'nope'"):
        load_settings(REPO / "configs/train/default.yaml", ["--nope.x", "1"])
    with pytest.raises(ConfigError, match="no value"):
        load_settings(REPO / "configs/train/default.yaml", ["--trainer.max_epochs"])
    with pytest.raises(ValueError, match="features"):
        OverlapModule({**MODEL, "features": "shot"}, LOSS, OPTIM, AUG)
    with pytest.raises(ConfigError, match="unknown setting 'lrr'"):  # a mapping goes through the loader
        OverlapModule(MODEL, LOSS, {"lrr": 1.0}, AUG)


@pytest.mark.slow
def test_train_py_runs_a_fold_end_to_end_on_the_synthetic_benchmark(tmp_path):
    import json
    import subprocess
    import sys

    cmd = [sys.executable, str(REPO / "train.py"), "--config", str(REPO / "configs/train/default.yaml"), "--fold", "0",
           "--no-progress", "--data.dataset", "synthetic", "--data.cache", str(tmp_path / "cache"),
           "--data.synthetic", "{n_classes: 2, poses_per_class: 2, partials_per_pose: 2, n_vertices: 800}",
           "--data.n_full", "500", "--data.n_partial", "400", "--data.k", "24", "--data.n_samples", "48",
           "--model.width", "16", "--model.n_blocks", "2", "--model.head_blocks", "1", "--model.n_attention", "1",
           "--trainer.max_epochs", "2", "--trainer.check_val_every_n_epoch", "1",
           "--output.dir", str(tmp_path / "runs"), "--checkpoint.export_dir", str(tmp_path / "ck")]
    subprocess.run(cmd, check=True, cwd=REPO, capture_output=True, timeout=900)
    report = json.loads((tmp_path / "runs/fold0/report.json").read_text())
    assert report["global_step"] == 2 * report["n_train"] and 0 <= report["mean_iou"] <= 1
    assert (tmp_path / "ck/fold0.ckpt").is_file() and (tmp_path / "runs/fold0/version_0/metrics.csv").is_file()
    # resume from last.ckpt with one more epoch continues the count
    subprocess.run(cmd + ["--resume", "auto", "--trainer.max_epochs", "3"], check=True, cwd=REPO,
                   capture_output=True, timeout=900)
    report = json.loads((tmp_path / "runs/fold0/report.json").read_text())
    assert report["global_step"] == 3 * report["n_train"] and report["resumed_from"].endswith("last.ckpt")
    # the exported checkpoint carries the recipe, plain-dict data settings and the training-set stamp
    from mmpartial.inference import load_checkpoint
    from mmpartial.models.training import load_settings, summarize

    _, settings, info = load_checkpoint(tmp_path / "ck/fold0.ckpt")
    assert (settings.n_full, settings.k) == (500, 24) and info["recipe"].startswith("python train.py --config")
    assert info["training_set"] and report["config"]["recipe"] == info["recipe"]
    summary = summarize(load_settings(cmd[3], cmd[cmd.index("--no-progress") + 1:]), folds=(0,),
                        out_path=tmp_path / "summary.json", baseline_draws=1)
    assert summary["folds"]["0"]["mean_iou"] == pytest.approx(report["mean_iou"], abs=1e-6)


def test_fold_split_all_trains_on_everything():
    from types import SimpleNamespace

    from mmpartial.models.training import fold_split

    samples = [SimpleNamespace(name=f"s{i}", fold=i % 3) for i in range(9)]
    train, test = fold_split(samples, 1)
    assert all(s.fold != 1 for s in train) and all(s.fold == 1 for s in test) and len(train) + len(test) == 9
    train, test = fold_split(samples, "all")
    assert len(train) == 9 and [s.fold for s in test] == [0, 0, 0]


def test_last_checkpoint_is_the_newest_epoch_whatever_the_validation(data, tmp_path):
    """``last.ckpt`` (what ``--resume auto`` continues from) follows every epoch, also after validation stopped
    improving (a validation IoU that falls each epoch: the best stays at epoch 0)."""
    from mmpartial.models.training import checkpoint_callbacks

    class Falling(pl.Callback):
        def on_validation_epoch_end(self, trainer, module):
            trainer.callback_metrics["val_iou"] = torch.tensor(1.0 - 0.1 * trainer.current_epoch)

    pl.seed_everything(0)
    best, latest = checkpoint_callbacks(tmp_path / "ck")
    t = _trainer(tmp_path, max_epochs=3, callbacks=[Falling(), best, latest])
    t.fit(OverlapModule(MODEL, LOSS, OPTIM, AUG), make_loader(data, True), make_loader(data, False))
    last = torch.load(tmp_path / "ck" / "last.ckpt", map_location="cpu", weights_only=False)
    kept = torch.load(best.best_model_path, map_location="cpu", weights_only=False)
    assert last["global_step"] == 3 * len(data) and kept["global_step"] == len(data)
    names = sorted(p.name for p in (tmp_path / "ck").iterdir())
    assert len(names) == 2 and names[0].startswith("best-epoch=000-") and names[1] == "last.ckpt"


@pytest.mark.slow
def test_redraw_trains_each_epoch_on_new_engine_pairs_and_stamps_them_all(tmp_path):
    """``data.sources.redraw``: epoch e trains on draws e*n .. (e+1)*n - 1 (procedural subjects here, one
    pair each an epoch), a resumed run draws the epoch it continues from, and the exported checkpoint's
    training-set stamp holds every epoch's meshes."""
    import json
    import subprocess
    import sys

    from mmpartial.cache import mesh_hash
    from mmpartial.data.partiality import PartialitySettings
    from mmpartial.data.sources import engine_pairs, synthetic_subjects
    from mmpartial.inference import load_checkpoint
    from mmpartial.models.training import training_set

    cmd = [sys.executable, str(REPO / "train.py"), "--config", str(REPO / "configs/train/engine.yaml"), "--fold", "all",
           "--no-progress", "--data.cache", str(tmp_path / "cache"), "--data.sources.tosca", "null",
           "--data.sources.shrec16", "null", "--data.sources.synthetic_train_seeds", "[11]",
           "--data.sources.synthetic_pairs_per_subject", "1", "--data.sources.redraw", "true",
           "--data.sources.validation", "synthetic", "--data.sources.synthetic_seed", "12",
           "--data.sources.validation_pairs_per_subject", "1", "--data.sources.partiality", "{n_vertices: [300, 500]}",
           "--data.n_full", "300", "--data.n_partial", "200", "--data.k", "16", "--data.n_samples", "32",
           "--model.width", "16", "--model.n_blocks", "1", "--model.head_blocks", "1", "--model.n_attention", "1",
           "--trainer.max_epochs", "2", "--output.dir", str(tmp_path / "runs"), "--checkpoint.export_dir",
           str(tmp_path / "ck")]
    subprocess.run(cmd, check=True, cwd=REPO, capture_output=True, timeout=900)
    report = json.loads((tmp_path / "runs/foldall/report.json").read_text())
    assert report["global_step"] == 2 * 6 and report["n_train"] == 6
    settings = load_settings(cmd[3], cmd[cmd.index("--no-progress") + 1:]).data.sources.partiality
    assert isinstance(settings, PartialitySettings) and tuple(settings.n_vertices) == (300, 500)
    draws = engine_pairs(synthetic_subjects(11), 3, 0, settings=settings)
    by_epoch = [draws[e::3] for e in range(3)]  # three draws a subject, subject by subject: epoch e's is the e-th
    stamps = [set(training_set(d)) for d in by_epoch]
    partials = [{mesh_hash(s.partial.V, s.partial.F) for s in d} for d in by_epoch]
    assert all(len(p) == 6 for p in partials) and not partials[0] & partials[1]  # new draws, not the same again
    _, _, info = load_checkpoint(tmp_path / "ck/engine.ckpt")
    assert set(info["training_set"]) == stamps[0] | stamps[1]
    subprocess.run(cmd + ["--resume", "auto", "--trainer.max_epochs", "3"], check=True, cwd=REPO,
                   capture_output=True, timeout=900)
    report = json.loads((tmp_path / "runs/foldall/report.json").read_text())
    assert report["global_step"] == 3 * 6 and report["resumed_from"].endswith("last.ckpt")
    _, _, info = load_checkpoint(tmp_path / "ck/engine.ckpt")
    assert set(info["training_set"]) == stamps[0] | stamps[1] | stamps[2]


def test_pairs_built_in_two_processes_are_the_ones_built_in_one(tmp_path):
    from mmpartial.cache import OperatorCache

    samples, settings = toy_samples(3), DataSettings(n_full=400, n_partial=300, k=24, n_samples=48)
    one = PairDataset(samples, settings, OperatorCache(tmp_path / "a"))
    two = PairDataset(samples, settings, OperatorCache(tmp_path / "b"), jobs=2)
    assert len(two) == len(one) == 3 and two.names == one.names
    for a, b in zip(one.items, two.items):
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]
