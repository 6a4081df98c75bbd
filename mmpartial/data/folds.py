"""The SHREC'16 3-fold protocol, defined by :class:`Protocol` (``configs/protocol.yaml`` is a copy for
readers, kept equal by ``tests/test_data_shrec16.py``; the package does not read the checkout).

``cuts_<class>_shape_<i>`` is in fold ``(i - 1) mod 3``; each fold holds 5 shapes of each class.
For fold ``k``: train on the other two folds, test on fold ``k``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from ..settings import to_dict


@dataclass(frozen=True)
class Protocol:
    """``cuts_<class>_shape_<i>`` is in fold ``(i - offset) mod n_folds``; ``decimation_fractions``: the
    vertex fractions of the density study."""

    dataset: str = "shrec16_cuts"
    n_folds: int = 3
    offset: int = 1
    name_pattern: str = r"^cuts_(?P<cls>[a-z]+)_shape_(?P<i>\d+)$"
    decimation_fractions: tuple = (0.5, 0.25, 0.1)


PROTOCOL = Protocol()


def protocol() -> dict:
    """The protocol settings as a dict (:class:`Protocol`'s fields)."""
    return to_dict(PROTOCOL)


def n_folds() -> int:
    return PROTOCOL.n_folds


def fold_of(name: str) -> int:
    """Fold of a SHREC'16 cuts name: ``fold_of("cuts_dog_shape_12") == (12 - 1) % 3 == 2``.

    Raises:
        ValueError: a name that is not ``cuts_<class>_shape_<i>``.
    """
    p = PROTOCOL
    m = re.match(p.name_pattern, name)
    if not m:
        raise ValueError(f"{name!r} is not a SHREC'16 cuts name (cuts_<class>_shape_<i>)")
    return (int(m.group("i")) - p.offset) % p.n_folds


def split(names, test_fold: int) -> tuple[list[str], list[str]]:
    """``(train_names, test_names)``: test = names in ``test_fold``, train = the rest (order kept)."""
    k = n_folds()
    if not 0 <= int(test_fold) < k:
        raise ValueError(f"test_fold must be in [0, {k - 1}], got {test_fold}")
    names = list(names)
    test = [n for n in names if fold_of(n) == test_fold]
    train = [n for n in names if fold_of(n) != test_fold]
    return train, test
