"""The ``mmpartial`` command: one subcommand per module of :mod:`mmpartial.commands`.

Each command module has ``register(subparsers)``; :func:`build_parser` calls them in the order of
:data:`mmpartial.commands.COMMANDS`. :func:`main` also sets up the commands' logging and turns a
:class:`~mmpartial.mesh.MeshError` or :class:`~mmpartial.spectra.SpectralError` into one line and exit 2."""
from __future__ import annotations

import argparse
import importlib
import logging
import sys

from .commands import COMMANDS
from .mesh import MeshError
from .spectra import SpectralError


class _StderrHandler(logging.StreamHandler):
    """Writes to the ``sys.stderr`` of the moment (so redirections and captures see the lines)."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def configure_logging(level=logging.INFO) -> None:
    """The commands' logging: ``mmpartial.*`` progress and diagnostics at ``level`` and above on stderr,
    as bare lines. Idempotent; library users configure logging themselves."""
    logger = logging.getLogger("mmpartial")
    logger.setLevel(level)
    if not any(isinstance(h, _StderrHandler) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(message)s"))
        logger.addHandler(handler)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mmpartial", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(f"{__package__}.commands.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    configure_logging()
    try:
        return int(args.func(args) or 0)
    except (MeshError, SpectralError) as exc:
        print(f"mmpartial {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
