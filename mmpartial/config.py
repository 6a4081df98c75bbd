"""Command-line overrides of YAML configs, shared by ``train.py`` and ``eval.py``."""
from __future__ import annotations

import yaml


def parse_overrides(args, error=ValueError, what="settings look like --key value"):
    """``["--a.b", "v", "--c=v", ...]`` -> ``[("a.b", value), ("c", value)]``, values parsed as YAML.

    Raises ``error`` (an exception class) naming the offending argument.
    """
    args = list(args)
    pairs, i = [], 0
    while i < len(args):
        a = args[i]
        if not a.startswith("--"):
            raise error(f"unexpected argument {a!r} ({what})")
        if "=" in a:
            key, val = a[2:].split("=", 1)
            i += 1
        else:
            if i + 1 >= len(args):
                raise error(f"setting {a} has no value")
            key, val = a[2:], args[i + 1]
            i += 2
        pairs.append((key, yaml.safe_load(val)))
    return pairs
