"""Untrusted shot files (GitHub issue 11, part 5): Hypothesis-drawn mutations of small shots must
meet the bad-input contract of README "Using it" — ``check`` and ``render`` exit 0 or 2, exit 2
with a ``qcusd: error:`` line and no traceback, ``render`` writing nothing when the input is bad
and nothing ever outside its output folder, ``check`` 2 ⇔ ``render`` 2, no hang.

The mutators, the sandbox and the contract are in ``tests/fuzzkit.py``. Each group test runs
every case of its group and then fails once, listing every distinct finding (so one run shows
them all). Profiles: ``QCUSD_FUZZ_PROFILE=fast`` (default: ~60 cases, real subprocesses, a few
minutes on 2 cores), ``medium`` (~210) or ``long`` (~1060, mostly in-process);
``QCUSD_FUZZ_MODE=subprocess|inprocess|mixed`` overrides how the commands run. The counts per
outcome class are printed at the end of the session; ``tools/fuzz_report.py`` runs the same
cases outside pytest.
"""

from __future__ import annotations

import os
import tempfile

import pytest

import fuzzkit as fk


class _Summary:
    """A pytest plugin (registered by the ``fuzz_summary`` fixture) printing the outcome table."""

    def __init__(self):
        self.outcomes: list[fk.Outcome] = []

    def pytest_terminal_summary(self, terminalreporter):
        if not self.outcomes:
            return
        tr = terminalreporter
        tr.section(f"qcusd fuzz summary (profile {fk.profile_name()})")
        for line in fk.summary_table(self.outcomes).splitlines():
            tr.write_line(line)
        if any(o.failed for o in self.outcomes):
            for line in fk.format_failures(self.outcomes, limit=60).splitlines():
                tr.write_line(line)


@pytest.fixture(scope="session")
def fuzz_summary(request):
    plugin = request.config.pluginmanager.get_plugin("qcusd-fuzz-summary")
    if plugin is None:
        plugin = _Summary()
        request.config.pluginmanager.register(plugin, "qcusd-fuzz-summary")
    return plugin


@pytest.fixture(scope="session")
def seeds():
    for name in fk.RENDERED_SEEDS + fk.BUNDLED_SEEDS:
        fk.seed_dir(name)


# -- the harness itself --------------------------------------------------------------------------

def test_png_crafting():
    import struct
    import zlib

    data = fk.png_bytes(30000, 20000, idat=zlib.compress(b"\x00" * 64))
    assert len(data) < 200 and data[:8] == b"\x89PNG\r\n\x1a\n"
    assert struct.unpack(">II", data[16:24]) == (30000, 20000)
    small = fk.png_bytes(5, 3)
    raw = zlib.decompress(small[8 + 25 + 8:-12 - 4])
    assert len(raw) == 3 * (1 + 5 * 3)


def test_cases_are_deterministic(seeds):
    for group in fk.GROUPS:
        first = fk.draw(group, profile="fast")
        assert repr(first) == repr(fk.draw(group, profile="fast")), group  # repr: NaN args
        assert len(first) >= len(fk.canonical_cases(group))


def test_explore_runs_the_listed_cases(seeds, monkeypatch, tmp_path):
    """``explore`` (what the fuzz tests run) draws exactly the cases ``draw`` (``--list``) lists."""
    ran = []
    monkeypatch.setattr(fk, "run_case", lambda case, base, **kw: ran.append(case) or fk.Outcome(
        case, [], [], "skipped", "-"))
    for group in ("prop", "layer", "bundled"):
        ran.clear()
        fk.explore(group, str(tmp_path), profile="fast")
        assert repr(ran) == repr(fk.draw(group, profile="fast")), group


