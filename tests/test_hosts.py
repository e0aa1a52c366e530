"""What a host (usdview, Houdini, Nuke, a farm wrapper) needs: `qcusd env` names the schema
plugin folder and the site-packages folder, and they are enough — a Python started without its
site-packages finds qcusd through that folder, and a process that opened a stage before
`import qcusd` knows the schemas through PXR_PLUGINPATH_NAME; without it, it is warned."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from qcusd.cli import main
from qcusd.plugin import schemas_dir

from shotkit import REPO, make_shot

# Like every DCC: a stage is opened and a typed prim made (which builds USD's schema registry)
# before qcusd is imported.
STAGE_FIRST = """
import sys
from pxr import Usd
Usd.Stage.CreateInMemory().DefinePrim("/X", "Xform")
import qcusd
try:
    shot = qcusd.open_shot(sys.argv[1])
    print("read", shot.name)
except qcusd.SchemaRegistryError as exc:
    print("refused", type(exc).__name__)
"""


def _run(code_or_args, env=None, **kw):
    args = [sys.executable, *(["-c", code_or_args] if isinstance(code_or_args, str) else code_or_args)]
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300, check=False, **kw)


def _clean_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("PXR_PLUGINPATH_NAME", "PYTHONPATH")}


def test_env_in_process(capsys):
    assert main(["env", "--json"]) == 0
    env = json.loads(capsys.readouterr().out)
    assert env["PXR_PLUGINPATH_NAME"] == schemas_dir()
    assert os.path.isfile(os.path.join(env["PXR_PLUGINPATH_NAME"], "plugInfo.json"))
    import pxr

    # the folder that holds qcusd's dependencies (pxr among them) and its import hook
    assert os.path.dirname(os.path.dirname(pxr.__file__)) == env["site_packages"]
    assert env["python_version"] == f"{sys.version_info.major}.{sys.version_info.minor}"
    assert main(["env"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert any(l.startswith(f"export PXR_PLUGINPATH_NAME={env['PXR_PLUGINPATH_NAME']}") for l in lines)
    assert any(l.startswith(f"export PYTHONPATH={env['site_packages']}") for l in lines)


def test_env_as_a_subprocess_is_eval_able(tmp_path):
    qcusd_cmd = os.path.join(os.path.dirname(sys.executable), "qcusd")
    env = dict(_clean_env(), PXR_PLUGINPATH_NAME="/elsewhere/plugins")
    run = subprocess.run(["bash", "-c", f'eval "$({qcusd_cmd} env)" && echo "$PXR_PLUGINPATH_NAME" && '
                                        'echo "$PYTHONPATH"'], capture_output=True, text=True, env=env,
                         timeout=300, check=True)
    plugin_path, python_path = run.stdout.splitlines()
    assert plugin_path == f"{schemas_dir()}{os.pathsep}/elsewhere/plugins"  # what was set is kept
    assert python_path == _json_env()["site_packages"]


def _json_env() -> dict:
    run = _run(["-m", "qcusd", "env", "--json"], env=_clean_env())
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def test_the_site_packages_folder_is_enough():
    """A host's Python, started without site-packages (-S), imports qcusd from the folder."""
    sp = _json_env()["site_packages"]
    run = _run(["-S", "-c", f"import site; site.addsitedir({sp!r}); import qcusd; print(qcusd.__version__)"],
               env=_clean_env())
    assert run.returncode == 0 and run.stdout.strip() == "0.1.0", run.stderr


def test_a_stage_opened_before_import_warns(tmp_path):
    path = make_shot(str(tmp_path / "shot"))
    run = _run([ "-c", STAGE_FIRST, path], env=_clean_env())
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "refused SchemaRegistryError"
    warning = [l for l in run.stderr.splitlines() if "schema registry" in l]
    assert len(warning) == 1 and "QcPlate" in warning[0] and f"PXR_PLUGINPATH_NAME={schemas_dir()}" in warning[0]
    assert "qcusd env" in warning[0]


def test_pxr_pluginpath_name_makes_the_schemas_known_from_the_start(tmp_path):
    path = make_shot(str(tmp_path / "shot"))
    run = _run(["-c", STAGE_FIRST, path], env=dict(_clean_env(), PXR_PLUGINPATH_NAME=_json_env()["PXR_PLUGINPATH_NAME"]))
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "read shot"
    assert "schema registry" not in run.stderr


def test_importing_qcusd_first_needs_nothing(tmp_path):
    path = make_shot(str(tmp_path / "shot"))
    run = _run(["-c", STAGE_FIRST.replace("import qcusd\n", "").replace("import sys\n", "import sys\nimport qcusd\n"),
                path], env=_clean_env())
    assert run.stdout.strip() == "read shot" and "schema registry" not in run.stderr, run.stderr


def test_without_pxr_the_import_says_what_to_install():
    """usd-core is the "usd" extra (a host brings its own pxr): without any pxr, one clear error."""
    run = _run("import sys; sys.modules['pxr'] = None; import qcusd", env=_clean_env())
    assert run.returncode == 1
    assert "ImportError: qcusd needs OpenUSD's Python bindings (pxr): pip install 'qcusd[usd]'" in run.stderr


def test_usd_core_is_an_extra_that_install_sh_installs():
    tomllib = pytest.importorskip("tomllib")  # 3.11+; the packaging facts are the same on 3.10

    with open(os.path.join(REPO, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)["project"]
    assert not [d for d in project["dependencies"] if d.lower().startswith("usd-core")]
    assert any(d.startswith("usd-core") for d in project["optional-dependencies"]["usd"])
    assert any(d.startswith("usd-core") for d in project["optional-dependencies"]["test"])
    assert project["requires-python"] == ">=3.10"
    script = open(os.path.join(REPO, "install.sh")).read()
    assert 'extra="[usd]"' in script and 'extra="[usd,test]"' in script
