"""Shared fixtures. Real data is found at ``$MMPARTIAL_DATA`` or ``../shared/data`` beside the checkout;
when absent, real-data tests skip on a user's machine and *fail* under CI (``CI=true``)."""
import os
from pathlib import Path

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
