"""The settings grid of template adaptation, on 16 procedural validation pairs (``procedural[0::3]``)

    python experiments/template_adapt_grid.py N_PAIRS STEPS LR 0 3 > LOG   # one setting, as run
    python experiments/template_adapt_grid.py --from-log LOG ...           # -> template_adapt_grid_per_pair.jsonl

Run in session 14 as the first probe of :mod:`mmpartial.adapt` (this code, then in /tmp; the
adaptation loop below is what :func:`mmpartial.adapt.adapt_net` was written from): per pair the
shipped network as it is (``base``) and fine-tuned for STEPS AdamW steps (lr LR) on N_PAIRS engine
partials of the pair's full shape against itself (``adapt``): the network alone (expected-IoU mask)
and the network path of the default pipeline (expected-IoU mask ∪ ZoomOut, view step off). The
three settings run: 24 100 1e-4, 24 250 3e-4, 64 400 3e-4. The choice among them
(``experiments/template_adapt.py``'s docstring: highest mean network-path IoU, ties to the cheaper)
is made by ``template_adapt.py summary`` from the committed records. Validation pairs only.
"""
import copy
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "reports" / "generalisation"))
LINES = REPO / "reports" / "eval" / "nested" / "template_adapt_grid_per_pair.jsonl"


def from_logs(paths) -> None:
    """Append the JSON rows of grid logs to the records, each with its setting (from the log name
    ``a_<steps>_<lr>[_<n_pairs>].log``, n_pairs 24 when absent)."""
    with LINES.open("a") as f:
        for p in map(Path, paths):
            parts = p.stem.split("_")[1:]
            setting = f"{parts[2] if len(parts) > 2 else 24}/{parts[0]}/{parts[1]}"
            for line in p.open():
                if line.startswith("{"):
                    print(json.dumps({"setting": setting, **json.loads(line)}), file=f)


def main(argv) -> None:
    import numpy as np
    import torch

    from experiments.pair_sets import samples
    from mmpartial.data.partiality import PartialitySettings, make_partial
    from mmpartial.data.sources import KINDS
    from mmpartial.inference import SHIPPED_DIR, TorchInitializer, load_checkpoint
    from mmpartial.models.dataset import PairDataset
    from mmpartial.models.lightning import OverlapModule
    from mmpartial.operators import lumped_mass
    from mmpartial.pipeline import PipelineConfig, localize_pair
    from mmpartial.scores import iou

    torch.set_num_threads(1)
    n_pairs, steps, lr, start, stride = int(argv[0]), int(argv[1]), float(argv[2]), int(argv[3]), int(argv[4])
    ck = SHIPPED_DIR / "default.ckpt"
    net0, settings, _ = load_checkpoint(ck)
    hp = torch.load(ck, weights_only=False)["hyper_parameters"]
    base = TorchInitializer(net=copy.deepcopy(net0), settings=settings)
    psettings = PartialitySettings(n_vertices=(400, 3000), noise=0.1)

    def adapt(full, seed):
        t0 = time.perf_counter()
        sams = [make_partial(full, KINDS[i % 4], [seed, i], psettings, full=full, name=f"self{i}")
                for i in range(n_pairs)]
        ds = PairDataset(sams, settings)
        t1 = time.perf_counter()
        m = OverlapModule(hp["model"], hp["loss"], hp["optim"], hp["augment"])
        m.net.load_state_dict(net0.state_dict())
        m.train()
        opt = torch.optim.AdamW(m.parameters(), lr=lr, weight_decay=1e-4)
        g = torch.Generator().manual_seed(seed)
        for _ in range(steps):
            pair = ds[int(torch.randint(len(ds), (1,), generator=g))]
            loss, _ = m.pair_loss(pair)
            opt.zero_grad()
            loss.backward()
            opt.step()
        m.net.eval()
        return TorchInitializer(net=m.net, settings=settings), t1 - t0, time.perf_counter() - t1

    for name, kind, _, partial, full, gt in list(samples("procedural"))[start::stride]:
        mass = lumped_mass(full.V, full.F)
        ad, tg, tt = adapt(full, 0)
        r = {"name": name, "kind": kind, "gen_s": round(tg, 1), "train_s": round(tt, 1),
             "all_ones": iou(np.ones_like(gt), gt, mass)}
        for lab, ini in (("base", base), ("adapt", ad)):
            r[lab + "_net"] = iou(ini.predict(partial, full).mask, gt, mass)
            r[lab + "_pipe"] = iou(localize_pair(partial, full, PipelineConfig(second_opinion="off", views="off"), initializer=ini).mask,
                                   gt, mass)
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()}), flush=True)


if __name__ == "__main__":
    if sys.argv[1] == "--from-log":
        from_logs(sys.argv[2:])
    else:
        main(sys.argv[1:])
