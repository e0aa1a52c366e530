"""qcusd's logging: every library message goes through Python's :mod:`logging`, to the logger
``qcusd`` or a child of it (``qcusd.batch``, ``qcusd.api``, …), so a host (a DCC, a farm
wrapper) routes them like its own. The library attaches no handler: a host that configures
none still sees warnings (Python's last-resort handler prints them on stderr).

The console tool attaches one handler for the run of a command (:func:`cli_logging`): plain
lines, or one JSON object per line (``--log-format json``) for farm log scrapers. Its one-line
``qcusd: error: …`` contract for bad input is the CLI's own and stays plain text.

A record may carry structured fields for the JSON form: ``log.info(msg, extra=fields(frame=…))``.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import logging
import sys
from collections.abc import Iterator

ROOT = "qcusd"
#: the ``--log-level`` names, lowest first
LEVELS: dict[str, int] = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING,
                          "error": logging.ERROR}
FORMATS = ("text", "json")
_FIELDS = "qcusd_fields"  # the LogRecord attribute holding a record's structured fields


def get_logger(name: str = "") -> logging.Logger:
    """The logger ``qcusd`` or its child ``qcusd.<name>``."""
    return logging.getLogger(f"{ROOT}.{name}" if name else ROOT)


def fields(**values) -> dict:
    """``extra=`` for a record whose JSON form carries ``values`` as its own keys."""
    return {_FIELDS: values}


class JsonFormatter(logging.Formatter):
    """One JSON object per record: time (UTC, ISO 8601), level, logger, message, and the
    record's structured fields (:func:`fields`)."""

    def format(self, record: logging.LogRecord) -> str:
        stamp = datetime.datetime.fromtimestamp(record.created, datetime.timezone.utc)
        out = {"time": stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z"),
               "level": record.levelname.lower(), "logger": record.name, "message": record.getMessage()}
        for key, value in getattr(record, _FIELDS, {}).items():
            out.setdefault(key, value)
        if record.exc_info:
            out["exception"] = self.formatException(record.exc_info)
        return json.dumps(out, default=str, ensure_ascii=False)


class TextFormatter(logging.Formatter):
    """The console tool's lines: a message that names itself (``qcusd: …``) as it is, others
    as ``qcusd: <level>: …`` (info and debug without the level)."""

    def format(self, record: logging.LogRecord) -> str:
        message = record.getMessage()
        if record.exc_info:
            message += "\n" + self.formatException(record.exc_info)
        if message.startswith(f"{ROOT}:"):
            return message
        if record.levelno >= logging.WARNING:
            return f"{ROOT}: {record.levelname.lower()}: {message}"
        return f"{ROOT}: {message}"


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is at the time of the record (pytest's capture, a
    redirected stream), not the one at set-up."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def structured() -> bool:
    """True while the console tool logs JSON lines (a terminal progress bar would garble them)."""
    return any(isinstance(h.formatter, JsonFormatter) for h in get_logger().handlers)


def level_of(name: str | int) -> int:
    """A ``--log-level`` name (or a logging level number) as a level number; ValueError otherwise."""
    if isinstance(name, int):
        return name
    try:
        return LEVELS[str(name).lower()]
    except KeyError:
        raise ValueError(f"log level {name!r}: expected one of {', '.join(LEVELS)}") from None


@contextlib.contextmanager
def cli_logging(level: str | int = "info", fmt: str = "text") -> Iterator[logging.Handler]:
    """For the run of one command: the ``qcusd`` logger at ``level`` with one stderr handler in
    ``fmt`` ("text" or "json"); everything as it was afterwards (main() may run again in the
    same process)."""
    if fmt not in FORMATS:
        raise ValueError(f"log format {fmt!r}: expected one of {', '.join(FORMATS)}")
    logger = get_logger()
    handler = _StderrHandler()
    handler.setFormatter(JsonFormatter() if fmt == "json" else TextFormatter())
    before = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(level_of(level))
    logger.propagate = False  # an embedding host's root handlers would print each line twice
    try:
        yield handler
    finally:
        logger.removeHandler(handler)
        logger.setLevel(before[0])
        logger.propagate = before[1]
