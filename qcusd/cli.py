"""The ``qcusd`` console tool (its subcommands live in :mod:`qcusd.commands`).

Like ``usdcat``: ``main(argv) -> int``, bad input is one line ``qcusd: error: …`` on stderr and
exit status 2, and no partial output is ever left behind.
"""

from __future__ import annotations

import argparse
import os
import sys

from .exceptions import QcusdError
from .limits import IMAGE_PIXELS_ENV, set_max_image_pixels
from .log import FORMATS, LEVELS, cli_logging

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
    for command in sub.choices.values():  # every command reads images: one limit for all
        command.add_argument("--max-image-pixels", type=int, default=None, metavar="N",
                             help=f"largest image (plate, mask, map) read, in pixels (default: 2^28; "
                                  f"${IMAGE_PIXELS_ENV} too)")
        _logging_options(command)
    return parser


def _logging_options(p: argparse.ArgumentParser) -> None:
    """Every command's messages go through logging (qcusd.log): how much, and in what form."""
    g = p.add_argument_group("logging")
    g.add_argument("-v", "--verbose", action="count", default=0,
                   help="more messages: -v is --log-level debug")
    g.add_argument("--log-level", choices=tuple(LEVELS), default=None,
                   help="the least severe message shown (default: info; progress lines are info)")
    g.add_argument("--log-format", choices=FORMATS, default="text",
                   help="text lines, or one JSON object per line on stderr for farm log scrapers "
                        "(bad input still ends in one plain 'qcusd: error: …' line)")


def _log_level(args) -> str:
    if args.log_level is not None:
        return args.log_level
    return "debug" if getattr(args, "verbose", 0) else "info"


def _version() -> str:
    from . import __version__

    return __version__


class _Terminated(KeyboardInterrupt):
    """SIGTERM: unwinds like Ctrl-C (workers are stopped), exit status 143."""


# The stop signal (SIGINT, SIGTERM) received while main() runs, recorded by its handlers before
# they raise. The KeyboardInterrupt a handler raises can be swallowed on its way out — USD's
# Python bindings report and drop an exception raised while one of their modules is imported,
# as do __del__ methods, weakref and atexit callbacks and any `except BaseException` in a
# library — the record cannot: the render checks it (raise_if_stopped) and main() returns
# 130 / 143 whenever it is set.
_stops: list[int] = []


def _record(signum, frame):
    if not _stops:
        _stops.append(signum)


def _terminate(signum, frame):
    _record(signum, frame)
    raise _Terminated


def _interrupt(signum, frame):
    _record(signum, frame)
    raise KeyboardInterrupt


def stop_requested() -> int | None:
    """The signal that asked this run of :func:`main` to stop, if one has (else None)."""
    return _stops[0] if _stops else None


def raise_if_stopped() -> None:
    """Raise the recorded stop again (``_Terminated`` for SIGTERM, else KeyboardInterrupt) in
    case the first one was swallowed; long-running commands call it where they would go on."""
    import signal

    sig = stop_requested()
    if sig is not None:
        raise _Terminated if sig == signal.SIGTERM else KeyboardInterrupt


def _stop_status(sig: int | None) -> int:
    import signal

    return 143 if sig == signal.SIGTERM else 130


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    _stops.clear()
    handlers = {signal.SIGTERM: _terminate}
    # Ctrl-C: only where Python's own handler is in place (an ignored SIGINT, as in a background
    # job, stays ignored; an embedding program's handler stays its own)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        handlers[signal.SIGINT] = _interrupt
    previous = {sig: signal.getsignal(sig) for sig in handlers}

    def only_record():  # once the command is over, a stop signal cannot unwind the exit path
        while True:
            try:
                for sig in handlers:
                    signal.signal(sig, _record)
                return
            except KeyboardInterrupt:  # recorded by the handler that raised it
                continue

    def status(code: int | None) -> int:
        sig = stop_requested()
        if code is None or (sig is not None and code not in (130, 143)):
            # stopped, though the command did not see it through (swallowed, or it came late)
            print("qcusd: interrupted (frames already written are complete; --resume renders the rest)",
                  file=sys.stderr)
            return _stop_status(sig)
        return code

    code = None
    try:
        try:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
            try:
                code = _main(argv)
            finally:
                only_record()
        except KeyboardInterrupt:  # one that came outside _main's own handler: the status below
            pass
        except BrokenPipeError:
            # the reader of our output went away (`qcusd eval … | head`): stop quietly, as Unix
            # tools do, instead of a traceback (and of another one when Python flushes stdout)
            try:
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            except OSError:
                pass
            return 141  # 128 + SIGPIPE, what a shell reports for a tool killed by the broken pipe
        except Exception:
            # a library the interrupt left half-initialised (a USD module whose import it cut
            # short) fails next: the run was stopped, and says so rather than with a traceback
            if stop_requested() is None:
                raise
        code = status(code)
        if argv is None:
            # The console script / `python -m qcusd`: the process ends with main(). Its exit
            # (Python's teardown, then USD's C++ destructors: ~0.1 s) is beyond Python's signal
            # handling — a KeyboardInterrupt there is reported and dropped, status 0 — so from
            # here on a stop signal ends the process by that signal, which a shell reports as
            # 130 / 143 (no traceback); one recorded just before still decides the status.
            for sig in handlers:
                signal.signal(sig, signal.SIG_DFL)
            code = status(code)
        return code
    finally:
        if argv is not None:  # called in-process (tests, scripts): the caller's handlers again
            for sig, handler in previous.items():
                signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
            _stops.clear()  # this run's stop is over: a later run_batch in this process is not stopped


def _reading(args) -> str:
    """What a command was reading, for the last-resort messages."""
    return str(getattr(args, "shot", None) or getattr(args, "composite", None) or f"qcusd {args.command}")


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code or 0)
    try:
        if getattr(args, "max_image_pixels", None) is not None:
            set_max_image_pixels(args.max_image_pixels)
        with cli_logging(_log_level(args), getattr(args, "log_format", "text")):
            return int(args.func(args))
    except QcusdError as exc:
        return _error(str(exc))
    except MemoryError:  # the last line of defence: limits are checked before allocating
        return _error(f"{_reading(args)}: out of memory (an input asks for more than this machine has; see "
                      "README 'Rendering shots from others' for the limits)")
    except RecursionError:
        return _error(f"{_reading(args)}: nested too deeply (cyclic or very deep layers, references or "
                      "prim hierarchy; expected a finite nesting)")
    except KeyboardInterrupt as exc:
        print("qcusd: interrupted (frames already written are complete; --resume renders the rest)",
              file=sys.stderr)
        sig = stop_requested()
        return _stop_status(sig) if sig is not None else (143 if isinstance(exc, _Terminated) else 130)


if __name__ == "__main__":
    sys.exit(main())
