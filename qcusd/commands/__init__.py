"""The ``qcusd`` subcommands, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a
function ``(args) -> int``. :data:`COMMANDS` lists them in ``--help`` order; adding a command
is one module and one entry here.
"""

COMMANDS = ("check", "render", "eval", "sample", "lights", "material", "camera", "proxy", "place", "shadows",
            "report", "env", "nuke", "studio")
