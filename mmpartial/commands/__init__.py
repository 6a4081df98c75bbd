"""The subcommands of ``mmpartial``, one module per command (``demo`` shares ``localize``'s options).

Each module has ``register(subparsers)``, which adds its parser and sets ``func`` to the function that
runs it (``args -> exit status``); :mod:`mmpartial.cli` registers them in the order of
:data:`COMMANDS`. A command module parses, calls the library and prints; the library functions it
calls live in the library modules, which never import this package. Building the parser imports no
torch: the commands that need it (``export-onnx``, ``refine``) import their library modules when
they run.
"""

# command modules, in the order ``mmpartial --help`` lists them; add one line per new command
COMMANDS = [
    "spectrum",
    "retrieval",
    "inspect",
    "make_partials",
    "export_onnx",
    "localize",
    "demo",
    "refine",
]
