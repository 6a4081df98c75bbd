"""Make a checkpoint the package's default model: copy it, export ONNX, write SHIPPED.md.

    python reports/generalisation/ship.py NAME   # NAME: a model of reports/generalisation/validation.json

The choice is made on the training-side validation sets of ``validate.py`` (never on a test set).
With ``validation.json`` (session 3 rule): the highest network IoU on the *procedural* validation
subjects (no real subject), ties broken by the engine validation pairs. With a ``--v2`` file
(``validation_v2.json``, session 5 rule, fixed before the second recipe's numbers existed): the
highest mean over its three sets (procedural subjects, real subjects' TOSCA poses, SHREC'16 null
shapes) of the *default pipeline's* IoU, the region ``mmpartial localize`` returns. ``SHIPPED.md``
beside the files records the recipe, the hashes and those validation numbers.
"""
from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "mmpartial" / "models" / "shipped"


V2_SETS = ("synthetic", "engine", "null")


def is_v2(entry: dict) -> bool:
    """A ``validate.py --v2`` entry: the three sets, each with the default pipeline's IoU."""
    return all("pipeline_iou" in entry.get(k, {}) for k in V2_SETS)


def rank_key(entry: dict) -> tuple:
    """Larger is better: see the module docstring (the rule depends on what the file holds)."""
    if is_v2(entry):
        return (sum(entry[k]["pipeline_iou"] for k in V2_SETS) / len(V2_SETS),)
    return (entry["synthetic"]["iou"], entry["engine"]["iou"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("name")
    p.add_argument("--validation", default=str(REPO / "reports" / "generalisation" / "validation.json"))
    a = p.parse_args(argv)
    from mmpartial.export import export_onnx
    from mmpartial.inference import load_checkpoint, sha256

    val = json.loads(Path(a.validation).read_text())["models"]
    ranked = sorted(val, key=lambda n: rank_key(val[n]), reverse=True)
    if a.name != ranked[0]:
        raise SystemExit(f"{a.name} is not the best by validation (best: {ranked[0]}); refusing to ship it")
    src = Path(val[a.name]["model"])
    src = src if src.is_absolute() else REPO / src
    SHIPPED.mkdir(parents=True, exist_ok=True)
    shutil.copy2(src, SHIPPED / "default.ckpt")
    desc = export_onnx(SHIPPED / "default.ckpt", SHIPPED / "default.onnx")
    _, settings, info = load_checkpoint(SHIPPED / "default.ckpt")
    v2 = is_v2(val[a.name])
    if v2:
        rows = "\n".join(
            f"| {n} | " + " | ".join(f"{val[n][k]['pipeline_iou']:.3f} ({val[n][k]['iou']:.3f})" for k in V2_SETS)
            + f" | {rank_key(val[n])[0]:.3f} | " + " | ".join(f"{val[n][k]['all_ones_iou']:.3f}" for k in V2_SETS) + " |"
            for n in ranked)
        table = f"""Chosen on training-side validation only (`{Path(a.validation).name}`, made by
`reports/generalisation/validate.py --v2`): mean IoU of the default pipeline's region (in brackets:
the network mask alone) on engine partials of 6 procedural subjects (no real subject), of the 8 real
subjects' TOSCA poses (seed 1000) and of the SHREC'16 null shapes (seed 3000); none is a test draw.
The rank is the mean of the three pipeline columns.

| model | procedural subjects | real subjects' poses | null shapes | rank (mean) | all-ones: procedural | poses | null |
| --- | --- | --- | --- | --- | --- | --- | --- |
{rows}
"""
    else:
        rows = "\n".join(
            f"| {n} | {val[n]['synthetic']['iou']:.3f} | {val[n]['synthetic']['all_ones_iou']:.3f} | "
            f"{val[n]['engine']['iou']:.3f} | {val[n]['engine']['all_ones_iou']:.3f} |" for n in ranked)
        table = f"""Chosen on training-side validation only (`reports/generalisation/validation.json`, made by
`reports/generalisation/validate.py`): mean IoU of the network mask on engine partials of 6
procedural subjects (no real subject) and of the 8 real subjects' TOSCA poses (seed 1000, not the
test draws), beside the all-ones mask on the same pairs:

| model | procedural subjects | all-ones | real subjects' poses | all-ones |
| --- | --- | --- | --- | --- |
{rows}
"""
    text = f"""# The default model shipped inside the package

`default.ckpt` (torch) and `default.onnx` (onnxruntime; logits and, for ZoomOut, features) are the model
`mmpartial localize` and `mmpartial demo` use unless `--model` or `$MMPARTIAL_MODEL` says otherwise.

* chosen: `{a.name}` (`{val[a.name]['model']}`), by `python reports/generalisation/ship.py {a.name}{' --validation reports/generalisation/' + Path(a.validation).name if v2 else ''}`
* recipe: `{info.get('recipe') or 'see docs/generalisation.md'}`
* training set: {len(info.get('training_set') or [])} mesh hashes in the metadata (localize warns when its input is one)
* working resolution: {settings}
* sha256: default.ckpt `{sha256(SHIPPED / 'default.ckpt')}`, default.onnx `{sha256(SHIPPED / 'default.onnx')}`
* ONNX opset {desc.get('opset')}

{table}"""
    (SHIPPED / "SHIPPED.md").write_text(text)
    print(f"shipped {a.name}: {SHIPPED}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
