"""The stage boundaries, enforced with import-linter: the renderer never imports pxr, the
compositor never imports Mitsuba, Dr.Jit or pxr, reading never imports Mitsuba (but for the
proxy stage's lazy mesh ray casts), and the proxy, renderer and compositor stages never import
one another (qcusd.pipeline joins them). The contracts are in pyproject.toml.

import-linter reads the package from the filesystem, so the test lays it out as an install
does (renderer/ and schemas/ mapped into qcusd/, pyproject.toml's package-dir) in a temporary
folder: the same whether qcusd is installed normally or in editable mode."""

import os
import shutil
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_import_contracts_are_kept(tmp_path):
    ignore = shutil.ignore_patterns("__pycache__")
    shutil.copytree(os.path.join(REPO, "qcusd"), tmp_path / "qcusd", ignore=ignore)
    shutil.copytree(os.path.join(REPO, "renderer"), tmp_path / "qcusd" / "renderer", ignore=ignore)
    shutil.copytree(os.path.join(REPO, "schemas"), tmp_path / "qcusd" / "schemas", ignore=ignore)
    tool = os.path.join(os.path.dirname(sys.executable), "lint-imports")
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    # --config: import-linter 2.15 (what pip installs for Python 3.10) takes no positional config file
    proc = subprocess.run([tool, "--config", os.path.join(REPO, "pyproject.toml")], cwd=str(tmp_path),
                          capture_output=True, text=True, env=env, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "4 kept, 0 broken" in out
