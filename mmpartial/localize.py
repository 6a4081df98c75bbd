"""``mmpartial localize PARTIAL FULL --out DIR``: find the region of a full shape that a partial is.

The library side of ``mmpartial localize`` and ``mmpartial demo`` (:func:`localize`, :func:`demo`); the
commands (options, printed lines, exit status) are :mod:`mmpartial.commands.localize` and
:mod:`mmpartial.commands.demo`.

Stages (each reported on stderr with its time):

1. **read** both meshes (OFF/PLY/OBJ/STL) and validate them (:func:`mmpartial.io.read_mesh`);
   refuse a partial whose area exceeds ``max_area_ratio`` (default 1.1) times the full shape's,
   with the ``--partial-scale`` hint;
2. **load the network** (the shipped ONNX model, or ``--model`` ONNX/checkpoint), unless
   ``--init multistart`` without ZoomOut;
3. **localise** with the one pipeline (:func:`mmpartial.pipeline.localize_pair`, the call ``eval.py``
   makes too): normalisation, initial mask (network probability ``>= threshold``, or the multi-start
   search), the fallback for an empty network mask, and the refinement ``--refine`` (dual-spectra
   alignment, LBO or SI only, ZoomOut, or off), then, with the network, the axiomatic search's
   second opinion (``--second-opinion``, step 7 of :mod:`mmpartial.pipeline`). Its notes go to
   ``summary.json``'s warnings;
4. **write** ``mask.ply`` (the full shape in its original units, region red, the rest grey, and a
   ``quality`` scalar in [0, 1]: 1 - saturated potential after a spectral refinement, else the network
   probability), ``mask.npy`` ((n_full,) bool), ``summary.json`` and ``view.png``.

Outputs are written into a hidden temporary folder beside ``DIR`` and moved to ``DIR`` only when
everything is written, so a failed run leaves no ``DIR`` that looks complete and never loses an
earlier run's outputs before the new ones are complete. An empty final mask is an error (exit 2,
nothing written).

The output folder (:func:`resolve_out`, :func:`_prepare_out`): ``DIR`` is resolved first; the current
folder, its ancestors, the filesystem root and the home folder (and its ancestors) are refused. An
absent or empty ``DIR`` is created; one that holds only an earlier run's outputs (its
``summary.json`` names the command, and it holds nothing else) is replaced whole with ``--force``
(``demo`` replaces an earlier demo folder without it); any other non-empty ``DIR`` is refused
without ``--force``, and with ``--force`` the outputs are moved into it, replacing only files of the
output names (:data:`OUTPUT_FILES`, ``inputs/`` for the demo): mmpartial never deletes a file it did
not write. ``--partial-scale FACTOR`` multiplies the partial's coordinates by FACTOR right after
reading (other units; the file is not rewritten; recorded in ``summary.json``). Errors while
writing (permissions, a full disk, ...) are one-line :class:`LocalizeError` messages naming the path.
"""
from __future__ import annotations

import dataclasses
import logging
import json
import os
import shutil
import time
import warnings
from pathlib import Path

import numpy as np

from .mesh import Mesh
from .operators import lumped_mass
from .pipeline import ZOOMOUT, PipelineConfig, PipelineError, area_ratio, localize_pair, mesh_area, refine_defaults
from .settings import load

log = logging.getLogger(__name__)
REFINE_CHOICES = ("dual", "lbo", "si", "zoomout", "zoomout-dual", "off")
INIT_CHOICES = ("network", "multistart")


OUTPUT_FILES = ("mask.ply", "mask.npy", "summary.json", "view.png")
DEMO_INPUTS = ("partial.off", "full.off", "gt.npy")  # demo only, in ``inputs/``


class LocalizeError(ValueError):
    """Input or result that localize cannot use; the message says which file and what."""


def _os_error(exc: OSError, what: str, path=None) -> LocalizeError:
    """One line for an OSError: the path it concerns, what was being done, and the fault."""
    where = exc.filename if getattr(exc, "filename", None) else path
    return LocalizeError(f"{where}: cannot {what} ({exc.strerror or exc})")


