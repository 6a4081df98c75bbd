"""The SHREC'16 3-fold protocol, read from ``configs/protocol.yaml`` (defined only there).

``cuts_<class>_shape_<i>`` is in fold ``(i - 1) mod 3``; each fold holds 5 shapes of each class.
For fold ``k``: train on the other two folds, test on fold ``k``.
"""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

PROTOCOL_PATH = Path(__file__).resolve().parents[2] / "configs" / "protocol.yaml"
# used when the package is installed without the repository's configs/ (kept equal by a test)
_DEFAULT = {"n_folds": 3, "offset": 1, "name_pattern": r"^cuts_(?P<cls>[a-z]+)_shape_(?P<i>\d+)$",
            "decimation_fractions": [0.5, 0.25, 0.1]}


@lru_cache(maxsize=1)
def protocol() -> dict:
    """The protocol settings (``configs/protocol.yaml`` if present, else the built-in copy)."""
    if PROTOCOL_PATH.is_file():
        import yaml

        return yaml.safe_load(PROTOCOL_PATH.read_text())
    return dict(_DEFAULT)


def n_folds() -> int:
    return int(protocol()["n_folds"])


def fold_of(name: str) -> int:
    """Fold of a SHREC'16 cuts name: ``fold_of("cuts_dog_shape_12") == (12 - 1) % 3 == 2``.

    Raises:
        ValueError: a name that is not ``cuts_<class>_shape_<i>``.
    """
    p = protocol()
    m = re.match(p["name_pattern"], name)
    if not m:
        raise ValueError(f"{name!r} is not a SHREC'16 cuts name (cuts_<class>_shape_<i>)")
    return (int(m.group("i")) - int(p["offset"])) % int(p["n_folds"])


def split(names, test_fold: int) -> tuple[list[str], list[str]]:
    """``(train_names, test_names)``: test = names in ``test_fold``, train = the rest (order kept)."""
    k = n_folds()
    if not 0 <= int(test_fold) < k:
        raise ValueError(f"test_fold must be in [0, {k - 1}], got {test_fold}")
    names = list(names)
    test = [n for n in names if fold_of(n) == test_fold]
    train = [n for n in names if fold_of(n) != test_fold]
    return train, test
