"""Train the overlap network on toy pairs for one epoch and save its final weights (for test_ddp.py).

    python tests/scripts/ddp_toy.py OUT_DIR --devices 2 --strategy ddp          # 2 processes (gloo)
    python tests/scripts/ddp_toy.py OUT_DIR --devices 1 --accumulate 2          # same global batch

Both runs see the same pairs per optimiser step: DDP gives pairs 2k and 2k+1 of the (unshuffled)
epoch to ranks 0 and 1 and averages their gradients; one process accumulates the two gradients,
Lightning dividing each loss by the accumulation count. Writes OUT_DIR/weights.pt (rank 0), the
Lightning checkpoint, and OUT_DIR/losses.json.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--devices", type=int, default=1)
    p.add_argument("--strategy", default="auto")
    p.add_argument("--accumulate", type=int, default=1)
    a = p.parse_args()
    import pytorch_lightning as pl

    from mmpartial.models.dataset import DataSettings, PairDataset
    from mmpartial.models.lightning import OverlapModule
    from mmpartial.models.toy import toy_samples

    torch.set_num_threads(1)
    pl.seed_everything(0, workers=True)
    first = {}

    class First(pl.Callback):  # the weights each rank starts from
        def on_train_start(self, trainer, pl_module):
            first["w"] = float(sum(p.double().sum() for p in pl_module.parameters()))

    model = dict(features="hks", n_hks=8, width=16, n_blocks=1, head_blocks=1, n_attention=1, heads=2)
    loss = dict(bce=1.0, dice=1.0, partial_weight=0.5, correspondence=1.0, temperature=0.07)
    optim = dict(lr=0.01, weight_decay=0.0, scheduler="none")
    module = OverlapModule(model, loss, optim, dict(rotation="none"))
    ds = PairDataset(toy_samples(8, subdivisions=2), DataSettings(n_full=200, n_partial=120, k=16, n_samples=32))
    losses = []

    class Record(pl.Callback):
        def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
            losses.append([int(batch["index"]), float(outputs["loss"])])

    class Data(pl.LightningDataModule):
        """Unshuffled pairs; under DDP rank r takes pairs r, r + 2, ... (built once ranks exist)."""

        def train_dataloader(self):
            from torch.utils.data.distributed import DistributedSampler

            ws = self.trainer.world_size
            sampler = DistributedSampler(ds, num_replicas=ws, rank=self.trainer.global_rank, shuffle=False) \
                if ws > 1 else None
            return torch.utils.data.DataLoader(ds, batch_size=1, sampler=sampler, collate_fn=lambda b: b[0])

    out = Path(a.out)
    trainer = pl.Trainer(use_distributed_sampler=False, max_epochs=1, accelerator="cpu", devices=a.devices, strategy=a.strategy,
                         accumulate_grad_batches=a.accumulate, deterministic=True, logger=False,
                         enable_progress_bar=False, enable_model_summary=False, callbacks=[Record(), First()],
                         default_root_dir=str(out), enable_checkpointing=False)
    trainer.fit(module, datamodule=Data())
    trainer.save_checkpoint(out / "last.ckpt")
    if trainer.global_rank == 0:
        torch.save({k: v.detach().clone() for k, v in module.state_dict().items()}, out / "weights.pt")
    (out / f"losses_rank{trainer.global_rank}.json").write_text(json.dumps({"start": first["w"], "steps": losses}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
