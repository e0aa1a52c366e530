"""The qcusd schema plugin: generated files up to date, registration at import, and the
rule that only qcusd.schema spells qc: property names."""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import qcusd
from qcusd import plugin
from qcusd import schema as qc
from pxr import Plug, Usd

REPO = Path(__file__).resolve().parents[1]
GEN_TOOL = REPO / "tools" / "gen_schema.py"
GENERATED = ("generatedSchema.usda", "plugInfo.json")


def _load_gen_tool():
    spec = importlib.util.spec_from_file_location("qcusd_gen_schema", GEN_TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _clean_env():
    """Environment for a fresh interpreter that imports the same qcusd as this process."""
    env = dict(os.environ)
    env.pop("PXR_PLUGINPATH_NAME", None)
    package_root = str(Path(qcusd.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(
        [package_root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=_clean_env(), cwd="/",
                          capture_output=True, text=True, timeout=120)


# --- generated files --------------------------------------------------------------------

def test_generated_files_are_up_to_date(tmp_path):
    pytest.importorskip("jinja2", reason="usdGenSchema needs jinja2 to regenerate the schema")
    tool = _load_gen_tool()
    written = tool.generate(tmp_path)
    assert sorted(p.name for p in written) == sorted(GENERATED)
    for name in GENERATED:
        committed = (REPO / "schemas" / name).read_text()
        regenerated = (tmp_path / name).read_text()
        assert regenerated == committed, (
            f"schemas/{name} is out of date with schemas/schema.usda: "
            f"run python tools/gen_schema.py and commit the result")


def test_gen_tool_check_mode():
    pytest.importorskip("jinja2", reason="usdGenSchema needs jinja2 to regenerate the schema")
    proc = subprocess.run([sys.executable, str(GEN_TOOL), "--check"], env=_clean_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_installed_schema_files_match_repo():
    installed = Path(plugin.schemas_dir()).resolve()
    for name in GENERATED + ("schema.usda",):
        assert (installed / name).read_text() == (REPO / "schemas" / name).read_text(), (
            f"installed {installed / name} differs from the repo's; reinstall qcusd")


def test_plug_info_is_a_resource_plugin():
    text = (REPO / "schemas" / "plugInfo.json").read_text()
    assert "@PLUG_INFO_" not in text
    body = "".join(line for line in text.splitlines(True) if not line.lstrip().startswith("#"))
    (entry,) = json.loads(body)["Plugins"]
    assert entry["Name"] == "qcusd"
    assert entry["Type"] == "resource"
    assert (entry["Root"], entry["ResourcePath"], entry["LibraryPath"]) == (".", ".", "")
    types = entry["Info"]["Types"]
    assert set(types) == {"QcPlate", "QcMock3D", "QcShadowModel", "QcProxyAPI", "QcLightAPI",
                          "QcBarycentricMaterialAPI", "QcInsertAPI", "QcRenderSettingsAPI"}
    assert types["QcMock3D"]["bases"] == ["UsdGeomImageable"]
    assert types["QcPlate"]["bases"] == ["UsdTyped"]
    assert all(types[t]["bases"] == ["UsdAPISchemaBase"] for t in types if t.endswith("API"))


def test_schemas_init_is_empty():
    assert (REPO / "schemas" / "__init__.py").read_bytes() == b""


def test_registered_plugin_is_the_package_folder():
    registered = Plug.Registry().GetPluginWithName("qcusd")
    assert registered is not None and registered.isResource
    assert Path(registered.resourcePath).resolve() == Path(plugin.schemas_dir()).resolve()


# --- registration -----------------------------------------------------------------------

def test_clean_interpreter_import_registers_schemas():
    proc = _run("import qcusd; from pxr import Usd; "
                "assert Usd.SchemaRegistry().FindConcretePrimDefinition('QcPlate')")
    assert proc.returncode == 0, proc.stderr


def test_clean_interpreter_schema_module():
    proc = _run(
        "from qcusd import schema as qc\n"
        "from pxr import Usd, UsdGeom\n"
        "s = Usd.Stage.CreateInMemory()\n"
        "p = qc.ProxyAPI.Apply(UsdGeom.Plane.Define(s, '/p').GetPrim())\n"
        "assert p.GetIorAttr().Get() == 1.5\n"
        "assert qc.Plate.Define(s, '/plate').GetColorSpaceAttr().Get() == 'encoded'\n")
    assert proc.returncode == 0, proc.stderr
    assert "Error" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr


def test_register_schemas_twice_is_harmless():
    plugin.register_schemas()
    plugin.register_schemas()
    assert Usd.SchemaRegistry().FindConcretePrimDefinition("QcPlate")
    assert len([p for p in Plug.Registry().GetAllPlugins() if p.name == "qcusd"]) == 1
    # even when forced to register the same folder again with Plug
    proc = _run(
        "import qcusd\n"
        "from qcusd import plugin\n"
        "from pxr import Plug, Usd\n"
        "plugin._registered = False\n"
        "plugin.register_schemas(); plugin.register_schemas()\n"
        "assert Plug.Registry().RegisterPlugins(plugin.schemas_dir()) == []\n"
        "assert len([p for p in Plug.Registry().GetAllPlugins() if p.name == 'qcusd']) == 1\n"
        "assert Usd.SchemaRegistry().FindAppliedAPIPrimDefinition('QcProxyAPI')\n")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "", proc.stderr


def test_schema_registry_built_before_import_is_reported():
    """USD quirk: Usd.SchemaRegistry ignores plugins registered after it was built."""
    proc = _run(
        "from pxr import Usd\n"
        "Usd.Stage.CreateInMemory().DefinePrim('/x', 'Xform')\n"
        "import qcusd\n"
        "assert not Usd.SchemaRegistry().FindConcretePrimDefinition('QcPlate')\n"
        "from qcusd.exceptions import QcusdError\n"
        "try:\n"
        "    import qcusd.schema\n"
        "except QcusdError as e:\n"
        "    print(e)\n"
        "else:\n"
        "    raise SystemExit('no error')\n")
    assert proc.returncode == 0, proc.stderr
    assert "import qcusd before" in proc.stdout and "PXR_PLUGINPATH_NAME" in proc.stdout


# --- nobody else spells qc: property names ------------------------------------------------

_QC_NAME = re.compile(r"qc:[A-Za-z0-9_]+(:[A-Za-z0-9_]+)*")


def _python_sources():
    roots = [Path(qcusd.__file__).resolve().parent, REPO / "renderer"]
    # schema.py spells the names; domains.py is the one table of their value domains, keyed by
    # name because tools/gen_schema.py loads it without qcusd to write the domains into the docs
    # (test_domains checks every key is a schema attribute)
    own = {Path(qc.__file__).resolve(), Path(qcusd.__file__).resolve().parent / "domains.py"}
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            if path.resolve() not in own:
                yield path


def test_only_schema_module_spells_qc_property_names():
    offenders = []
    for path in _python_sources():
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and _QC_NAME.fullmatch(node.value)):
                offenders.append(f"{path}:{node.lineno}: {node.value!r}")
    assert not offenders, ("use qcusd.schema accessors instead of qc: names:\n"
                           + "\n".join(offenders))
