"""Library messages go through Python's logging (logger "qcusd" and its children); the console
tool shows them as text lines or, with --log-format json, one JSON object per line for a farm's
log scraper; -v / --log-level choose how many; the progress bar stays for terminals."""

from __future__ import annotations

import io
import json
import logging
import os
import subprocess
import sys

import pytest

import qcusd
from qcusd.batch.progress import Progress
from qcusd.cli import main
from qcusd.log import JsonFormatter, cli_logging, fields, get_logger

from shotkit import make_shot


@pytest.fixture(scope="module")
def shot(tmp_path_factory):
    return make_shot(str(tmp_path_factory.mktemp("log") / "shot"))


def _render(shot, out, *flags):
    return subprocess.run([sys.executable, "-m", "qcusd", "render", shot, "-o", str(out), "--spp", "1", *flags],
                          capture_output=True, text=True, timeout=300, check=False)


def test_library_messages_are_log_records(shot, tmp_path, caplog):
    caplog.set_level(logging.DEBUG, logger="qcusd")
    assert qcusd.render_batch(shot, tmp_path / "out", spp=1, progress=True) == 0
    frame = qcusd.render_frame(shot, 1, spp=1)
    qcusd.write_frame(frame, tmp_path / "api")
    by_logger = {}
    for r in caplog.records:
        by_logger.setdefault(r.name, []).append(r)
    done = [r for r in by_logger["qcusd.batch"] if getattr(r, "qcusd_fields", {}).get("event") == "frame_done"]
    assert len(done) == 1 and done[0].levelno == logging.INFO
    assert done[0].qcusd_fields["done"] == done[0].qcusd_fields["total"] == 1
    assert any("wrote" in r.getMessage() for r in by_logger["qcusd.api"])
    assert all(r.name.startswith("qcusd") for r in caplog.records)


def test_text_lines_by_default(shot, tmp_path):
    run = _render(shot, tmp_path / "out")
    assert run.returncode == 0, run.stderr
    lines = run.stderr.splitlines()
    assert [l for l in lines if l.startswith("qcusd: frame shot.0001 done (1/1")], lines  # no terminal: a line per frame
    assert not [l for l in lines if "debug" in l.lower() or "shot read" in l]


def test_json_lines_for_farms(shot, tmp_path):
    run = _render(shot, tmp_path / "out", "--log-format", "json", "-v")
    assert run.returncode == 0, run.stderr
    records = [json.loads(line) for line in run.stderr.splitlines()]  # every line is one JSON object
    assert records and all({"time", "level", "logger", "message"} <= set(r) for r in records)
    assert all(r["time"].endswith("Z") and r["logger"].startswith("qcusd") for r in records)
    done = [r for r in records if r.get("event") == "frame_done"]
    assert len(done) == 1 and done[0]["level"] == "info" and done[0]["done"] == 1 and done[0]["total"] == 1
    assert any(r["level"] == "debug" for r in records)  # -v


def test_log_level_warning_hides_progress(shot, tmp_path):
    run = _render(shot, tmp_path / "out", "--log-level", "warning")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert "rendered 1 frame" in run.stdout  # the command's own result is not a log message


def test_bad_input_is_still_one_plain_line(tmp_path):
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\n")
    run = _render(str(bad), tmp_path / "out", "--log-format", "json")
    assert run.returncode == 2
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("qcusd: error: "), lines
    assert not os.path.exists(tmp_path / "out")


def test_bad_log_options_are_usage_errors(shot):
    for flags in (["--log-level", "loud"], ["--log-format", "xml"]):
        run = subprocess.run([sys.executable, "-m", "qcusd", "check", shot, *flags], capture_output=True, text=True,
                             timeout=300, check=False)
        assert run.returncode == 2 and "invalid choice" in run.stderr


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_bar_stays_for_terminals(caplog):
    caplog.set_level(logging.INFO, logger="qcusd")
    term = _Terminal()
    bar = Progress(2, stream=term)
    bar.step("1")
    bar.step("2")
    assert term.getvalue().count("\r[") == 2 and term.getvalue().endswith("\n")
    assert "2/2" in term.getvalue()
    assert not [r for r in caplog.records if "done" in r.getMessage()]  # the bar replaces the lines
    with cli_logging("info", "json"):  # JSON on stderr: no bar to garble it
        quiet = _Terminal()
        Progress(1, stream=quiet).step("1")
        assert quiet.getvalue() == ""


def test_json_formatter_fields():
    record = get_logger("batch").makeRecord("qcusd.batch", logging.WARNING, __file__, 1, "frame %s failed", ("3",),
                                            None, extra=fields(event="frame_failed", frame=3.0))
    out = json.loads(JsonFormatter().format(record))
    assert out["message"] == "frame 3 failed" and out["level"] == "warning"
    assert out["event"] == "frame_failed" and out["frame"] == 3.0


def test_cli_logging_restores_the_logger():
    logger = get_logger()
    before = (logger.level, logger.propagate, list(logger.handlers))
    with cli_logging("debug", "text"):
        assert logger.level == logging.DEBUG and not logger.propagate and len(logger.handlers) == len(before[2]) + 1
    assert (logger.level, logger.propagate, list(logger.handlers)) == before