def check_pair(partial: Mesh, full: Mesh, max_area_ratio: float = 1.1) -> float:
    """``area(partial) / area(full)``; LocalizeError (with the ``--partial-scale`` hint) when above
    ``max_area_ratio``."""
    ratio = area_ratio(partial, full)
    if ratio > max_area_ratio:
        # a power of ten that would bring the partial's area below the full shape's
        suggest = 10.0 ** -max(1, int(np.ceil(np.log10(ratio) / 2)))
        example = ("--partial-scale 0.001 (a partial in millimetres against a full shape in metres)"
                   if suggest == 1e-3 else
                   f"--partial-scale {suggest:g} for this ratio (0.001 for millimetres against metres)")
        try:
            area_ratio(partial, full, max_area_ratio)
        except PipelineError as exc:
            raise LocalizeError(f"{exc}; if the partial is in other units, pass --partial-scale FACTOR, "
                                f"e.g. {example}") from None
    return ratio


def load_gt(path, partial: Mesh, full: Mesh) -> np.ndarray:
    """Ground-truth mask (n_full,) bool from ``.npy`` (bool or 0/1 per full vertex), ``.txt`` (one 0/1
    per line), ``.map`` (pair format: full vertex per partial vertex, -1 none) or SHREC'16
    ``.baryc_gt``."""
    path = Path(path)
    if not path.is_file():
        raise LocalizeError(f"{path}: no such ground-truth file")
    suffix = path.suffix.lower()
    try:
        if suffix == ".map":
            from .data.groundtruth import region_from_vertex_map
            from .data.pairs import read_map

            return region_from_vertex_map(full, partial.F, read_map(path, partial.n_vertices, full.n_vertices))
        if suffix in (".baryc_gt", ".baryc_gt_sym"):
            from .data.groundtruth import region_from_barycentric
            from .data.shrec16 import read_baryc, read_file_faces

            file_F = read_file_faces(full.path) if full.path else full.F
            gt = read_baryc(path, partial.n_vertices, file_F.shape[0])
            return region_from_barycentric(full, partial.F, gt.tri, gt.weights, file_F=file_F)
        values = np.load(path) if suffix == ".npy" else np.loadtxt(path)
    except LocalizeError:
        raise
    except Exception as exc:
        raise LocalizeError(f"{path}: cannot read the ground truth ({exc})") from exc
    values = np.asarray(values).reshape(-1)
    if values.shape != (full.n_vertices,):
        raise LocalizeError(f"{path}: ground truth has {values.size} entries, the full shape "
                            f"{full.path or full.name} has {full.n_vertices} vertices")
    if not np.isin(values, (0, 1)).all():
        raise LocalizeError(f"{path}: ground truth must be 0/1 (or bool) per full vertex")
    return values.astype(bool)


class Stages:
    """Logs ``[i/n] name ...`` and ``[i/n] done in t s`` (INFO, :mod:`logging`) and records the times."""

    def __init__(self, n: int, quiet: bool = False):
        self.n, self.i, self.quiet, self.seconds = n, 0, quiet, {}

    def run(self, name: str, fn, *args, **kwargs):
        self.i += 1
        if not self.quiet:
            log.info("[%d/%d] %s ...", self.i, self.n, name)
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        self.seconds[name] = time.perf_counter() - t0
        if not self.quiet:
            log.info("[%d/%d] done in %.1f s", self.i, self.n, self.seconds[name])
        return out


