"""The stage boundaries, enforced with import-linter on the installed package: the renderer never
imports pxr, the compositor never imports Mitsuba, Dr.Jit or pxr, reading never imports Mitsuba
(but for the proxy stage's lazy mesh ray casts), and the proxy, renderer and compositor stages
never import one another (qcusd.pipeline joins them). The contracts are in pyproject.toml."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_import_contracts_are_kept():
    tool = os.path.join(os.path.dirname(sys.executable), "lint-imports")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the installed package
    proc = subprocess.run([tool, os.path.join(REPO, "pyproject.toml")], cwd=os.path.dirname(sys.executable),
                          capture_output=True, text=True, env=env, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "4 kept, 0 broken" in out
