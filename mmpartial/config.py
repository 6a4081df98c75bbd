"""Command-line overrides of YAML configs for ``train.py`` (:mod:`mmpartial.models.training`).

The parser is :func:`mmpartial.settings.parse_overrides`; this name stays until training loads its
settings through :func:`mmpartial.settings.load` too.
"""
from __future__ import annotations

from .settings import parse_overrides as _parse


def parse_overrides(args, error=ValueError, what="settings look like --key value"):
    """``["--a.b", "v", "--c=v", ...]`` -> ``[("a.b", value), ("c", value)]``, values parsed as YAML."""
    return _parse(args, error, what, bare=False)
