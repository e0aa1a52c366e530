#!/usr/bin/env python
"""Regenerate the qcusd USD schema plugin from ``schemas/schema.usda``.

Runs OpenUSD's ``usdGenSchema`` (shipped in the usd-core wheel as
``pxr/Usd/usdGenSchema.py``; it needs jinja2) on the codeless schema and writes
``generatedSchema.usda`` and ``plugInfo.json`` into the output folder, with the
plugInfo placeholders filled in for a resource-only plugin that lives next to its
files (Root ".", ResourcePath ".", LibraryPath "").

    python tools/gen_schema.py              # regenerate into schemas/
    python tools/gen_schema.py OUT_DIR      # regenerate into another folder
    python tools/gen_schema.py --check      # exit 1 if schemas/ is out of date

Generation always starts from an empty temporary folder, so the result depends on
schema.usda only (usdGenSchema would otherwise merge an existing plugInfo.json).
"""

from __future__ import annotations

import argparse
import difflib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCHEMAS_DIR = REPO / "schemas"
SCHEMA_SOURCE = SCHEMAS_DIR / "schema.usda"
GENERATED_FILES = ("generatedSchema.usda", "plugInfo.json")

PLUG_INFO_PLACEHOLDERS = {
    "@PLUG_INFO_ROOT@": ".",
    "@PLUG_INFO_RESOURCE_PATH@": ".",
    "@PLUG_INFO_LIBRARY_PATH@": "",
}


def usd_gen_schema_script() -> Path:
    """Path of usdGenSchema.py inside the installed usd-core (pxr) package."""
    import pxr  # the package __init__ only; no USD library is loaded here

    script = Path(pxr.__file__).resolve().parent / "Usd" / "usdGenSchema.py"
    if not script.is_file():
        raise RuntimeError(f"usdGenSchema.py not found at {script}; is usd-core installed?")
    return script


def _fill_plug_info(text: str) -> str:
    for placeholder, value in PLUG_INFO_PLACEHOLDERS.items():
        text = text.replace(placeholder, value)
    if '"Type": "resource"' not in text:
        raise RuntimeError('generated plugInfo.json is not a resource plugin ("Type": "resource")')
    if "@PLUG_INFO_" in text:
        raise RuntimeError("generated plugInfo.json still has an unknown @PLUG_INFO_...@ placeholder")
    return text


def _domains_module():
    """qcusd/domains.py, loaded by path (importing the qcusd package would register the plugin
    being generated)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("qcusd_domains", REPO / "qcusd" / "domains.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _add_domains(generated: Path) -> None:
    """Append "Domain: <text>." to the brief doc (usdGenSchema's userDocBrief) of every attribute qcusd/domains.py declares a domain
    for: the domain is declared once (there) and shown wherever USD shows the schema's docs."""
    from pxr import Sdf

    domains = _domains_module().QC_DOMAINS
    layer = Sdf.Layer.FindOrOpen(str(generated))
    found = set()
    for prim in layer.rootPrims:
        for prop in prim.properties:
            text = domains.get(prop.name)
            if text is None:
                continue
            found.add(prop.name)
            data = dict(prop.customData)
            brief = str(data.get("userDocBrief", "")).rstrip()
            data["userDocBrief"] = f"{brief} Domain: {text}." if brief else f"Domain: {text}."
            prop.customData = data
    missing = sorted(set(domains) - found)
    if missing:
        raise RuntimeError(f"qcusd/domains.py declares domains of attributes the schema lacks: {missing}")
    layer.Save()


def generate(output_dir: os.PathLike | str = SCHEMAS_DIR,
             schema: os.PathLike | str = SCHEMA_SOURCE) -> list[Path]:
    """Generate generatedSchema.usda and plugInfo.json for ``schema`` into ``output_dir``.

    Returns the paths written. Raises RuntimeError when jinja2 is missing or
    usdGenSchema fails (its output is included in the message).
    """
    try:
        import jinja2  # noqa: F401  (usdGenSchema imports it at start)
    except ImportError as exc:
        raise RuntimeError("usdGenSchema needs jinja2: pip install jinja2") from exc

    schema = Path(schema).resolve()
    output_dir = Path(output_dir).resolve()
    env = dict(os.environ)
    # Only usd-core's own plugins must be visible while generating.
    env.pop("PXR_PLUGINPATH_NAME", None)
    with tempfile.TemporaryDirectory(prefix="qcusd-genschema-") as tmp:
        proc = subprocess.run(
            [sys.executable, str(usd_gen_schema_script()), "--quiet", str(schema), tmp],
            env=env, capture_output=True, text=True, check=False)
        missing = [name for name in GENERATED_FILES if not (Path(tmp) / name).is_file()]
        if proc.returncode != 0 or missing:
            raise RuntimeError(
                f"usdGenSchema failed on {schema} (exit {proc.returncode}, missing {missing}):\n"
                f"{proc.stdout}{proc.stderr}")
        _add_domains(Path(tmp) / "generatedSchema.usda")
        plug_info = Path(tmp) / "plugInfo.json"
        plug_info.write_text(_fill_plug_info(plug_info.read_text()))
        output_dir.mkdir(parents=True, exist_ok=True)
        written = []
        for name in GENERATED_FILES:
            target = output_dir / name
            shutil.copyfile(Path(tmp) / name, target)
            written.append(target)
    return written


def check(reference_dir: os.PathLike | str = SCHEMAS_DIR,
          schema: os.PathLike | str = SCHEMA_SOURCE) -> list[str]:
    """Unified diffs (one per out-of-date file) between ``reference_dir`` and a fresh generation."""
    reference_dir = Path(reference_dir)
    diffs = []
    with tempfile.TemporaryDirectory(prefix="qcusd-genschema-check-") as tmp:
        generate(tmp, schema)
        for name in GENERATED_FILES:
            new = (Path(tmp) / name).read_text().splitlines(keepends=True)
            ref_path = reference_dir / name
            old = ref_path.read_text().splitlines(keepends=True) if ref_path.is_file() else []
            if old != new:
                diffs.append("".join(difflib.unified_diff(
                    old, new, fromfile=str(ref_path), tofile=f"regenerated/{name}")))
    return diffs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("output_dir", nargs="?", default=str(SCHEMAS_DIR),
                        help="folder to write generatedSchema.usda and plugInfo.json into "
                             "[default: %(default)s]")
    parser.add_argument("--schema", default=str(SCHEMA_SOURCE),
                        help="schema source [default: %(default)s]")
    parser.add_argument("--check", action="store_true",
                        help="do not write; exit 1 if output_dir differs from a fresh generation")
    args = parser.parse_args(argv)
    try:
        if args.check:
            diffs = check(args.output_dir, args.schema)
            for diff in diffs:
                sys.stdout.write(diff)
            if diffs:
                print(f"gen_schema: {len(diffs)} generated file(s) out of date; "
                      f"run python tools/gen_schema.py", file=sys.stderr)
                return 1
            return 0
        for path in generate(args.output_dir, args.schema):
            print(f"wrote {path}")
    except RuntimeError as exc:
        print(f"gen_schema: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
