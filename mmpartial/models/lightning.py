"""The Lightning module: losses, rotation augmentation, validation by area-weighted IoU."""
from __future__ import annotations

import dataclasses
import math

import pytorch_lightning as pl
import torch

from ..settings import to_dict
from .dataset import to_fine
from .overlap import OverlapNet
from .train_settings import AugmentSettings, LossSettings, OptimSettings, section


def balanced_bce(logits, target, mass):
    """Area-weighted, class-balanced BCE: positives and negatives each carry half the weight.

    ``logits``, ``target`` (n,) (target 0/1), ``mass`` (n,). A class absent from ``target`` gives
    its weight to the other.
    """
    pos = (mass * target).sum()
    neg = (mass * (1 - target)).sum()
    w_pos = torch.where(neg > 0, 0.5 / pos.clamp_min(1e-12), 1.0 / pos.clamp_min(1e-12))
    w_neg = torch.where(pos > 0, 0.5 / neg.clamp_min(1e-12), 1.0 / neg.clamp_min(1e-12))
    weight = mass * (target * w_pos + (1 - target) * w_neg)
    return torch.nn.functional.binary_cross_entropy_with_logits(logits, target, weight=weight, reduction="sum")


def soft_dice(logits, target, mass):
    """``1 - 2 |P ∩ G| / (|P| + |G|)`` with soft P = sigmoid(logits), areas weighted by ``mass``."""
    p = torch.sigmoid(logits)
    inter = (mass * p * target).sum()
    return 1 - 2 * inter / ((mass * p).sum() + (mass * target).sum()).clamp_min(1e-12)


def correspondence_loss(fp, ff, samples_p, corr, temperature: float):
    """InfoNCE: each sampled partial vertex's feature must pick its matched full vertex among all.

    ``fp`` (n_p, W), ``ff`` (n_f, W) features; ``samples_p`` (S,); ``corr`` (n_p,) full vertex or -1.
    """
    target = corr[samples_p]
    keep = target >= 0
    if not bool(keep.any()):
        return fp.new_zeros(())
    q = torch.nn.functional.normalize(fp[samples_p[keep]], dim=1)
    k = torch.nn.functional.normalize(ff, dim=1)
    return torch.nn.functional.cross_entropy(q @ k.T / temperature, target[keep])


def mask_loss(logits, target, mass, bce: float, dice: float):
    out = logits.new_zeros(())
    if bce:
        out = out + bce * balanced_bce(logits, target, mass)
    if dice:
        out = out + dice * soft_dice(logits, target, mass)
    return out


def random_rotation(generator=None, dtype=torch.float32, axis: str = "so3"):
    """A (3, 3) rotation: uniform on SO(3) (QR of a Gaussian) or about z only (``axis="z"``)."""
    if axis == "z":
        a = 2 * math.pi * torch.rand((), generator=generator).item()
        c, s = math.cos(a), math.sin(a)
        return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=dtype)
    q, r = torch.linalg.qr(torch.randn(3, 3, generator=generator, dtype=torch.float64))
    q = q * torch.sign(torch.diagonal(r))[None, :]
    if torch.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q.to(dtype)


def area_iou(pred, gt, mass) -> float:
    """Area-weighted IoU through :func:`mmpartial.scores.iou` (numpy)."""
    from ..scores import iou

    return float(iou(pred.cpu().numpy(), gt.cpu().numpy(), mass.cpu().numpy()))