def test_cases_do_not_depend_on_the_session(seeds):
    """The same cases in a fresh interpreter as in this session (which imported other modules:
    Hypothesis would otherwise mix their constants into the draws)."""
    import hashlib
    import subprocess
    import sys

    code = ("import sys, hashlib; sys.path.insert(0, %r); import fuzzkit as fk; "
            "print(hashlib.md5(repr([fk.draw(g, profile='fast') for g in fk.GROUPS]).encode()).hexdigest())"
            % fk.TESTS)
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()[-1]
    here = hashlib.md5(repr([fk.draw(g, profile="fast") for g in fk.GROUPS]).encode()).hexdigest()
    assert fresh == here


def test_long_profile_has_over_1000_cases(seeds):
    assert sum(len(fk.draw(g, profile="long")) for g in fk.GROUPS) >= 1000


def test_harness_sees_writes_outside(tmp_path, seeds):
    """The sandbox flags a file written beside the output folder, one named like the product in
    /tmp, a victim changed through a link, and a file left in the output folder on exit 2."""
    case = fk.Case("prop", "none", "kit", "identity", expect="valid")
    ws = fk.materialize(case, str(tmp_path))
    before = fk.watch_before(ws)
    stray = os.path.join(tempfile.gettempdir(), f"{fk.MARKER}_selftest_{os.getpid()}.exr")
    with open(os.path.join(ws.outside, "victim.txt"), "a") as f:
        f.write("touched")
    os.makedirs(ws.out)
    open(os.path.join(ws.out, "frame.exr"), "w").close()
    open(stray, "w").close()
    try:
        esc = fk.escapes(ws, before)
        assert stray in esc
        changes = fk.diff(before.tree, fk.snapshot(ws.root))
    finally:
        fk.clean_escapes(esc)
    assert not os.path.exists(stray)
    bad = fk.Run("render", [], "fake", rc=2, stderr="qcusd: error: bad\n")
    kinds = {f.kind for f in fk.judge(case, ws, [bad], {"render": (changes, esc)})}
    assert {"wrote-outside", "wrote-on-error"} <= kinds
    tb = fk.Run("check", [], "fake", rc=2, stderr="Traceback (most recent call last):\n  File x\nKeyError: 'a'\n")
    found = fk.judge(case, ws, [tb], {})
    assert [f.detail for f in found if f.kind == "traceback"] == ["KeyError: 'a' (exit 2)"]
    assert "valid-rejected" in {f.kind for f in found}
    failed = fk.Run("render", [], "fake", rc=1, stderr="qcusd: frame 1 failed: boom\nqcusd: 1 frame failed: 1\n")
    assert "frames-failed" in {f.kind for f in fk.judge(case, ws, [failed], {})}
    uncaught = fk.Run("render", [], "fake", rc=1, stderr="Traceback (most recent call last):\n  x\nOSError: y\n")
    assert [f.kind for f in fk.judge(case, ws, [uncaught], {})] == ["traceback"]
    crash = fk.Run("check", [], "fake", rc=-11, stderr="Fatal Python error: Segmentation fault\n")
    assert "crash" in {f.kind for f in fk.judge(case, ws, [crash], {})}


@pytest.mark.parametrize("seed", fk.RENDERED_SEEDS + fk.BUNDLED_SEEDS)
def test_seed_shots_are_valid(seed, tmp_path, seeds):
    """Unmutated, every seed checks clean and the rendered ones render (else the fuzz means nothing)."""
    case = fk.Case("prop", "none", seed, "identity", expect="valid")
    o = fk.run_case(case, str(tmp_path), mode="subprocess")
    assert o.klass in ("ok-render", "ok-check"), fk.format_failures([o]) + "\n" + "\n".join(
        f"{r.command}: rc {r.rc}: {r.stderr[-800:]}" for r in o.runs)


# -- the fuzz ------------------------------------------------------------------------------------

@pytest.mark.parametrize("group", fk.GROUPS)
def test_untrusted_shots(group, tmp_path, seeds, fuzz_summary):
    outcomes = fk.explore(group, str(tmp_path))
    fuzz_summary.outcomes.extend(outcomes)
    ran = [o for o in outcomes if o.klass != "skipped"]
    assert ran, f"no {group} case ran"
    failed = [o for o in ran if o.failed]
    assert not failed, fk.format_failures(ran)
