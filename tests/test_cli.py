"""The ``mmpartial spectrum`` command, through ``python -m mmpartial`` and the console script."""
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from mmpartial.cache import operator_bundle
from mmpartial.io import read_mesh, write_mesh
from mmpartial.primitives import icosphere

REPO = Path(__file__).resolve().parents[1]


def run(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run(args, capture_output=True, text=True, env=env, cwd=kw.get("cwd", REPO), timeout=120)


@pytest.fixture(scope="module")
def sphere_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "sphere.ply"
    write_mesh(path, *icosphere(3))
    return path


def console_script():
    """The command the ``mmpartial`` console script runs: the installed one, else the declared entry point."""
    exe = shutil.which("mmpartial")
    if exe:
        return [exe]
    target = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]["mmpartial"]
    module, func = target.split(":")
    return [sys.executable, "-c", f"import sys; from {module} import {func}; sys.exit({func}())"]


@pytest.mark.parametrize("how", ["module", "script"])
def test_spectrum_json(sphere_file, how):
    cmd = [sys.executable, "-m", "mmpartial"] if how == "module" else console_script()
    out = run(cmd + ["spectrum", str(sphere_file), "--k", "9", "--json"])
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["n_vertices"] == 642 and res["alpha"] == 0.33
    # the unit sphere: 0, then 2 (x3), then 6 (x5)
    lbo = np.array(res["lbo"])
    assert abs(lbo[0]) < 1e-8
    assert np.allclose(lbo[1:4], 2, rtol=0.02) and np.allclose(lbo[4:9], 6, rtol=0.02)
    # the same numbers as the library; on a sphere K = 1 so s = 1 and SI = LBO
    b = operator_bundle(read_mesh(sphere_file))
    assert np.allclose(lbo, b.spectrum(9, "lbo", "dirichlet")[0], rtol=1e-9, atol=1e-12)
    assert np.allclose(res["si"], lbo, rtol=0.05, atol=1e-8)


def test_spectrum_table(sphere_file):
    out = run([sys.executable, "-m", "mmpartial", "spectrum", str(sphere_file), "--k", "4", "--alpha", "0.5"])
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert "642 vertices" in lines[0] and "alpha=0.5" in lines[0]
    assert lines[1].split() == ["i", "LBO", "SI-LBO"] and len(lines) == 2 + 4


@pytest.mark.parametrize("content, message", [
    (None, "no such file"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n", "cannot parse OFF"),
    ("OFF\n3 1 0\n0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n", "NaN/inf"),
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n", "zero total area"),  # issue 15: was ZeroDivisionError
    ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "too few for 20 eigenvalues"),  # all on the boundary
])
def test_bad_file_gives_clear_error(tmp_path, content, message):
    path = tmp_path / "bad.off"
    if content is not None:
        path.write_text(content)
    out = run([sys.executable, "-m", "mmpartial", "spectrum", str(path)])
    assert out.returncode != 0
    assert "error" in out.stderr and message in out.stderr and str(path) in out.stderr
    assert "Traceback" not in out.stderr
