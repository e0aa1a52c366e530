"""The ``qcusd`` console tool (its subcommands live in :mod:`qcusd.commands`).

Like ``usdcat``: ``main(argv) -> int``, bad input is one line ``qcusd: error: …`` on stderr and
exit status 2, and no partial output is ever left behind.
"""

from __future__ import annotations

import argparse
import sys

from .exceptions import QcusdError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


def _error(message: str) -> int:
    print(f"qcusd: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in qcusd's one-line form (exit 2)."""

    def error(self, message):  # noqa: D401 - argparse API
        self.print_usage(sys.stderr)
        print(f"qcusd: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    import importlib

    from .commands import COMMANDS

    parser = _Parser(prog="qcusd", description="Composite CG objects into photographs with global "
                     "illumination, from OpenUSD shots (Akleman's Barycentric method).")
    parser.add_argument("--version", action="version", version=f"qcusd {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f".commands.{name}", __package__)
        except Exception as exc:  # one broken command must not take the others down
            reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
            broken = sub.add_parser(name, help=f"(unavailable: {reason})")
            broken.set_defaults(func=lambda args, n=name, r=reason: _error(f"command {n!r} is unavailable ({r})"))
            continue
        module.register(sub)
    return parser


def _version() -> str:
    from . import __version__

    return __version__


class _Terminated(KeyboardInterrupt):
    """SIGTERM: unwinds like Ctrl-C (workers are stopped), exit status 143."""


def _terminate(signum, frame):
    raise _Terminated


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    installed = threading.current_thread() is threading.main_thread()
    if installed:
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    finally:
        if installed:
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except QcusdError as exc:
        return _error(str(exc))
    except KeyboardInterrupt as exc:
        print("qcusd: interrupted (frames already written are complete; --resume renders the rest)",
              file=sys.stderr)
        return 143 if isinstance(exc, _Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
