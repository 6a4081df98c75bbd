"""Shared fixtures. Real data is found at ``$MMPARTIAL_DATA`` or ``../shared/data`` beside the checkout;
when absent, real-data tests skip on a user's machine and *fail* under CI (``CI=true``)."""
import os
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def _data_root():
    env = os.environ.get("MMPARTIAL_DATA")
    for cand in ([Path(env)] if env else []) + [REPO.parent / "shared" / "data"]:
        if cand.is_dir():
            return cand
    return None


def _need(sub: str) -> Path:
    root = _data_root()
    path = root / sub if root is not None else None
    if path is None or not path.exists():
        msg = f"real data {sub!r} not found (set MMPARTIAL_DATA or put shared/data beside the checkout)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(msg + " -- required under CI")
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def data_root() -> Path:
    return _need("")


@pytest.fixture(scope="session")
def shrec_root() -> Path:
    return _need("shrec16")


@pytest.fixture(scope="session")
def tosca_archive() -> Path:
    return _need("tosca/tosca_hires_76.tar.xz")


@pytest.fixture()
def cache_dir(tmp_path):
    return tmp_path / "cache"


# ----------------------------------------------------------------------------- small models, eval.py

SMALL_NET = dict(width=16, n_blocks=2, head_blocks=1, n_attention=1, heads=2, n_hks=8)
TINY_EVAL = ["--synthetic.n_classes", "2", "--synthetic.partials_per_pose", "3", "--synthetic.n_vertices", "700",
             "--refine_settings.max_iter", "8", "--no-progress"]


@pytest.fixture(scope="session")
def fold_models(tmp_path_factory):
    """Tiny untrained fold checkpoints and their ONNX files: ``fold{0,1,2}.ckpt`` / ``.onnx``."""
    from mmpartial.export import export_onnx, untrained_net, write_checkpoint
    from mmpartial.models.dataset import DataSettings

    d = tmp_path_factory.mktemp("models")
    st = DataSettings(n_full=500, n_partial=300, k=24, n_samples=48)
    for fold in range(3):
        path = write_checkpoint(d / f"fold{fold}.ckpt", untrained_net(seed=fold, **SMALL_NET), st)
        export_onnx(path, d / f"fold{fold}.onnx", check=False)
    return d


@pytest.fixture()
def eval_run():
    """``eval_run(out, *flags)``: eval.py's exit code on the tiny synthetic benchmark into ``out``."""
    sys.path.insert(0, str(REPO))
    import eval as eval_script

    def run(out, *args):
        argv = ["--config", str(REPO / "configs/eval/synthetic.yaml"), "--out", str(out), *TINY_EVAL, *args]
        return eval_script.main(argv)

    return run


# ----------------------------------------------------------------------------- a disk and its sub-region

def bumpy_disk_arrays(n_rings=12, scale=10.0):
    """Bumpy disk of radius ``scale``; large, so its curvature is small and the SI factor
    s = |K|^0.33 well below 1: the SI spectrum is several times the LBO one, as on SHREC'16."""
    from mmpartial.primitives import disk

    V, F = disk(n_rings)
    V = V.copy()
    V[:, 2] = 0.15 * np.sin(2.5 * V[:, 0]) * np.cos(2.0 * V[:, 1]) + 0.1 * V[:, 0] ** 2
    return V * scale, F


def submesh(V, F, keep):
    """Faces with all vertices in ``keep``, re-indexed: (V_sub, F_sub, region mask on the full)."""
    faces = F[keep[F].all(axis=1)]
    used = np.unique(faces)
    new = -np.ones(len(V), np.int64)
    new[used] = np.arange(used.size)
    region = np.zeros(len(V), bool)
    region[used] = True
    return V[used], new[faces], region


@pytest.fixture(scope="module")
def pair():
    """(full bumpy disk, its part with x < 2.5 as the partial, that region's mask on the full)."""
    from mmpartial.mesh import Mesh

    V, F = bumpy_disk_arrays()
    Vp, Fp, region = submesh(V, F, V[:, 0] < 2.5)
    return Mesh.from_arrays(V, F, name="full"), Mesh.from_arrays(Vp, Fp, name="partial"), region


@pytest.fixture(scope="module")
def blob():
    """A bumpy, asymmetric sphere (mmpartial.primitives.icosphere(4) deformed): no rotation maps it onto
    itself, so a wrong rigid fit shows."""
    import numpy as np

    from mmpartial.mesh import Mesh
    from mmpartial.primitives import icosphere

    V, F = icosphere(4)
    V = V * (1 + 0.15 * np.sin(3 * V[:, [0]]) * np.cos(2 * V[:, [1]]) + 0.1 * V[:, [2]])
    V[:, 0] *= 1.4
    return Mesh.from_arrays(V, F, name="blob", quiet=True)