class OverlapModule(pl.LightningModule):
    """Trains :class:`OverlapNet` on pairs from :class:`mmpartial.models.dataset.PairDataset`.

    Args (the typed sections of :class:`~mmpartial.models.train_settings.TrainConfig`):
        model: :class:`~mmpartial.models.train_settings.ModelSettings`, or a mapping of
            :class:`OverlapNet` keyword arguments used as is (the checkpoint form: a key it lacks takes
            OverlapNet's default).
        loss: :class:`~mmpartial.models.train_settings.LossSettings` (``bce``, ``dice``,
            ``partial_weight``, ``correspondence``, ``temperature``).
        optim: :class:`~mmpartial.models.train_settings.OptimSettings` (``lr``, ``weight_decay``,
            ``scheduler``, ``warmup_epochs``, ``min_lr_ratio``).
        augment: :class:`~mmpartial.models.train_settings.AugmentSettings` (``rotation``, ``independent``).

    ``loss``, ``optim`` and ``augment`` may be mappings too (read with the settings loader: unknown
    keys refused, absent keys the settings' defaults). The hyper-parameters saved in a checkpoint are
    the four as plain dicts (``hyper_parameters["model"]``: the OverlapNet keyword arguments), so
    that :func:`mmpartial.inference.load_checkpoint` and ``load_from_checkpoint`` read them without
    this package's classes.
    """

    def __init__(self, model, loss, optim, augment):
        super().__init__()
        model = to_dict(model) if dataclasses.is_dataclass(model) else dict(model)
        self.loss_cfg = section(LossSettings, loss)
        self.optim_cfg = section(OptimSettings, optim)
        self.augment_cfg = section(AugmentSettings, augment)
        self.save_hyperparameters({"model": model, "loss": to_dict(self.loss_cfg), "optim": to_dict(self.optim_cfg),
                                   "augment": to_dict(self.augment_cfg)})
        self.net = OverlapNet(**model)

    def forward(self, pair: dict):
        return self.net.forward_pair(pair)

    def _augment(self, pair: dict) -> dict:
        axis = self.augment_cfg.rotation
        if axis == "none" or "xyz" not in self.net.features:
            return pair
        pair = dict(pair)
        R = random_rotation(axis=axis).to(pair["xyz_f"])
        Rp = random_rotation(axis=axis).to(pair["xyz_f"]) if self.augment_cfg.independent else R
        pair["xyz_f"] = pair["xyz_f"] @ R.T
        pair["xyz_p"] = pair["xyz_p"] @ Rp.T
        return pair

    def pair_loss(self, pair: dict):
        c = self.loss_cfg
        fp, ff, lp, lf = self.net.forward_pair(pair, features=True)
        loss_f = mask_loss(lf, pair["target_f"], pair["mass_f"], c.bce, c.dice)
        loss_p = mask_loss(lp, pair["target_p"], pair["mass_p"], c.bce, c.dice)
        loss = loss_f + c.partial_weight * loss_p
        if c.correspondence and "corr" in pair:
            loss = loss + c.correspondence * correspondence_loss(fp, ff, pair["samples_p"], pair["corr"],
                                                                 c.temperature)
        return loss, lf

    def training_loss(self, pair: dict):
        """(loss, full-shape logits) of one training pair, after the rotation augmentation."""
        return self.pair_loss(self._augment(pair))

    def training_step(self, pair, batch_idx):
        loss, _ = self.training_loss(pair)
        self.log("train_loss", loss, on_step=True, on_epoch=True, prog_bar=True, batch_size=1)
        return loss

    def predict_full(self, pair: dict) -> torch.Tensor:
        """Probability on the original full shape's vertices (n_fine,)."""
        _, lf = self(pair)
        return to_fine(torch.sigmoid(lf), pair["fine_idx"], pair["fine_w"])

    def validation_step(self, pair, batch_idx):
        loss, lf = self.pair_loss(pair)
        prob = to_fine(torch.sigmoid(lf), pair["fine_idx"], pair["fine_w"])
        iou = area_iou(prob >= 0.5, pair["fine_gt"], pair["fine_mass"])
        self.log("val_loss", loss, on_epoch=True, batch_size=1, sync_dist=True)
        self.log("val_iou", iou, on_epoch=True, prog_bar=True, batch_size=1, sync_dist=True)

    def configure_optimizers(self):
        c = self.optim_cfg
        opt = torch.optim.AdamW(self.parameters(), lr=c.lr, weight_decay=c.weight_decay)
        if c.scheduler == "none":
            return opt
        total = max(1, int(self.trainer.max_epochs))
        warm = int(c.warmup_epochs)

        def factor(epoch):
            if epoch < warm:
                return (epoch + 1) / warm
            t = (epoch - warm) / max(1, total - warm)
            return c.min_lr_ratio + (1 - c.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * t))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "epoch"}}
