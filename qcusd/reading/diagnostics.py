"""USD's diagnostics in qcusd's one-line errors: the first diagnostic's own words, also when
USD quotes bytes that are not UTF-8."""

from __future__ import annotations


def tf_text(exc: Exception) -> str:
    """A Tf error's text, also when USD quotes bytes that are not UTF-8 in it."""
    try:
        return str(exc)
    except UnicodeDecodeError:
        return "USD quoted bytes that are not UTF-8"


def usd_error_reason(text: str) -> str:
    """The first USD diagnostic's own words (e.g. the parser's "syntax error at line 1"),
    without pxr's internal function/file prefix ("Error in '…' at line … in file … : ")."""
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        if " : " in line and line.startswith("Error in"):
            line = line.split(" : ", 1)[1]
        line = line.strip().strip("'").strip()
        if line:
            return line if len(line) < 200 else line[:197] + "..."
    return "unreadable"