def render_view(path, partial: Mesh, full: Mesh, mask, gt=None, up: str = "z", title: str | None = None):
    """PNG: partial (uniformly coloured as the region) beside the full shape with ``mask`` in red
    (and the ground truth when given), from two opposite viewpoints (one row each)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .viz import MASK_COLORS, draw_mesh, mask_face_colors

    cols = [(partial, np.ones(partial.n_vertices, bool), "partial"), (full, mask, "full: found region")]
    if gt is not None:
        cols.append((full, gt, "full: ground truth"))
    views = [(15.0, 60.0), (15.0, 240.0)]
    fig, axes = plt.subplots(len(views), len(cols), figsize=(3.2 * len(cols), 3.2 * len(views)), squeeze=False)
    for r, (elev, azim) in enumerate(views):
        for c, (mesh, m, caption) in enumerate(cols):
            colors = mask_face_colors(mesh.F, m) if m is not None else np.tile(MASK_COLORS[False], (mesh.n_faces, 1))
            draw_mesh(axes[r, c], mesh.V, mesh.F, colors, elev=elev, azim=azim, up=up)
            if r == 0:
                axes[r, c].set_title(caption, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def resolve_out(out) -> Path:
    """The output folder as an absolute path (symlinks resolved); LocalizeError for the current folder,
    an ancestor of it, the filesystem root, the home folder or an ancestor of it."""
    try:
        res = Path(out).expanduser().resolve()
        cwd = Path.cwd().resolve()
        home = Path.home().resolve()
    except (OSError, RuntimeError) as exc:
        raise LocalizeError(f"{out}: cannot resolve the output folder ({getattr(exc, 'strerror', None) or exc})") \
            from exc
    if res == res.parent:
        what = "the filesystem root"
    elif res == cwd:
        what = "the current folder"
    elif res in cwd.parents:
        what = "an ancestor of the current folder"
    elif res == home:
        what = "your home folder"
    elif res in home.parents:
        what = "an ancestor of your home folder"
    else:
        return res
    raise LocalizeError(f"--out {out}: is {what} ({res}); the outputs need a folder of their own, "
                        "e.g. --out localize-result")


def _owned_by_mmpartial(out: Path, commands=("localize", "demo")) -> bool:
    """True when ``out`` holds only what an earlier run of one of ``commands`` wrote: its summary.json
    names the command, and there is nothing but :data:`OUTPUT_FILES` (and the demo's ``inputs/``)."""
    try:
        summary = json.loads((out / "summary.json").read_text())
        cmd = summary.get("command") if isinstance(summary, dict) else None
        if cmd not in commands:
            return False
        for p in out.iterdir():
            if p.is_symlink():
                return False
            if p.name == "inputs" and cmd == "demo" and p.is_dir():
                if any(q.name not in DEMO_INPUTS or q.is_symlink() or not q.is_file() for q in p.iterdir()):
                    return False
            elif p.name not in OUTPUT_FILES or not p.is_file():
                return False
        return True
    except (OSError, ValueError):
        return False


def _is_demo_dir(out: Path) -> bool:
    return _owned_by_mmpartial(out, ("demo",))


def _prepare_out(out: Path, force: bool, reusable=None) -> str:
    """How the outputs will go to ``out``: "new" (absent or an empty folder), "replace" (a folder of an
    earlier run's outputs only, replaced whole: with ``force``, or when ``reusable(out)``) or "merge"
    (``force`` on a folder with other files: outputs moved in, files of the output names replaced,
    the others kept). LocalizeError when ``out`` may not be written."""
    try:
        if not out.exists():
            if out.is_symlink():
                raise LocalizeError(f"{out}: is a broken symbolic link; remove it or choose another --out")
            return "new"
        if not out.is_dir():
            raise LocalizeError(f"{out}: exists and is not a folder; mmpartial does not delete files it did not "
                                "write: remove it or choose another --out")
        entries = sorted(p.name for p in out.iterdir())
        if not entries:
            return "new"
        if reusable is not None and reusable(out):
            return "replace"
        owned = _owned_by_mmpartial(out)
    except OSError as exc:
        raise _os_error(exc, "use it as the output folder", out) from exc
    if force:
        return "replace" if owned else "merge"
    foreign = [] if owned else [n for n in entries if n not in OUTPUT_FILES]
    detail = f" and holds files mmpartial did not write ({', '.join(foreign[:3])}{', ...' if len(foreign) > 3 else ''})" \
        if foreign else ""
    raise LocalizeError(f"{out}: already exists and is not empty{detail}; choose another --out, or pass --force "
                        f"to write into it (only mmpartial's own output files {', '.join(OUTPUT_FILES)} are replaced; "
                        "other files are kept)")


def _remove_outputs(folder: Path) -> None:
    """Delete an earlier run's outputs (the known names only) and the folder if that empties it; a
    folder still holding other files (added during the run) is left, with a warning."""
    for name in OUTPUT_FILES:
        (folder / name).unlink(missing_ok=True)
    inputs = folder / "inputs"
    if inputs.is_dir() and not inputs.is_symlink():
        for name in DEMO_INPUTS:
            (inputs / name).unlink(missing_ok=True)
    try:
        if inputs.is_dir() and not inputs.is_symlink():
            inputs.rmdir()
        folder.rmdir()
    except OSError:
        log.warning("mmpartial: warning: kept %s: it holds files mmpartial did not write", folder)


def _commit(tmp: Path, out: Path, force: bool = False, reusable=None) -> None:
    """Move the finished ``tmp`` folder to ``out`` as :func:`_prepare_out` decides (checked again now:
    the folder may have changed during the run). Old outputs go only once the new ones are complete."""
    mode = _prepare_out(out, force, reusable)
    if mode == "new" and not out.exists():
        os.replace(tmp, out)
        return
    if mode == "replace":
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        try:
            os.replace(out, old)
        except OSError:  # e.g. a mount point (EBUSY): move the files in instead, as below
            old = None
        if old is not None:
            try:
                os.replace(tmp, out)
            except OSError:
                os.replace(old, out)  # put the old outputs back
                raise
            _remove_outputs(old)
            return
    # an existing folder (empty, or --force): move the files in; check every destination first, so
    # that a conflict moves nothing
    moves = []
    for src in sorted(tmp.iterdir(), key=lambda p: p.name == "summary.json"):  # summary.json last
        dst = out / src.name
        if src.is_dir():
            if dst.exists() and not dst.is_dir():
                raise LocalizeError(f"{dst}: exists and is not a folder; cannot write the outputs' {src.name}/ there")
            for f in sorted(src.iterdir()):
                if (dst / f.name).is_dir():
                    raise LocalizeError(f"{dst / f.name}: is a folder; cannot write the output file there")
                moves.append((f, dst / f.name))
        else:
            if dst.is_dir():
                raise LocalizeError(f"{dst}: is a folder; cannot write the output file {src.name} there")
            moves.append((src, dst))
    for src, dst in moves:
        dst.parent.mkdir(exist_ok=True)
        os.replace(src, dst)
    shutil.rmtree(tmp, ignore_errors=True)


def write_json(path, obj) -> None:
    """Write JSON atomically (``path.part`` then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)


def _scores(mask, gt, mass) -> dict:
    from .scores import iou, precision, recall

    return {"iou": iou(mask, gt, mass), "precision": precision(mask, gt, mass), "recall": recall(mask, gt, mass)}


def _initializer(initializer, model, cache, threshold, threads, adapt: bool = False):
    """The given initializer, else one for ``model`` (default: the shipped model); with ``adapt`` a
    :class:`mmpartial.adapt.TemplateAdapter` of the model's checkpoint (default: the shipped one)."""
    from .cache import OperatorCache
    from .inference import make_initializer, shipped_model

    if initializer is not None:
        return initializer
    m = model or (shipped_model("torch") if adapt else shipped_model("onnx") or shipped_model("torch"))
    if m is None:
        raise LocalizeError("no shipped model found (mmpartial/models/shipped/default.onnx, or $MMPARTIAL_MODEL); "
                            "pass --model M.onnx|M.ckpt, or use --init multistart (no network)")
    c = OperatorCache(None if cache == "default" else cache) if cache else None
    if adapt:
        from .adapt import TemplateAdapter

        return TemplateAdapter(m, cache=c, threshold=threshold)
    return make_initializer(m, cache=c, threshold=threshold, threads=threads)


DEFAULT = PipelineConfig()  # the default pipeline (its settings are chosen and documented there)


def _view_settings(config) -> dict | None:
    """The view step's resolved settings (:class:`mmpartial.views.ViewConfig`) as a dict, None with the step off."""
    from .views import ViewConfig

    return None if config.views == "off" else dataclasses.asdict(config.view or ViewConfig())


def localize(partial_path, full_path, out, model=None, refine: str | None = None, refine_config=None,
             refine_overrides: dict | None = None, gt=None, cache="default", threshold: float = 0.5,
             force: bool = False, quiet: bool = False, up: str = "z", max_area_ratio: float = 1.1,
             initializer=None, command: str = "localize", reusable=None, threads: int | None = None,
             init: str = "network", partial_scale: float = 1.0, extra_files: dict | None = None,
             extra_summary: dict | None = None, mask_rule: str = DEFAULT.mask_rule, union: bool = DEFAULT.union,
             views: str = DEFAULT.views, adapt: bool = False, second_opinion: str = DEFAULT.second_opinion) -> dict:
    """Run the pipeline of the module docstring; returns the summary (also in ``out/summary.json``).

    Args:
        partial_path, full_path: mesh files (or :class:`Mesh` objects).
        out: output folder (must be absent or empty unless ``force``).
        model: ONNX file or checkpoint (default: :func:`mmpartial.inference.shipped_model`).
        refine: "dual", "lbo", "si" (refinement mode), "zoomout" (the network's features refined by
            ZoomOut, :mod:`mmpartial.fmaps`; a checkpoint or an ONNX file exported with features),
            "zoomout-dual" (ZoomOut, then the dual refinement from its region, behind its cost safeguard;
            ``refine_config`` / ``refine_overrides`` on top of :data:`mmpartial.pipeline.AFTER_ZOOMOUT`) or "off";
            None: the default pipeline's (:class:`mmpartial.pipeline.PipelineConfig`; "dual" with
            ``init="multistart"``).
        refine_config: YAML of :class:`mmpartial.align.RefineConfig` (default its default file);
            refine_overrides: {setting: value} on top.
        gt: ground-truth file (see :func:`load_gt`) or (n_full,) bool array; adds IoU to the summary.
        cache: OperatorCache folder, "default" ($MMPARTIAL_CACHE or ~/.cache/mmpartial) or None.
        initializer: an :class:`mmpartial.inference.Initializer` to use instead of ``model``.
        mask_rule: "threshold" (``prob >= threshold``) or "expected_iou" (see :mod:`mmpartial.pipeline`);
            union: the final region together with the initial mask; views: "gated", "single", "rigid"
            or "off" (the rigid view fit of :mod:`mmpartial.views`, see
            :class:`mmpartial.pipeline.PipelineConfig`).
        init: "network" (the overlap network's mask, refined) or "multistart" (no network: the
            axiomatic multi-start refinement of :func:`mmpartial.multistart.multistart`).
        partial_scale: multiply the partial's coordinates by this factor right after reading (a
            partial in other units than the full shape; e.g. 0.001 for millimetres against metres).
        extra_files: {relative name: source file} copied into the output folder with the outputs.
        extra_summary: entries added to ``summary.json``.
        second_opinion: "proposals" (the axiomatic search's region where the partial fits it tightly and
            better than the network's, step 7 of :mod:`mmpartial.pipeline`), "image" (the same choice, the
            fitted partial's image as the region) or "off".
        adapt: fine-tune the network on engine partials of the full shape first
            (:mod:`mmpartial.adapt`; a checkpoint, default the shipped one; about a minute
            once per full shape, kept in the cache).
    """
    refine = PipelineConfig.default_refine(init) if refine is None else refine
    partial_scale = _check_options(refine, init, partial_scale)
    out = resolve_out(out)
    _prepare_out(out, force, reusable)
    stages = Stages(4 if init == "network" or refine in ZOOMOUT else 3, quiet)
    caught = []
    partial, full, original = stages.run("read and validate meshes", _read_pair, partial_path, full_path,
                                         partial_scale, caught)
    ratio = check_pair(partial, full, max_area_ratio)
    gt_mask = None if gt is None else _ground_truth(gt, partial, full)
    if init == "network" or refine in ZOOMOUT:
        initializer = stages.run("load the network", _initializer, initializer, model, cache, threshold, threads,
                                 adapt)
        caught.extend(training_set_notes(getattr(initializer, "info", None) or {}, original, full))
    config = _pipeline_config(init, refine, mask_rule, union, threshold, max_area_ratio, refine_config,
                              refine_overrides, views, second_opinion)
    what = f"localise: {init} initialisation, {'no refinement' if refine == 'off' else refine + ' refinement'}"
    r = stages.run(what, localize_pair, partial, full, config, initializer)
    caught.extend(r.notes)
    if not r.mask.any():
        raise LocalizeError(f"empty result: no vertex of {full.path or full.name} was assigned to the region "
                            f"(refine={refine}, threshold={threshold}); nothing written")
    mass = lumped_mass(full.V, full.F)
    summary = _summary(command, partial, full, mass, r, config, initializer, partial_scale, ratio, caught)
    summary.update(extra_summary or {})
    if gt_mask is not None:
        # the demo gives its own baselines (more draws): they are not computed again
        summary.update(_gt_summary(r, full, mass, gt_mask, baselines="baselines" not in summary))
    try:
        stages.run("write outputs", _write_outputs, out, partial, full, r, gt_mask, summary, stages, up, extra_files,
                   force, reusable)
        summary["stage_seconds"] = dict(stages.seconds)
        summary["total_seconds"] = float(sum(stages.seconds.values()))
        write_json(out / "summary.json", summary)
    except OSError as exc:
        raise _os_error(exc, "write the outputs", out) from exc
    return summary


def _check_options(refine: str, init: str, partial_scale) -> float:
    """Refuse unknown or incompatible options; returns ``partial_scale`` as a float."""
    if refine not in REFINE_CHOICES:
        raise LocalizeError(f"refine must be one of {REFINE_CHOICES}, got {refine!r}")
    if init not in INIT_CHOICES:
        raise LocalizeError(f"init must be one of {INIT_CHOICES}, got {init!r}")
    if init == "multistart" and refine in ("off", *ZOOMOUT):
        raise LocalizeError("--init multistart is a refinement: it needs --refine dual, lbo or si")
    try:
        partial_scale = float(partial_scale)
    except (TypeError, ValueError):
        raise LocalizeError(f"--partial-scale must be a number, got {partial_scale!r}") from None
    if not (np.isfinite(partial_scale) and partial_scale > 0):
        raise LocalizeError(f"--partial-scale must be a positive finite number, got {partial_scale!r}")
    return partial_scale


def _read_pair(partial_path, full_path, partial_scale: float, caught: list):
    """(partial, full, partial as read): meshes (or Mesh objects) read and validated, their warnings
    appended to ``caught``; the partial multiplied by ``partial_scale`` (the file is not rewritten).
    The partial as read is what a model's training-set hash would match."""
    from .io import read_mesh

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        partial, full = [p if isinstance(p, Mesh) else read_mesh(p) for p in (partial_path, full_path)]
    caught.extend(str(x.message) for x in w)
    scaled = partial if partial_scale == 1.0 else dataclasses.replace(partial, V=partial.V * partial_scale)
    return scaled, full, partial


def _ground_truth(gt, partial: Mesh, full: Mesh) -> np.ndarray:
    gt_mask = np.asarray(gt, bool) if isinstance(gt, np.ndarray) else load_gt(gt, partial, full)
    if gt_mask.shape != (full.n_vertices,):
        raise LocalizeError(f"ground truth has shape {gt_mask.shape}, expected ({full.n_vertices},)")
    return gt_mask


def _pipeline_config(init, refine, mask_rule, union, threshold, max_area_ratio, refine_config,
                     refine_overrides, views=DEFAULT.views, second_opinion=DEFAULT.second_opinion) -> PipelineConfig:
    from .align import RefineConfig  # torch: imported only when localizing

    try:
        after = refine_defaults(refine)  # zoomout-dual: its own defaults, then the file, then the overrides
        over = {**(refine_overrides or {}), "mode": "dual" if after else refine}
        refinement = None if refine not in ("dual", "lbo", "si", "zoomout-dual") else \
            load(RefineConfig, refine_config, over, first=after)
        return PipelineConfig(init=init, refine=refine, mask_rule=mask_rule, union=union, threshold=threshold,
                              max_area_ratio=max_area_ratio, refinement=refinement, views=views,
                              second_opinion=second_opinion)
    except ValueError as exc:
        raise LocalizeError(str(exc)) from exc


def _fraction(mask, mass) -> float | None:
    return None if mask is None else float(mass[mask].sum() / mass.sum())


def _summary(command, partial, full, mass, r, config, initializer, partial_scale, ratio, caught) -> dict:
    """summary.json's entries for one localisation (before ground truth and output files); mass:
    the full shape's vertex areas."""
    res, ref = r.init, r.spectral
    return {
        "command": command, "partial": {"path": str(partial.path or partial.name), "n_vertices": partial.n_vertices,
                                        "n_faces": partial.n_faces, "area": mesh_area(partial)},
        "full": {"path": str(full.path or full.name), "n_vertices": full.n_vertices, "n_faces": full.n_faces,
                 "area": mesh_area(full)},
        "normalisation": "both shapes scaled by c = 1/sqrt(area(full)) (full shape of unit area)", "scale": r.scale,
        "partial_scale": partial_scale, "partial_area_fraction": ratio, "init": config.init,
        "init_area_fraction": _fraction(r.init_mask, mass), "start_area_fraction": _fraction(r.start, mass),
        "area_fraction": _fraction(r.mask, mass),
        "model": _model_summary(getattr(initializer, "info", None)), "mask_rule": config.mask_rule,
        "union": config.union, "threshold": config.threshold, "refine": config.refine,
        "refine_config": None if ref is None else ref.config,
        "refine_cost": None if ref is None else ref.cost, "refine_iterations": None if ref is None else ref.n_iter,
        "init_operator_seconds": None if res is None else res.operator_seconds,
        "init_network_seconds": None if res is None else res.network_seconds,
        "views": config.views, "view_settings": _view_settings(config), "single_view": r.single_view, "view_share": r.view_share,
        "views_region": r.views_region, "view_fit_score": r.view_fit_score, "view_agreement": r.view_agreement,
        "second_opinion": config.second_opinion if config.init == "network" else None,
        "second_opinion_record": r.second_opinion,
        "pipeline_seconds": r.seconds, "warnings": caught,
    }


def _gt_summary(r, full: Mesh, mass: np.ndarray, gt_mask: np.ndarray, baselines: bool = True) -> dict:
    """Scores of the final and initial masks against the ground truth (and the trivial baselines)."""
    from .scores import trivial_baselines

    out = {"gt_area_fraction": _fraction(gt_mask, mass),
           "init_scores": None if r.init_mask is None else _scores(r.init_mask, gt_mask, mass),
           **_scores(r.mask, gt_mask, mass)}
    if baselines:
        b = trivial_baselines(gt_mask, mass=mass, F=full.F, V=full.V)
        out["baselines"] = {"all_ones_iou": b["all_ones_iou"], "random_region_iou": b["random_region_iou"]}
    return out


def _write_outputs(out: Path, partial, full, r, gt_mask, summary, stages, up, extra_files, force, reusable) -> None:
    """mask.ply, mask.npy, view.png, summary.json (+ extra files) into a hidden folder beside ``out``,
    then moved in (:func:`_commit`)."""
    from .io import write_ply
    from .viz import MASK_COLORS

    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    if tmp.exists():  # our own leftover (same process id)
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        colors = np.where(r.mask[:, None], np.array(MASK_COLORS[True]), np.array(MASK_COLORS[False]))
        write_ply(tmp / "mask.ply", full.V, full.F, colors=colors, quality=r.quality)
        np.save(tmp / "mask.npy", r.mask)
        title = f"{Path(str(partial.path or partial.name)).name} in {Path(str(full.path or full.name)).name}"
        if gt_mask is not None:
            title += f"  (IoU {summary['iou']:.3f})"
        render_view(tmp / "view.png", partial, full, r.mask, gt_mask, up=up, title=title)
        files = list(OUTPUT_FILES)
        for name, src in (extra_files or {}).items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, tmp / name)
            files.append(str(name))
        summary["stage_seconds"] = dict(stages.seconds)
        summary["files"] = files
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1))
        _commit(tmp, out, force, reusable)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# ----------------------------------------------------------------------------- demo

