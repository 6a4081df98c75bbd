"""``mmpartial export-onnx --checkpoint CKPT --out FILE``: export an overlap-network checkpoint to ONNX
(:func:`mmpartial.export.export_onnx`; torch is imported when the command runs, not to build the parser)."""
from __future__ import annotations

import json
import sys

from ..export_settings import MIN_OPSET, ONNX_OPSET


def run(args) -> int:
    from ..export import export_onnx
    from ..inference import ModelError

    try:
        res = export_onnx(args.checkpoint, args.out, opset=args.opset, check=not args.no_check)
    except ModelError as exc:
        print(f"mmpartial export-onnx: error: {exc}", file=sys.stderr)
        return 2
    brief = {k: res[k] for k in ("onnx", "sha256", "bytes", "opset", "export_s")}
    if "parity" in res:
        brief["parity"] = res["parity"]
    print(json.dumps(brief, indent=1))
    return 0


def register(sub) -> None:
    p = sub.add_parser("export-onnx", help="export an overlap-network checkpoint to ONNX")
    p.add_argument("--checkpoint", required=True, help="checkpoint (checkpoints/fold<k>.ckpt)")
    p.add_argument("--out", required=True, help="ONNX file to write")
    p.add_argument("--opset", type=int, default=ONNX_OPSET, help=f"ONNX opset (default {ONNX_OPSET}, >= {MIN_OPSET})")
    p.add_argument("--no-check", action="store_true", help="skip the torch vs onnxruntime parity check")
    p.set_defaults(func=run)