def demo(out="mmpartial-demo", model=None, seed: int = 0, n_vertices: int = 2000, refine: str | None = None,
         refine_overrides: dict | None = None, quiet: bool = False, cache="default", initializer=None,
         init: str = "network", force: bool = False, adapt: bool = False,
         second_opinion: str = DEFAULT.second_opinion) -> dict:
    """Make a synthetic pair (:mod:`mmpartial.data.synthetic`), localize it, and score it beside the
    all-ones and random-region baselines. Returns the summary (with ``baselines``). Without a model
    (none given and none shipped) it says so and runs the multi-start refinement instead.

    ``out`` may be absent, empty, or a folder holding only an earlier demo's outputs (replaced); any
    other folder is refused unless ``force`` (as for :func:`localize`: outputs moved in, other files
    kept)."""
    import tempfile

    from .data.synthetic import make_benchmark
    from .io import write_off
    from .scores import trivial_baselines

    from .inference import shipped_model

    out = resolve_out(out)
    _prepare_out(out, force, _is_demo_dir)
    if init == "network" and model is None and initializer is None and shipped_model("onnx") is None \
            and shipped_model("torch") is None:
        log.warning("mmpartial demo: no shipped model found (mmpartial/models/shipped/default.onnx): running the "
                    "axiomatic multi-start refinement instead (no network); pass --model to use one")
        init = "multistart"
        refine = None if refine == DEFAULT.refine else refine
    if not quiet:
        log.info("making a synthetic pair (seed %s, about %s vertices) ...", seed, n_vertices)
    s = make_benchmark(seed=seed, n_classes=1, poses_per_class=1, partials_per_pose=1, n_vertices=n_vertices)[0]
    with tempfile.TemporaryDirectory(prefix="mmpartial-demo-") as tmp:
        pp, fp, gp = Path(tmp) / "partial.off", Path(tmp) / "full.off", Path(tmp) / "gt.npy"
        write_off(pp, s.partial.V, s.partial.F)
        write_off(fp, s.full.V, s.full.F)
        np.save(gp, s.gt_full)
        b = trivial_baselines(s)
        extra = {"sample": s.name,
                 "baselines": {"all_ones_iou": b["all_ones_iou"], "random_region_iou": b["random_region_iou"],
                               "random_region_draws": b["n_draws"]}}
        summary = localize(pp, fp, out, model=model, refine=refine, refine_overrides=refine_overrides, gt=gp,
                           cache=cache, quiet=quiet, command="demo", reusable=_is_demo_dir, initializer=initializer,
                           init=init, force=force, adapt=adapt, second_opinion=second_opinion,
                           extra_files={f"inputs/{p.name}": p for p in (pp, fp, gp)},
                           extra_summary=extra)
    return summary


def training_set_notes(info: dict, partial: Mesh, full: Mesh) -> list[str]:
    """Warnings when the model's training set (16-digit mesh hashes in its metadata) holds the input.

    The partial shape in it means every score on this pair is a training score; the full shape in it
    is normal for templates and is only noted."""
    hashes = set(info.get("training_set") or ())
    if not hashes:
        return []
    from .cache import mesh_hash

    notes = []
    if mesh_hash(partial.V, partial.F)[:16] in hashes:
        msg = (f"the model ({info.get('onnx') or info.get('checkpoint')}) was trained on this partial shape "
               f"({partial.path or partial.name}): its scores on it are training scores, not a test")
        log.info(msg)  # the command prints it; library callers find it in summary["warnings"]
        notes.append(msg)
    if mesh_hash(full.V, full.F)[:16] in hashes:
        notes.append(f"note: the model saw this full shape ({full.path or full.name}) in training")
    return notes


def _model_summary(info) -> dict | None:
    if not info:
        return None
    out = {k: v for k, v in info.items() if k not in ("inputs", "outputs", "training_set")}
    if info.get("training_set"):
        out["training_set_size"] = len(info["training_set"])
    return out
