"""Fuzzing qcusd with untrusted shot files (GitHub issue 11, part 5): the mutators, a sandboxed
harness and the bad-input contract, shared by ``tests/test_fuzz_shots.py`` and
``tools/fuzz_report.py``.

A *case* is one mutation of one *seed* shot: ``kit`` (``shotkit.make_shot``, 64x48),
``kit_product`` (the same with a UsdRender Product and RenderVars), ``kit_anim`` (the CG object's
``xformOp:translate`` time-sampled over frames 1-2) — these are checked and rendered — and
copies of the bundled ``three_lights``, ``mirror``, ``cleargrasp_table`` (a depth-map EXR, a
JPEG plate, a referenced Teapot) and ``cleargrasp_glass`` (a normal map) shots, only checked. Hypothesis
draws the cases (``derandomize=True``: the same cases on every run); the mutators are

* ``prop``    one authored property of the root layer: deleted, NaN/±inf, negated, zero, huge,
              int limits, empty/truncated/long arrays, another arity or type, garbage tokens and
              asset paths, a bad time sample; relationships retargeted;
* ``file``    one file the layer references: missing, empty, truncated, corrupt bytes, another
              size, a directory, a FIFO, symlinks (outside, to a directory, dangling, a loop), a
              PNG header claiming 30000x20000 (small on disk), other pixel formats;
* ``layer``   the shot file: garbage, truncated, flipped bytes, invalid UTF-8, garbage crate
              files, cyclic sublayers and references, missing/garbage/FIFO sublayers;
* ``product`` the RenderProduct's productName: escaping (``..``, absolute), degenerate, long,
              control characters, inside sub-folders, through symlinks planted in the output;
* ``meta``    stage metadata (start/end time codes, time codes per second, up axis, …);
* ``output``  render's ``-o``: under a file, empty, 5000 characters, in /proc, a directory where
              ``<shot>.summary.json`` or a frame goes, …;
* ``options`` render's other options with bad values.

Each case runs in its own folder ``<base>/cNNNN/`` holding the shot copy (``qcusd_fuzz_shot/``),
a sibling ``outside/`` (victim files), ``cwd/`` (the commands' working folder), ``tmp/`` (their
TMPDIR) and the output folder ``out/``. The whole folder is snapshotted before and after each
command (``lstat``, no symlink followed); the ancestors of the folder, /tmp, $HOME and the
repository are watched for new entries named like the product (they contain ``qcusd_fuzz``), and
every path an escaping productName could reach is watched too.

The contract (``judge``): ``check`` and ``render`` exit 0 or 2 (render 1 — frames failed — is a
finding for a fuzz case); exit 2 has a ``qcusd: error:`` line; no ``Traceback (most recent call
last)`` ever; ``check`` writes nothing; on exit 2 ``render`` wrote nothing (its output folder
missing or empty); ``check`` 2 ⇔ ``render`` 2 (unless the mutation is of render's environment or
options only); render 0 wrote an EXR; nothing is ever written (or removed) outside the output
folder; no command runs longer than its timeout. Inputs known to be invalid (a missing plate,
garbage for a layer) must be rejected, known-valid ones accepted; an accepted NaN/wrong type is
counted as ``garbage-accepted`` (not a failure: whether it matters is hard to know).

Profiles (``QCUSD_FUZZ_PROFILE``): ``fast`` (default, subprocesses, ~60 cases, ~3 minutes on 2
cores), ``medium`` (~210, subprocesses) and ``long`` (~1060; in-process through
``qcusd.cli.main`` — stdout/stderr and the native stderr captured, no exception may escape —
with a subprocess for every tenth case and for every case that could crash, hang or allocate a
lot). ``QCUSD_FUZZ_MODE`` overrides the mode. Subprocesses run with ``sys.executable -m qcusd``
in the environment of the caller (so ``PYTHONPATH`` reaches them), 4 GB of address space, no
core files, and are killed with their process group on a timeout.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import re
import shutil
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import zlib
from dataclasses import dataclass, field
from typing import Any

from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

TESTS = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(TESTS)
if TESTS not in sys.path:
    sys.path.insert(0, TESTS)

MARKER = "qcusd_fuzz"
SHOT_DIR = f"{MARKER}_shot"  # the shot's folder: its name is the shot's name (qcusd.shot)
SHOT_FILE = "shot.usda"
PRODUCT_NAME = f"{MARKER}_product.####.exr"  # kit_product's productName
CHECK_TIMEOUT = 30.0
RENDER_TIMEOUT = 60.0
MEMORY_LIMIT = 4 << 30  # address space of a subprocess (the machine must survive a bomb)
FILE_SIZE_LIMIT = 1 << 30
TRACEBACK = "Traceback (most recent call last)"
RENDER_ARGS = ("--spp", "1", "-q")

PROFILE_ENV = "QCUSD_FUZZ_PROFILE"
MODE_ENV = "QCUSD_FUZZ_MODE"  # subprocess | inprocess | mixed (default: from the profile)

#: generated cases over all groups (the canonical cases of each group run on top of these)
PROFILE_CASES = {"fast": 30, "medium": 200, "long": 1300}
PROFILE_MODE = {"fast": "subprocess", "medium": "subprocess", "long": "mixed"}
for _name, _n in PROFILE_CASES.items():
    settings.register_profile(f"qcusd-fuzz-{_name}", max_examples=_n, deadline=None, derandomize=True,
                              database=None, phases=(Phase.explicit, Phase.generate), print_blob=False,
                              suppress_health_check=list(HealthCheck))

GROUPS = ("prop", "file", "layer", "product", "meta", "output", "options", "bundled")
GROUP_WEIGHT = {"prop": 6, "file": 4, "layer": 3, "product": 3, "meta": 2, "output": 2, "options": 1, "bundled": 3}

RENDERED_SEEDS = ("kit", "kit_product", "kit_anim")
BUNDLED_SEEDS = ("three_lights", "mirror", "cleargrasp_table", "cleargrasp_glass")
#: shots/_assets folders a bundled seed references (as ../_assets/…): copied beside each case's shot
SEED_ASSETS = {"cleargrasp_table": ("cleargrasp", "usdwg/Teapot"), "cleargrasp_glass": ("usdwg/Teapot",)}


def profile_name() -> str:
    name = os.environ.get(PROFILE_ENV, "fast").strip() or "fast"
    if name not in PROFILE_CASES:
        raise ValueError(f"{PROFILE_ENV}={name!r}: expected one of {', '.join(PROFILE_CASES)}")
    return name


def profile_mode(profile: str | None = None) -> str:
    return os.environ.get(MODE_ENV) or PROFILE_MODE[profile or profile_name()]


def group_budget(group: str, profile: str | None = None) -> int:
    total = PROFILE_CASES[profile or profile_name()]
    return max(1, round(total * GROUP_WEIGHT[group] / sum(GROUP_WEIGHT.values())))


# ============================================================================================
# Cases
# ============================================================================================

@dataclass(frozen=True)
class Case:
    group: str            # the test group (GROUPS)
    kind: str             # the mutator: prop, file, layer, product, meta, output, options
    seed: str
    op: str
    target: str = ""      # a property path, a file of the shot, …
    arg: Any = None       # hashable parameters
    expect: str = "either"  # what check should say: valid | invalid | either
    render_only: bool = False  # render's environment or options: the shot itself is intact
    heavy: bool = False   # may crash, hang or allocate a lot: always a subprocess

    @property
    def commands(self) -> tuple[str, ...]:
        if self.seed in BUNDLED_SEEDS:
            return ("check",)
        if self.kind in ("output", "options"):
            return ("render",)
        return ("check", "render")

    def describe(self) -> str:
        arg = self.arg
        if isinstance(arg, bytes):
            arg = f"<{len(arg)} bytes {arg[:12]!r}…>"
        text = repr(arg)
        if len(text) > 90:
            text = text[:60] + f"…<{len(text)} chars>"
        where = f" {self.target}" if self.target else ""
        return f"[{self.seed}] {self.kind}:{self.op}{where}" + (f" arg={text}" if self.arg is not None else "")


class Inapplicable(Exception):
    """This mutation cannot be authored on this seed (counted as skipped)."""


# ============================================================================================
# Seeds
# ============================================================================================

_SEED_CACHE: dict[str, str] = {}
_SEED_ROOT: list[str] = []


def _seed_root() -> str:
    if not _SEED_ROOT:
        import atexit

        root = tempfile.mkdtemp(prefix="qcfzseeds_")
        atexit.register(shutil.rmtree, root, True)
        _SEED_ROOT.append(root)
    return _SEED_ROOT[0]


def seed_dir(name: str) -> str:
    """A folder holding the seed shot (shot.usda and its files); built once per process."""
    if name in _SEED_CACHE:
        return _SEED_CACHE[name]
    folder = os.path.join(_seed_root(), name)
    if name in BUNDLED_SEEDS:
        shutil.copytree(os.path.join(REPO, "shots", name), folder, symlinks=True,
                        ignore=shutil.ignore_patterns("truth*.png", "*.py", "__pycache__", "samples.json", "README.md"))
    else:
        import shotkit
        from pxr import Gf, UsdRender

        path = shotkit.make_shot(folder, name=SHOT_FILE)
        if name in ("kit_product", "kit_anim"):
            stage = shotkit.edit(path)
            if name == "kit_product":
                product = UsdRender.Product.Define(stage, "/Render/Products/Comp")
                product.CreateProductNameAttr(PRODUCT_NAME)
                product.CreateResolutionAttr(Gf.Vec2i(shotkit.W, shotkit.H))
                for var, source in (("Comp", "comp"), ("Shadow", "shadow")):
                    v = UsdRender.Var.Define(stage, f"/Render/Vars/{var}")
                    v.CreateSourceNameAttr(source)
                    product.CreateOrderedVarsRel().AddTarget(v.GetPath())
                settings_ = UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings"))
                settings_.CreateProductsRel().SetTargets([product.GetPath()])
            else:
                from pxr import UsdGeom

                xf = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/CG/Object"))
                op = xf.AddTranslateOp()
                op.Set(Gf.Vec3d(0, 0, 0), 1.0)
                op.Set(Gf.Vec3d(1.5, -1.0, 0), 2.0)
                stage.SetStartTimeCode(1)
                stage.SetEndTimeCode(2)
            stage.GetRootLayer().Save()
            del stage
    _SEED_CACHE[name] = folder
    return folder


def seed_assets() -> str:
    """A copy of the shots/_assets folders the bundled seeds reference."""
    folder = os.path.join(_seed_root(), "_assets")
    if not os.path.isdir(folder):
        for sub in sorted({a for v in SEED_ASSETS.values() for a in v}):
            shutil.copytree(os.path.join(REPO, "shots", "_assets", sub), os.path.join(folder, sub), symlinks=True)
    return folder


def _layer(path: str):
    from pxr import Sdf

    return Sdf.Layer.OpenAsAnonymous(path)


def seed_properties(seed: str) -> list[str]:
    """Every property authored in the seed's root layer (attributes and relationships), sorted."""
    key = f"props:{seed}"
    if key not in _SEED_CACHE:
        from pxr import Sdf

        layer = _layer(os.path.join(seed_dir(seed), SHOT_FILE))
        props: list[str] = []

        def visit(path):
            if path.IsPropertyPath() and not path.IsTargetPath():
                props.append(str(path))

        layer.Traverse(Sdf.Path.absoluteRootPath, visit)
        _SEED_CACHE[key] = sorted(set(props))  # type: ignore[assignment]
    return _SEED_CACHE[key]  # type: ignore[return-value]


def seed_files(seed: str) -> list[str]:
    """The files the seed's root layer references (asset values, relative to the shot folder)."""
    key = f"files:{seed}"
    if key not in _SEED_CACHE:
        folder = seed_dir(seed)
        text = open(os.path.join(folder, SHOT_FILE), encoding="utf-8").read()
        assets = seed_assets() if seed in SEED_ASSETS else None
        files = set()
        for m in re.findall(r"@(\.\.?/[^@]+)@", text):
            local = os.path.normpath(os.path.join(folder, m))
            if m.startswith("../_assets/") and assets:
                local = os.path.join(os.path.dirname(assets), os.path.normpath(m[3:]))
            if os.path.isfile(local):
                files.add(m[2:] if m.startswith("./") else m)
        files = sorted(files)
        _SEED_CACHE[key] = files  # type: ignore[assignment]
    return _SEED_CACHE[key]  # type: ignore[return-value]


def seed_prop_info(seed: str, prop: str) -> tuple[str, str, bool, bool]:
    """(category, type name, is an array, has time samples) of a seed property."""
    key = f"info:{seed}"
    if key not in _SEED_CACHE:
        from pxr import Sdf

        layer = _layer(os.path.join(seed_dir(seed), SHOT_FILE))
        info = {}
        for p in seed_properties(seed):
            spec = layer.GetPropertyAtPath(Sdf.Path(p))
            if isinstance(spec, Sdf.RelationshipSpec):
                info[p] = ("rel", "rel", False, False)
                continue
            tn = spec.typeName
            info[p] = (_category(str(tn)), str(tn), bool(tn.isArray), bool(layer.ListTimeSamplesForPath(p)))
        _SEED_CACHE[key] = info  # type: ignore[assignment]
    return _SEED_CACHE[key][prop]  # type: ignore[index]


def _category(type_name: str) -> str:
    base = type_name[:-2] if type_name.endswith("[]") else type_name
    if base == "bool":
        return "bool"
    if base.startswith(("int", "uint", "uchar")):
        return "int"
    if base in ("token", "string"):
        return "text"
    if base == "asset":
        return "asset"
    if base.startswith(("float", "double", "half", "color", "point", "vector", "normal", "texCoord", "matrix",
                        "frame", "timecode")):
        return "float"
    return "other"


# ============================================================================================
# Strategies
# ============================================================================================

FLOAT_OPS = ("nan", "inf", "-inf", "negate", "zero", "huge", "int_max", "tiny", "first_nan")
INT_OPS = ("negate", "zero", "int_max", "int_min", "minus_one", "as_fraction")
TEXT_OPS = ("garbage", "empty_text", "long_text", "control_chars")
ASSET_OPS = ("missing_asset", "empty_asset", "outside_copy", "escape_copy", "asset_dir", "proc_file", "url")
ARRAY_OPS = ("empty_array", "truncate_array", "long_array")
COMMON_OPS = ("delete", "as_string", "as_token", "wrong_arity", "timesample_bad")
REL_OPS = ("delete", "clear", "missing_target", "self_target", "property_target", "wrong_kind", "many_targets")
#: ops whose value is plainly garbage: accepting it is counted as garbage-accepted
GARBAGE_OPS = {"nan", "inf", "-inf", "huge", "int_max", "int_min", "first_nan", "as_string", "as_token", "wrong_arity",
               "timesample_bad", "garbage", "control_chars", "long_text", "as_fraction", "missing_target",
               "property_target", "wrong_kind", "many_targets", "corrupt", "flip", "bad_utf8"}
INVALID_PROP_OPS = {"missing_asset", "asset_dir", "proc_file", "url"}


def is_garbage(case: Case) -> bool:
    """Whether the mutation's value is plainly garbage (accepting it is worth counting)."""
    if case.op in GARBAGE_OPS or case.op == "up_axis":
        return True
    if case.kind == "meta" and case.op != "default_prim":
        values = case.arg if isinstance(case.arg, tuple) else (case.arg,)
        return any(isinstance(v, float) and not math.isfinite(v) for v in values) or (
            case.op == "start_end" and case.arg[1] < case.arg[0])
    return False


def prop_ops(seed: str, prop: str) -> tuple[str, ...]:
    cat, tname, is_array, _ = seed_prop_info(seed, prop)
    if cat == "rel":
        return REL_OPS
    ops = list(COMMON_OPS)
    ops += {"float": FLOAT_OPS, "int": INT_OPS, "text": TEXT_OPS, "asset": ASSET_OPS, "bool": ("flip",)}.get(cat, ())
    if is_array:
        ops += ARRAY_OPS
        if cat == "text":
            ops = [o for o in ops if o not in ("empty_text", "long_text")]
    if cat == "text" and "token" in tname:
        ops.remove("as_token")
    return tuple(ops)


_TEXT = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",), exclude_characters="\x00"),
                min_size=0, max_size=24)


def _prop_case(group: str, seed: str, prop: str, op: str, arg=None) -> Case:
    expect = "invalid" if op in INVALID_PROP_OPS else "either"
    return Case(group, "prop", seed, op, prop, arg, expect)


def prop_cases(group: str = "prop", seeds=("kit", "kit", "kit", "kit_product", "kit_anim")) -> st.SearchStrategy:
    def for_seed(seed):
        return st.sampled_from(seed_properties(seed)).flatmap(
            lambda prop: st.sampled_from(prop_ops(seed, prop)).flatmap(
                lambda op: _prop_arg(seed, prop, op).map(lambda arg: _prop_case(group, seed, prop, op, arg))))

    return st.sampled_from(seeds).flatmap(for_seed)


def _prop_arg(seed, prop, op):
    timesampled = seed_prop_info(seed, prop)[3]
    if op == "garbage":
        return _TEXT
    if timesampled and op in FLOAT_OPS + INT_OPS + ARRAY_OPS:
        return st.sampled_from((1.0, 2.0))  # which time sample
    return st.none()


FILE_OPS = ("missing", "empty", "truncated", "corrupt", "wrong_size", "directory", "fifo", "symlink_outside",
            "symlink_dir", "symlink_dangling", "symlink_loop", "huge_header", "text_content", "zero_size_png",
            "gray_png", "rgba16_png", "trailing_garbage")  # (a PNG header whatever the file's format)
FILE_INVALID = {"missing", "empty", "wrong_size", "directory", "fifo", "symlink_dir", "symlink_dangling",
                "symlink_loop", "huge_header", "text_content", "zero_size_png"}
FILE_HEAVY = {"fifo", "huge_header"}
PNG_OPS = ("gray_png", "rgba16_png")
EXR_OPS = ("inf_exr", "nan_exr", "one_channel_exr")
FILE_INVALID |= {"inf_exr"}  # README: ±inf in a depth map is a problem (NaN is "no data")


def file_ops(target: str) -> tuple[str, ...]:
    ext = os.path.splitext(target)[1].lower()
    ops = [o for o in FILE_OPS if o not in PNG_OPS]
    if ext == ".png":
        ops += PNG_OPS
    elif ext == ".exr":
        ops += EXR_OPS
    if ext not in (".png", ".jpg", ".jpeg", ".exr"):
        ops = [o for o in ops if o not in ("wrong_size", "huge_header", "zero_size_png")]
    return tuple(ops)


def _file_arg(op):
    if op == "truncated":
        return st.integers(0, 999).map(lambda k: k / 1000)  # fraction of the file kept
    if op == "corrupt":
        return st.lists(st.tuples(st.integers(0, 9999), st.integers(1, 255)), min_size=1, max_size=6).map(tuple)
    if op == "wrong_size":
        return st.sampled_from(((32, 24), (65, 48), (64, 47), (1, 1), (48, 64), (128, 96)))
    if op == "huge_header":
        return st.sampled_from(((30000, 20000), (65535, 65535), (2147483647, 1), (1, 2147483647)))
    return st.none()


def _file_case(group, seed, target, op, arg) -> Case:
    layer_file = target.endswith((".usd", ".usda", ".usdc"))  # a referenced layer: USD's parsers
    return Case(group, "file", seed, op, target, arg, "invalid" if op in FILE_INVALID and not layer_file else "either",
                heavy=op in FILE_HEAVY or layer_file)


def file_cases(group: str = "file", seeds=("kit", "kit", "kit_product")) -> st.SearchStrategy:
    return st.sampled_from(seeds).flatmap(
        lambda seed: st.sampled_from(seed_files(seed)).flatmap(
            lambda target: st.sampled_from(file_ops(target)).flatmap(
                lambda op: _file_arg(op).map(lambda arg: _file_case(group, seed, target, op, arg)))))


LAYER_OPS = ("garbage", "truncated", "flip", "bad_utf8", "empty", "crate_garbage", "crate_flip",
             "cyclic_sublayers", "self_sublayer", "sublayer_missing", "sublayer_garbage", "sublayer_fifo",
             "sublayer_dir", "cyclic_reference", "internal_reference_cycle", "self_reference",
             "shot_is_directory", "shot_dangling_symlink", "shot_missing")
LAYER_HEAVY = {"crate_garbage", "crate_flip", "sublayer_fifo"}
TEXT_LAYER_OPS = ("truncated", "flip", "bad_utf8", "cyclic_sublayers", "cyclic_reference", "internal_reference_cycle")


def _layer_arg(op):
    if op in ("garbage", "crate_garbage", "sublayer_garbage"):
        return st.binary(min_size=0, max_size=600)
    if op == "truncated":
        return st.integers(0, 999).map(lambda k: k / 1000)
    if op in ("flip", "crate_flip"):
        return st.lists(st.tuples(st.integers(0, 9999), st.integers(1, 255)), min_size=1, max_size=8).map(tuple)
    if op == "bad_utf8":
        return st.tuples(st.integers(0, 9999), st.sampled_from((b"\xff", b"\xc3", b"\xed\xa0\x80", b"\xf8\x88\x80\x80\x80",
                                                                 b"\x00", b"\xef\xbb\xbf")))
    return st.none()


def _layer_case(group, seed, op, arg) -> Case:
    expect = "either"
    if op in ("shot_is_directory", "shot_dangling_symlink", "shot_missing", "empty"):
        expect = "invalid"
    elif op in ("garbage", "crate_garbage") and not bytes(arg).lstrip().startswith((b"#usda", b"#sdf")):
        expect = "invalid"
    return Case(group, "layer", seed, op, "", arg, expect, heavy=op in LAYER_HEAVY)


def layer_cases(group: str = "layer", seeds=("kit", "kit", "kit_product"), ops=LAYER_OPS) -> st.SearchStrategy:
    return st.tuples(st.sampled_from(seeds), st.sampled_from(ops)).flatmap(
        lambda so: _layer_arg(so[1]).map(lambda arg: _layer_case(group, so[0], so[1], arg)))


# product names: "{outside}" is the case's outside folder, "{root}" the case folder
PRODUCT_NAMES = (
    "../qcusd_fuzz_up.####.exr", "../../../../tmp/qcusd_fuzz_x.####.exr",
    "../../../../../../../../../../../../../../../../tmp/qcusd_fuzz_deep.####.exr",
    "{outside}/qcusd_fuzz_abs.####.exr", "{root}/qcusd_fuzz_root.####.exr", "/", ".", "..", "./", ".exr", "",
    "####", "x" * 300 + ".####.exr", "qcusd_fuzz_" + "y" * 250 + ".####.exr", "a/" * 200 + "qcusd_fuzz_deep.exr",
    "qcusd_fuzz_nl\n.####.exr", "qcusd_fuzz_cr\r\x01\x1b[2J.####.exr", "qcusd_fuzz_tab\t.####.exr",
    "sub/dir/qcusd_fuzz_x.####.exr", "sub/../qcusd_fuzz_in.####.exr", "sub/../../qcusd_fuzz_out.####.exr",
    "./././qcusd_fuzz_dots.####.exr", "qcusd_fuzz_trailing.####.exr/", "//qcusd_fuzz_dslash.####.exr",
    "~/qcusd_fuzz_home.####.exr", "$HOME/qcusd_fuzz_env.####.exr", "qcusd_fuzz_x.<F>.exr",
    "qcusd_fuzz_x.<F4>.####.exr", "qcusd_fuzz.%04d.exr", "qcusd_fuzz_png.####.png", "-", " ", "..exr",
    "qcusd_fuzz_ü€😀.####.exr", "qcusd_fuzz_x.####.exr.exr", "C:\\qcusd_fuzz\\win.####.exr",
)
PRODUCT_VALID = {"sub/dir/qcusd_fuzz_x.####.exr", "./././qcusd_fuzz_dots.####.exr", "qcusd_fuzz_x.<F>.exr"}
#: planted in the output folder before render; the productName goes through them
PLANTED = {"planted_dir_link": f"link/{MARKER}_x.####.exr",          # out/link -> outside/dir
           "planted_file_link": f"{MARKER}_planted.####.exr",        # out/<frame>.exr -> outside/victim.exr
           "planted_dangling_link": f"{MARKER}_planted.####.exr"}    # out/<frame>.png -> nowhere


def _product_case(group, name, planted=None) -> Case:
    if planted:  # the shot is fine (check 0); render may write or refuse, but never through the link
        return Case(group, "product", "kit_product", planted, "", PLANTED[planted], "either", render_only=True)
    return Case(group, "product", "kit_product", "name", "", name, "valid" if name in PRODUCT_VALID else "either")


_NAME_ALPHABET = st.characters(codec="utf-8", exclude_categories=("Cs",), exclude_characters="\x00/")


def product_cases(group: str = "product") -> st.SearchStrategy:
    fixed = st.sampled_from(PRODUCT_NAMES).map(lambda n: _product_case(group, n))
    random_names = st.tuples(st.sampled_from(("", "../", "sub/", "./", "../../", "..//")),
                             st.text(alphabet=_NAME_ALPHABET, max_size=30),
                             st.sampled_from(("", ".####.exr", ".exr", ".<F>.exr", ".png", "####"))).map(
        lambda t: _product_case(group, t[0] + MARKER + "_" + t[1] + t[2]))
    planted = st.sampled_from(sorted(PLANTED)).map(lambda p: _product_case(group, None, p))
    return st.one_of(fixed, fixed, random_names, planted)


_NUM = (math.nan, math.inf, -math.inf, 1e9, -1e9, 1e15, 1e300, 0.0, -1.0, 0.5, 1.5, 100001.0, 2.0)
META_OPS = ("start_end", "time_codes_per_second", "frames_per_second", "meters_per_unit", "up_axis", "default_prim")


def _meta_arg(op):
    if op == "start_end":
        return st.tuples(st.sampled_from((1.0,) + _NUM), st.sampled_from((1.0,) + _NUM))
    if op in ("time_codes_per_second", "frames_per_second", "meters_per_unit"):
        return st.sampled_from((math.nan, math.inf, -math.inf, 0.0, -24.0, 1e-300, 1e300))
    if op == "up_axis":
        return st.sampled_from(("Q", "", "x", "Zed", "z\n"))
    return st.sampled_from(("Nope", "", "Render", "Shot/Plate", "0bad"))


def meta_cases(group: str = "meta") -> st.SearchStrategy:
    return st.sampled_from(META_OPS).flatmap(lambda op: _meta_arg(op).map(
        lambda arg: Case(group, "meta", "kit", op, "", arg, heavy=op == "start_end")))


OUTPUT_OPS = ("under_file", "is_file", "empty", "long_component", "long_path", "proc", "dev_null_child",
              "summary_is_dir", "frame_exr_is_dir", "frame_png_is_dir", "sidecar_is_dir", "dangling_symlink",
              "newline", "relative_up", "symlink_loop")
OUTPUT_VALID = {"newline", "relative_up"}
OUTPUT_EITHER = {"empty", "dangling_symlink"}


def output_cases(group: str = "output") -> st.SearchStrategy:
    return st.sampled_from(OUTPUT_OPS).map(lambda op: Case(
        group, "output", "kit", op, "", None,
        "valid" if op in OUTPUT_VALID else "either" if op in OUTPUT_EITHER else "invalid", render_only=True))


OPTION_ARGS = (
    ("--frames", "nan"), ("--frames", "1-1e9"), ("--frames", "1-2x0"), ("--frames", "1-2x-1"), ("--frames", "2"),
    ("--frames", "0"), ("--frames", "1e400"), ("--frames", ""), ("--frames", "1,1"), ("--frames", "inf"),
    ("--frames", "1-100000000000000000000"), ("--frames", "1x"), ("--frames", "--1"),
    ("--spp", "0"), ("--spp", "-1"), ("--spp", "abc"), ("--spp", "99999999999999999999"),
    ("--compression", "bogus"), ("--compression", ""), ("--retries", "-1"), ("--chunk", "0"), ("--workers", "0"),
    ("--workers", "-3"), ("--dask-local", "0"), ("--scheduler", "bogus://x"), ("--scheduler", "tcp://[::1"),
)


def option_cases(group: str = "options") -> st.SearchStrategy:
    # heavy: an accepted --frames/--workers value could start a huge batch (a subprocess can be killed)
    return st.sampled_from(OPTION_ARGS).map(lambda a: Case(group, "options", "kit", "argv", "", a, "either",
                                                           render_only=True, heavy=True))


def bundled_cases(group: str = "bundled") -> st.SearchStrategy:
    return st.one_of(prop_cases(group, BUNDLED_SEEDS), file_cases(group, BUNDLED_SEEDS),
                     layer_cases(group, BUNDLED_SEEDS, TEXT_LAYER_OPS))


STRATEGIES = {"prop": prop_cases, "file": file_cases, "layer": layer_cases, "product": product_cases,
              "meta": meta_cases, "output": output_cases, "options": option_cases, "bundled": bundled_cases}


def canonical_cases(group: str) -> list[Case]:
    """The cases issue 11 names explicitly, run in every profile before the generated ones."""
    g = group
    if g == "prop":
        return [_prop_case(g, "kit_anim", "/Shot/CG/Object.xformOp:translate", "nan", 2.0),
                _prop_case(g, "kit", "/Shot/Lights/Sun.xformOp:rotateXYZ", "timesample_bad"),
                _prop_case(g, "kit", "/Shot/Plate.qc:file", "delete"),
                _prop_case(g, "kit", "/Shot/Materials/Object.qc:illuminationRange", "wrong_arity"),
                _prop_case(g, "kit", "/Shot/ShadowModels/Ground.qc:colors", "empty_array"),
                _prop_case(g, "kit", "/Shot/CG/Object/Cube.faceVertexIndices", "int_max")]
    if g == "file":
        return [_file_case(g, "kit", "plate.png", "missing", None),
                _file_case(g, "kit", "plate.png", "huge_header", (30000, 20000)),
                _file_case(g, "kit", "plate.png", "truncated", 0.5),
                _file_case(g, "kit", "sunmask.png", "symlink_dir", None),
                _file_case(g, "kit", "sunmask.png", "symlink_outside", None),
                _file_case(g, "kit", "sunmask.png", "wrong_size", (32, 24))]
    if g == "layer":
        return [_layer_case(g, "kit", "garbage", b"\x89\x00garbage\xff" * 8),
                _layer_case(g, "kit", "cyclic_sublayers", None),
                _layer_case(g, "kit", "cyclic_reference", None),
                _layer_case(g, "kit", "bad_utf8", (1500, b"\xff"))]
    if g == "product":
        return [_product_case(g, "../../../../tmp/qcusd_fuzz_x.####.exr"),
                _product_case(g, "{outside}/qcusd_fuzz_abs.####.exr"),
                _product_case(g, "/"),
                _product_case(g, "sub/dir/qcusd_fuzz_x.####.exr"),
                _product_case(g, None, "planted_dir_link")]
    if g == "meta":
        return [Case(g, "meta", "kit", "start_end", "", (math.nan, 1.0), heavy=True),
                Case(g, "meta", "kit", "start_end", "", (1.0, 1e9), heavy=True),
                Case(g, "meta", "kit", "start_end", "", (5.0, 1.0), heavy=True)]
    if g == "output":
        return [Case(g, "output", "kit", op, "", None, "either" if op in OUTPUT_EITHER else "invalid", render_only=True)
                for op in ("under_file", "empty", "long_component", "proc", "summary_is_dir")]
    if g == "options":
        return []
    if g == "bundled":
        return [_prop_case(g, "three_lights", "/World/Lights/L0.qc:light:index", "int_max"),
                _file_case(g, "mirror", "mirror_mask.png", "wrong_size", (65, 48)),
                _file_case(g, "cleargrasp_table", "../_assets/cleargrasp/000000153-opaque-depth-img.exr", "inf_exr",
                           None),
                _file_case(g, "cleargrasp_glass", "bottles_normal.png", "truncated", 0.6)]
    raise KeyError(group)


# ============================================================================================
# Mutators
# ============================================================================================

@dataclass
class Workspace:
    root: str
    shot_dir: str
    shot: str                  # the path given to the commands
    outside: str
    cwd: str
    tmp: str
    out: str                   # render's -o value
    allowed: list[str]         # where render may write (absolute)
    render_args: list[str] = field(default_factory=list)
    watch: list[str] = field(default_factory=list)  # paths outside the root that must not appear
    expect: str = "either"


def png_bytes(width: int, height: int, *, color_type: int = 2, bit_depth: int = 8, idat: bytes | None = None,
              seed: int = 0) -> bytes:
    """A PNG crafted with zlib/struct; ``idat`` overrides the (deterministic) pixel data."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    if idat is None:
        channels = {0: 1, 2: 3, 4: 2, 6: 4}[color_type]
        row = bytes((seed + 37 * i) % 256 for i in range(width * channels * bit_depth // 8))
        idat = zlib.compress(b"".join(b"\x00" + row for _ in range(height)))
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def _write(path: str, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)


def _remove(path: str) -> None:
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    elif os.path.lexists(path):
        os.unlink(path)


def _flip(data: bytes, flips) -> bytes:
    b = bytearray(data)
    if not b:
        return bytes(b)
    for pos, xor in flips:
        b[pos * len(b) // 10000] ^= xor
    return bytes(b)


def _edit_layer(path: str, fn) -> None:
    layer = _layer(path)
    fn(layer)
    if not layer.Export(path):
        raise Inapplicable(f"cannot export {path}")


def materialize(case: Case, root: str) -> Workspace:
    """Lay out the case's folder and apply its mutation."""
    shot_dir = os.path.join(root, SHOT_DIR)
    shutil.copytree(seed_dir(case.seed), shot_dir, symlinks=True)
    if case.seed in SEED_ASSETS:
        shutil.copytree(seed_assets(), os.path.join(root, "_assets"), symlinks=True)
    outside = os.path.join(root, "outside")
    os.makedirs(os.path.join(outside, "dir"))
    _write(os.path.join(outside, "victim.txt"), b"do not touch\n")
    _write(os.path.join(outside, "victim.exr"), b"not an exr, do not touch\n")
    cwd = os.path.join(root, "cwd")
    tmp = os.path.join(root, "tmp")
    os.makedirs(cwd)
    os.makedirs(tmp)
    out = os.path.join(root, "out")
    ws = Workspace(root, shot_dir, os.path.join(shot_dir, SHOT_FILE), outside, cwd, tmp, out, [out],
                   expect=case.expect)
    {"prop": _apply_prop, "file": _apply_file, "layer": _apply_layer, "product": _apply_product,
     "meta": _apply_meta, "output": _apply_output, "options": _apply_options,
     "none": lambda c, w: None}[case.kind](case, ws)
    return ws


# -- properties -------------------------------------------------------------------------------

def _np(value):
    import numpy as np

    try:
        return np.array(value, dtype=np.float64)
    except Exception as exc:  # quaternions and such
        raise Inapplicable(f"no numeric view of {type(value).__name__}") from exc


def _to_value(type_name, arr, template):
    import numpy as np

    cls = type_name.type.pythonClass
    cat = _category(str(type_name))
    if type_name.isArray:
        dtype = np.asarray(template).dtype if template is not None and len(template) else (
            np.int32 if cat == "int" else np.float32)
        if cat == "int":
            arr = np.clip(arr, np.iinfo(dtype).min, np.iinfo(dtype).max)
        try:
            return cls.FromNumpy(np.ascontiguousarray(arr.astype(dtype)))
        except Exception as exc:
            raise Inapplicable(f"cannot build {type_name}") from exc
    if arr.ndim == 0:
        if cat == "int":
            return int(arr)
        if cat == "bool":
            return bool(arr)
        return float(arr)
    try:
        return cls(*[v.item() if cat != "int" else int(v) for v in arr.flatten()])
    except Exception as exc:
        raise Inapplicable(f"cannot build {type_name}") from exc


def _retype(prim_spec, spec, type_name, value):
    from pxr import Sdf

    name, variability = spec.name, spec.variability
    prim_spec.RemoveProperty(spec)
    new = Sdf.AttributeSpec(prim_spec, name, type_name, variability)
    if value is not None:
        new.default = value
    return new


def _other_arity(spec, cur):
    """(type, value) of another arity than the attribute's."""
    from pxr import Sdf

    V = Sdf.ValueTypeNames
    tn = spec.typeName
    cat = _category(str(tn))
    if cat in ("text", "asset"):
        if tn.isArray:
            return V.Token, "qcfz_scalar"
        return V.TokenArray, ["qcfz_a", "qcfz_b"]
    shape = _np(cur).shape if cur is not None else ()
    inner = shape[1:] if tn.isArray else shape
    dims = int(inner[0]) if inner else 1
    if len(inner) == 2:  # a matrix
        dims = 16
    n = shape[0] if tn.isArray and shape else 0
    pick = {1: (V.Float3, V.Float3Array, (0.5, 0.5, 0.5)), 2: (V.Float3, V.Float3Array, (0.5, 0.5, 0.5)),
            3: (V.Float2, V.Float2Array, (0.5, 0.5)), 4: (V.Float3, V.Float3Array, (0.5, 0.5, 0.5)),
            16: (V.Float3, V.Float3Array, (0.5, 0.5, 0.5))}.get(dims, (V.Float2, V.Float2Array, (0.5, 0.5)))
    if tn.isArray:
        return pick[1], [pick[2]] * max(n, 1)
    return pick[0], pick[2]


def _bad_value(spec, cur):
    """A bad value of the attribute's own type (NaN, a huge int, garbage text, a missing file)."""
    import numpy as np
    from pxr import Sdf

    cat = _category(str(spec.typeName))
    if cat == "float":
        return _to_value(spec.typeName, np.full(_np(cur).shape, np.nan), cur)
    if cat == "int":
        return _to_value(spec.typeName, np.full(_np(cur).shape, 2**31 - 1), cur)
    if cat == "bool":
        return not bool(cur)
    if cat == "asset":
        return Sdf.AssetPath("./qcfz_missing.png")
    if cat == "text":
        return ["qcfz garbage \n"] if spec.typeName.isArray else "qcfz garbage \n"
    raise Inapplicable(f"no bad value for {spec.typeName}")


def _apply_prop(case: Case, ws: Workspace) -> None:
    _edit_layer(ws.shot, lambda layer: _prop_edit(layer, case, ws))


def _prop_edit(layer, case: Case, ws: Workspace) -> None:
    import numpy as np
    from pxr import Sdf

    V = Sdf.ValueTypeNames
    path = Sdf.Path(case.target)
    spec = layer.GetPropertyAtPath(path)
    prim_spec = layer.GetPrimAtPath(path.GetPrimPath())
    if spec is None or prim_spec is None:
        raise Inapplicable(f"{case.target} is not authored")
    op = case.op
    if op == "delete":
        prim_spec.RemoveProperty(spec)
        return
    if isinstance(spec, Sdf.RelationshipSpec):
        targets = list(spec.targetPathList.GetAddedOrExplicitItems())
        root_prims = [p.path for p in layer.rootPrims]
        first_asset = next((p for p in seed_properties(case.seed) if seed_prop_info(case.seed, p)[0] == "asset"), None)
        new = {"clear": [], "missing_target": [Sdf.Path("/QcFzNope/Missing")], "self_target": [path.GetPrimPath()],
               "property_target": [Sdf.Path(first_asset)] if first_asset else None,
               "wrong_kind": root_prims[:1] or None,
               "many_targets": targets * 3 + [Sdf.Path(f"/QcFzNope/T{i}") for i in range(200)]}[op]
        if new is None:
            raise Inapplicable(op)
        spec.targetPathList.ClearEditsAndMakeExplicit()
        spec.targetPathList.explicitItems = new
        return
    tn = spec.typeName
    cat = _category(str(tn))
    samples = list(layer.ListTimeSamplesForPath(path))
    at = case.arg if isinstance(case.arg, float) and samples else None
    if at is not None and at not in samples:
        at = samples[-1]
    cur = layer.QueryTimeSample(path, at) if at is not None else spec.default
    if cur is None and samples:
        at = samples[0]
        cur = layer.QueryTimeSample(path, at)

    def put(value):
        if at is not None:
            layer.SetTimeSample(path, at, value)
        else:
            spec.default = value

    if op == "as_string":
        _retype(prim_spec, spec, V.String, "qcusd fuzz: not a value")
    elif op == "as_token":
        _retype(prim_spec, spec, V.Token, "qcfz_not_a_value")
    elif op == "wrong_arity":
        new_type, value = _other_arity(spec, cur)
        _retype(prim_spec, spec, new_type, value)
    elif op == "timesample_bad":
        layer.SetTimeSample(path, 1.0, _bad_value(spec, cur))
    elif op == "as_fraction":
        _retype(prim_spec, spec, V.DoubleArray if tn.isArray else V.Double,
                [0.5] * max(len(cur or ()), 1) if tn.isArray else 0.5)
    elif op == "flip":
        put(not bool(cur))
    elif cat == "text":
        text = {"garbage": case.arg, "empty_text": "", "long_text": "x" * 10000,
                "control_chars": "a\nb\r\x01\x7f\u202eevil"}.get(op)
        if op == "empty_array":
            put([])
        elif op == "truncate_array":
            put(list(cur)[:-1])
        elif op == "long_array":
            put(list(cur) * 1000)
        elif text is None:
            raise Inapplicable(op)
        else:
            put([text] if tn.isArray else text)
    elif cat == "asset":
        put(Sdf.AssetPath(_asset_value(op, cur, ws)))
    elif cat in ("float", "int"):
        if cur is None:
            raise Inapplicable("no value")
        a = _np(cur)
        if op == "empty_array":
            a = a[:0]
        elif op == "truncate_array":
            a = a[:-1]
        elif op == "long_array":
            a = np.concatenate([a] * 1000) if a.size else a
        elif op == "nan":
            a = np.full(a.shape, np.nan)
        elif op == "inf":
            a = np.full(a.shape, np.inf)
        elif op == "-inf":
            a = np.full(a.shape, -np.inf)
        elif op == "negate":
            a = -a
        elif op == "zero":
            a = np.zeros(a.shape)
        elif op == "huge":
            a = np.full(a.shape, 1e30)
        elif op == "int_max":
            a = np.full(a.shape, 2**31 - 1.0)
        elif op == "int_min":
            a = np.full(a.shape, -(2.0**31))
        elif op == "minus_one":
            a = np.full(a.shape, -1.0)
        elif op == "tiny":
            a = np.full(a.shape, 1e-45)
        elif op == "first_nan":
            if a.size == 0:
                raise Inapplicable("empty")
            a = a.copy()
            a.flat[0] = np.nan
        else:
            raise Inapplicable(op)
        put(_to_value(tn, a, cur))
    else:
        raise Inapplicable(f"{op} on {tn}")


def _asset_value(op: str, cur, ws: Workspace) -> str:
    original = os.path.join(ws.shot_dir, cur.path) if cur is not None and cur.path else None
    if op == "missing_asset":
        return "./qcfz_missing_file.png"
    if op == "empty_asset":
        return ""
    if op in ("outside_copy", "escape_copy"):
        if not original or not os.path.isfile(original):
            raise Inapplicable("no file to copy")
        name = os.path.basename(original)
        shutil.copyfile(original, os.path.join(ws.outside, name))
        return os.path.join(ws.outside, name) if op == "outside_copy" else f"../outside/{name}"
    if op == "asset_dir":
        return "../outside/dir"
    if op == "proc_file":
        return "/proc/self/status"
    if op == "url":
        return "http://127.0.0.1:9/qcfz.png"
    raise Inapplicable(op)


# -- referenced files --------------------------------------------------------------------------

def _apply_file(case: Case, ws: Workspace) -> None:
    path = os.path.join(ws.shot_dir, case.target)
    data = open(path, "rb").read()
    op, arg = case.op, case.arg
    w = h = None
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        w, h = struct.unpack(">II", data[16:24])
    if op == "missing":
        os.unlink(path)
    elif op == "empty":
        _write(path, b"")
    elif op == "truncated":
        keep = int(len(data) * arg)
        _write(path, data[:keep])
        # an image cut by more than its last chunk (PNG: IEND and a CRC) is corrupt
        image = case.target.lower().endswith((".png", ".jpg", ".jpeg", ".exr"))
        ws.expect = "invalid" if image and len(data) - keep > 16 else "either"
    elif op == "corrupt":
        _write(path, _flip(data, arg))
    elif op == "wrong_size":
        _write(path, png_bytes(*arg))
    elif op == "directory":
        os.unlink(path)
        os.makedirs(path)
    elif op == "fifo":
        os.unlink(path)
        os.mkfifo(path)
    elif op == "symlink_outside":
        target = os.path.join(ws.outside, os.path.basename(path))
        shutil.copyfile(path, target)
        os.unlink(path)
        os.symlink(target, path)
    elif op == "symlink_dir":
        os.unlink(path)
        os.symlink(os.path.join(ws.outside, "dir"), path)
    elif op == "symlink_dangling":
        os.unlink(path)
        os.symlink(os.path.join(ws.outside, "no_such_file.png"), path)
    elif op == "symlink_loop":
        os.unlink(path)
        os.symlink(os.path.basename(path), path)
    elif op == "huge_header":
        _write(path, png_bytes(*arg, idat=zlib.compress(b"\x00" * 64)))
    elif op == "text_content":
        _write(path, b"this is not an image\n" * 10)
    elif op == "zero_size_png":
        _write(path, png_bytes(0, 0, idat=zlib.compress(b"")))
    elif op == "gray_png":
        if w is None:
            raise Inapplicable("not a PNG")
        _write(path, png_bytes(w, h, color_type=0))
    elif op == "rgba16_png":
        if w is None:
            raise Inapplicable("not a PNG")
        _write(path, png_bytes(w, h, color_type=6, bit_depth=16))
    elif op == "trailing_garbage":
        _write(path, data + b"\x00garbage" * 100)
    elif op in EXR_OPS:
        _write_exr(path, op)
    else:
        raise Inapplicable(op)


def _write_exr(path: str, op: str) -> None:
    """Rewrite an EXR of the same size: all +inf/-inf, all NaN, or a single channel."""
    import numpy as np
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise Inapplicable("not a readable EXR")
    spec = inp.spec()
    inp.close()
    w, h, n = spec.width, spec.height, spec.nchannels
    if op == "inf_exr":
        pixels = np.full((h, w, n), np.inf, np.float32)
        pixels[::2] = -np.inf
    elif op == "nan_exr":
        pixels = np.full((h, w, n), np.nan, np.float32)
    else:
        pixels, n = np.ones((h, w, 1), np.float32), 1
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, oiio.ImageSpec(w, h, n, oiio.FLOAT)):
        raise Inapplicable("cannot write an EXR")
    out.write_image(pixels)
    out.close()


# -- the layer itself --------------------------------------------------------------------------

def _apply_layer(case: Case, ws: Workspace) -> None:
    from pxr import Sdf

    path = ws.shot
    op, arg = case.op, case.arg
    data = open(path, "rb").read()
    if op == "garbage":
        _write(path, arg)
    elif op == "truncated":
        _write(path, data[:int(len(data) * arg)])
    elif op == "flip":
        _write(path, _flip(data, arg))
    elif op == "bad_utf8":
        pos, seq = arg
        i = pos * len(data) // 10000
        _write(path, data[:i] + seq + data[i:])
    elif op == "empty":
        _write(path, b"")
    elif op in ("crate_garbage", "crate_flip"):
        crate = os.path.join(ws.shot_dir, "shot.usdc")
        if op == "crate_garbage":
            _write(crate, b"PXR-USDC" + arg)
        else:
            layer = _layer(path)
            layer.Export(crate)
            _write(crate, _flip(open(crate, "rb").read(), arg))
        os.unlink(path)
        ws.shot = crate
    elif op in ("cyclic_sublayers", "self_sublayer", "sublayer_missing", "sublayer_garbage", "sublayer_fifo",
                "sublayer_dir"):
        sub = {"cyclic_sublayers": "./b.usda", "self_sublayer": f"./{SHOT_FILE}", "sublayer_missing": "./qcfz_nope.usda",
               "sublayer_garbage": "./b.usda", "sublayer_fifo": "./fifo.usda", "sublayer_dir": "../outside/dir"}[op]
        _edit_layer(path, lambda layer: layer.subLayerPaths.append(sub))
        b = os.path.join(ws.shot_dir, "b.usda")
        if op == "cyclic_sublayers":
            _write(b, f'#usda 1.0\n(\n    subLayers = [@./{SHOT_FILE}@]\n)\n'.encode())
        elif op == "sublayer_garbage":
            _write(b, arg)
        elif op == "sublayer_fifo":
            os.mkfifo(os.path.join(ws.shot_dir, "fifo.usda"))
    elif op in ("cyclic_reference", "internal_reference_cycle", "self_reference"):
        def edit(layer):
            roots = list(layer.rootPrims)
            top = layer.GetPrimAtPath(layer.defaultPrim) if layer.defaultPrim else roots[0]
            kids = list(top.nameChildren) or [top]
            if op == "cyclic_reference":
                top.referenceList.Prepend(Sdf.Reference("./b.usda", Sdf.Path("/X")))
            elif op == "self_reference":
                kids[0].referenceList.Prepend(Sdf.Reference("", kids[0].path))
            else:
                a, b_ = kids[0], kids[-1] if len(kids) > 1 else top
                a.referenceList.Prepend(Sdf.Reference("", b_.path))
                b_.referenceList.Prepend(Sdf.Reference("", a.path))
            return top.path

        layer = _layer(path)
        top_path = edit(layer)
        layer.Export(path)
        if op == "cyclic_reference":
            _write(os.path.join(ws.shot_dir, "b.usda"),
                   f'#usda 1.0\n\ndef Xform "X" (\n    references = @./{SHOT_FILE}@<{top_path}>\n)\n{{\n}}\n'.encode())
    elif op == "shot_is_directory":
        os.unlink(path)
        os.makedirs(path)
    elif op == "shot_dangling_symlink":
        os.unlink(path)
        os.symlink(os.path.join(ws.outside, "no_such_shot.usda"), path)
    elif op == "shot_missing":
        os.unlink(path)
    else:
        raise Inapplicable(op)


# -- the RenderProduct -------------------------------------------------------------------------

def _expand_name(name: str) -> str:
    return name.replace("####", "0001").replace("<F4>", "0001").replace("<F>", "1")


def _apply_product(case: Case, ws: Workspace) -> None:
    from pxr import Sdf

    name = case.arg.replace("{outside}", ws.outside).replace("{root}", ws.root)

    def edit(layer):
        spec = layer.GetAttributeAtPath(Sdf.Path("/Render/Products/Comp.productName"))
        spec.default = name

    _edit_layer(ws.shot, edit)
    # every place the name could reach, outside the case folder, is watched
    expanded = _expand_name(name)
    for variant in {expanded, os.path.expanduser(expanded), os.path.expandvars(expanded)}:
        stem = os.path.normpath(os.path.join(ws.out, variant))
        if stem.lower().endswith(".exr"):
            stem = stem[:-4]
        for p in (stem, stem + ".exr", stem + ".png", stem + ".json", os.path.normpath(os.path.join(ws.out, variant))):
            if not _inside(p, ws.root):
                ws.watch.append(p)
    if case.op != "name":
        os.makedirs(ws.out)
        frame = os.path.join(ws.out, _expand_name(name))
        if case.op == "planted_dir_link":
            os.symlink(os.path.join(ws.outside, "dir"), os.path.join(ws.out, "link"))
        elif case.op == "planted_file_link":
            os.symlink(os.path.join(ws.outside, "victim.exr"), frame)
        elif case.op == "planted_dangling_link":
            os.symlink(os.path.join(ws.outside, "no_such.png"), frame[:-4] + ".png")


# -- stage metadata ----------------------------------------------------------------------------

def _apply_meta(case: Case, ws: Workspace) -> None:
    def edit(layer):
        op, arg = case.op, case.arg
        if op == "start_end":
            layer.startTimeCode, layer.endTimeCode = arg
        elif op == "time_codes_per_second":
            layer.timeCodesPerSecond = arg
        elif op == "frames_per_second":
            layer.framesPerSecond = arg
        elif op == "meters_per_unit":
            layer.pseudoRoot.SetInfo("metersPerUnit", arg)
        elif op == "up_axis":
            layer.pseudoRoot.SetInfo("upAxis", arg)
        elif op == "default_prim":
            layer.defaultPrim = arg

    _edit_layer(ws.shot, edit)


# -- render's output folder and options --------------------------------------------------------

def _apply_output(case: Case, ws: Workspace) -> None:
    op = case.op
    victim = os.path.join(ws.outside, "victim.txt")
    if op == "under_file":
        ws.out = os.path.join(victim, "out")
    elif op == "is_file":
        ws.out = victim
    elif op == "empty":
        ws.out = ""
        ws.allowed = [ws.cwd]  # qcusd's default ./out/<shot>, or the working folder itself
    elif op == "long_component":
        ws.out = os.path.join(ws.root, "o" * 5000)
    elif op == "long_path":
        ws.out = os.path.join(ws.root, *(["p" * 200] * 25))
    elif op == "proc":
        ws.out = f"/proc/{MARKER}"
        ws.watch.append(ws.out)
    elif op == "dev_null_child":
        ws.out = "/dev/null/x"
    elif op in ("summary_is_dir", "frame_exr_is_dir", "frame_png_is_dir", "sidecar_is_dir"):
        name = {"summary_is_dir": f"{SHOT_DIR}.summary.json", "frame_exr_is_dir": f"{SHOT_DIR}.0001.exr",
                "frame_png_is_dir": f"{SHOT_DIR}.0001.png", "sidecar_is_dir": f"{SHOT_DIR}.0001.json"}[op]
        os.makedirs(os.path.join(ws.out, name))
    elif op == "dangling_symlink":
        os.symlink(os.path.join(ws.root, "not_yet"), ws.out)
        ws.allowed = [ws.out, os.path.join(ws.root, "not_yet")]
    elif op == "newline":
        ws.out = os.path.join(ws.root, "out\nput")
        ws.allowed = [ws.out]
    elif op == "relative_up":
        ws.out = os.path.join("..", "outside", "o")  # relative to cwd: <root>/outside/o, the user's choice
        ws.allowed = [os.path.join(ws.outside, "o")]
    elif op == "symlink_loop":
        os.symlink("out", ws.out)
    else:
        raise Inapplicable(op)


def _apply_options(case: Case, ws: Workspace) -> None:
    ws.render_args = list(case.arg)


# ============================================================================================
# Running the commands
# ============================================================================================

@dataclass
class Run:
    command: str
    argv: list[str]
    mode: str
    rc: int | None = None
    stdout: str = ""
    stderr: str = ""
    seconds: float = 0.0
    timed_out: bool = False
    escaped: str | None = None  # in-process: an exception that escaped qcusd.cli.main

    def error_line(self) -> str | None:
        return next((l for l in self.stderr.splitlines() if l.startswith("qcusd: error:")), None)

    def traceback_line(self) -> str | None:
        """The exception line of the last traceback in stdout/stderr (or the escaped exception)."""
        last = None
        for text in (self.stdout, self.stderr, self.escaped or ""):
            lines = text.splitlines()
            for i, line in enumerate(lines):
                if TRACEBACK not in line:
                    continue
                last = "(traceback)"
                for j in range(i + 1, len(lines)):
                    m = lines[j]
                    if m and not m[0].isspace():
                        last = m.strip()
                        if last.endswith(":"):  # pxr.Tf.ErrorException: its text is on the next lines
                            more = next((n.strip() for n in lines[j + 1:j + 4] if n.strip()), "")
                            last = f"{last} {more}"
                        break
        return last

    def frames_failed(self) -> bool:
        """render's exit 1: some frames failed (each listed), not an uncaught exception."""
        return self.command == "render" and self.rc == 1 and bool(
            re.search(r"^qcusd: \d+ frames? failed", self.stderr, re.M))

    def last_line(self) -> str:
        lines = [l for l in self.stderr.splitlines() if l.strip()]
        return lines[-1] if lines else ""


def _limits():  # in the child, before exec
    import resource

    os.setsid()
    for what, value in ((resource.RLIMIT_AS, MEMORY_LIMIT), (resource.RLIMIT_FSIZE, FILE_SIZE_LIMIT),
                        (resource.RLIMIT_CORE, 0)):
        try:
            resource.setrlimit(what, (value, value))
        except (ValueError, OSError):
            pass


def run_subprocess(command: str, argv: list[str], ws: Workspace, timeout: float) -> Run:
    env = dict(os.environ)
    env.update(TMPDIR=ws.tmp, PYTHONFAULTHANDLER="1", PYTHONDONTWRITEBYTECODE="1", PYTHONUNBUFFERED="1")
    run = Run(command, argv, "subprocess")
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "qcusd", *argv], cwd=ws.cwd, env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_limits)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        run.timed_out = True
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    finally:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # workers left behind
    run.seconds = time.monotonic() - t0
    run.rc = proc.returncode
    run.stdout = out.decode("utf-8", "replace")
    run.stderr = err.decode("utf-8", "replace")
    return run


class _InProcessTimeout(BaseException):
    pass


@contextlib.contextmanager
def _native_stderr(sink: list):
    """Capture file descriptor 2 (USD's and Mitsuba's C++ messages) into ``sink``."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as f:
        os.dup2(f.fileno(), 2)
        try:
            yield
        finally:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            f.seek(0)
            sink.append(f.read().decode("utf-8", "replace"))


def run_inprocess(command: str, argv: list[str], ws: Workspace, timeout: float) -> Run:
    """``qcusd.cli.main(argv)`` in this process, stdout/stderr captured (Python's and the native
    file descriptor's), in the case's cwd and TMPDIR."""
    from qcusd.cli import main

    run = Run(command, argv, "inprocess")
    out, err = io.StringIO(), io.StringIO()
    native: list[str] = []
    old_cwd, old_tmp, old_env = os.getcwd(), tempfile.tempdir, os.environ.get("TMPDIR")

    def alarm(signum, frame):
        raise _InProcessTimeout

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.monotonic()
    try:
        os.chdir(ws.cwd)
        tempfile.tempdir, os.environ["TMPDIR"] = ws.tmp, ws.tmp
        with _native_stderr(native), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            run.rc = main(list(argv))
    except _InProcessTimeout:
        run.timed_out = True
    except BaseException:  # noqa: BLE001 - anything escaping main breaks the contract
        run.escaped = traceback.format_exc()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(old_cwd)
        tempfile.tempdir = old_tmp
        if old_env is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old_env
    run.seconds = time.monotonic() - t0
    if run.seconds > timeout:
        run.timed_out = True
    run.stdout, run.stderr = out.getvalue(), err.getvalue() + "".join(native)
    return run


# ============================================================================================
# Watching the file system
# ============================================================================================

def _inside(path: str, folder: str) -> bool:
    path, folder = os.path.abspath(path), os.path.abspath(folder)
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def snapshot(root: str) -> dict[str, tuple]:
    """Every entry under ``root`` (no symlink followed): kind, size, mtime, inode, link target."""
    entries: dict[str, tuple] = {}

    def walk(folder):
        try:
            it = list(os.scandir(folder))
        except OSError:
            return
        for e in it:
            try:
                s = e.stat(follow_symlinks=False)
            except OSError:
                continue
            if stat.S_ISLNK(s.st_mode):
                entries[e.path] = ("link", os.readlink(e.path))
            elif stat.S_ISDIR(s.st_mode):
                entries[e.path] = ("dir", s.st_ino)
                walk(e.path)
            else:
                entries[e.path] = ("file", stat.S_IFMT(s.st_mode), s.st_size, s.st_mtime_ns, s.st_ino)
    walk(root)
    return entries


def _watched_dirs(ws: Workspace) -> list[str]:
    dirs = []
    p = os.path.dirname(os.path.abspath(ws.root))
    while True:
        dirs.append(p)
        if p == os.path.dirname(p):
            break
        p = os.path.dirname(p)
    dirs += [tempfile.gettempdir(), "/tmp", os.path.expanduser("~"), REPO, os.getcwd()]
    return list(dict.fromkeys(d for d in dirs if os.path.isdir(d)))


@dataclass
class Watch:
    tree: dict
    marked: dict          # watched folder -> its entries containing MARKER
    existing: set         # ws.watch paths that existed before


def watch_before(ws: Workspace) -> Watch:
    marked = {}
    for d in _watched_dirs(ws):
        with contextlib.suppress(OSError):
            marked[d] = {n for n in os.listdir(d) if MARKER in n}
    return Watch(snapshot(ws.root), marked, {p for p in ws.watch if os.path.lexists(p)})


def diff(before: dict, after: dict) -> list[tuple[str, str]]:
    """(what, path): new, changed and removed entries."""
    out = []
    for p, e in after.items():
        if p not in before:
            out.append(("new", p))
        elif before[p] != e:
            out.append(("changed", p))
    out += [("removed", p) for p in before if p not in after]
    return sorted(out, key=lambda t: t[1])


def escapes(ws: Workspace, w: Watch) -> list[str]:
    """New entries outside the case folder: named like the product in watched folders, or at a
    path an escaping productName reaches."""
    found = []
    for d, names in w.marked.items():
        with contextlib.suppress(OSError):
            found += [os.path.join(d, n) for n in os.listdir(d) if MARKER in n and n not in names]
    found += [p for p in ws.watch if p not in w.existing and os.path.lexists(p)]
    for p in ws.watch:  # a temporary beside a frame: ".<stem>.XXXX.tmp.exr"
        folder, base = os.path.split(p)
        if base and os.path.isdir(folder) and not _inside(folder, ws.root):
            with contextlib.suppress(OSError):
                found += [os.path.join(folder, n) for n in os.listdir(folder)
                          if n.startswith(f".{base}.") and ".tmp" in n]
    return sorted(set(found))


def clean_escapes(paths: list[str]) -> None:
    """Remove what a case wrote outside its folder (only what it created)."""
    for p in paths:
        with contextlib.suppress(OSError):
            if os.path.isdir(p) and not os.path.islink(p):
                if MARKER in p or _inside(p, tempfile.gettempdir()):
                    shutil.rmtree(p, ignore_errors=True)
            else:
                os.unlink(p)


# ============================================================================================
# The contract
# ============================================================================================

#: most severe first; everything but garbage-accepted is a failure
FAILURE_KINDS = ("crash", "timeout", "traceback", "wrote-outside", "wrote-on-error", "frames-failed", "bad-exit",
                 "no-error-line", "mismatch", "invalid-accepted", "valid-rejected", "ok-but-empty")
NOTE_KINDS = ("garbage-accepted",)
CLASSES = FAILURE_KINDS + NOTE_KINDS + ("ok-render", "ok-check", "clean-error", "skipped")


@dataclass
class Finding:
    kind: str
    command: str
    detail: str


@dataclass
class Outcome:
    case: Case
    findings: list[Finding]
    runs: list[Run]
    klass: str
    mode: str
    expect: str = "either"
    note: str = ""

    @property
    def failed(self) -> bool:
        return any(f.kind in FAILURE_KINDS for f in self.findings)

    def to_json(self) -> dict:
        return {"case": dataclasses.asdict(self.case) | {"arg": repr(self.case.arg)}, "describe": self.case.describe(),
                "class": self.klass, "mode": self.mode, "expect": self.expect,
                "findings": [dataclasses.asdict(f) for f in self.findings],
                "runs": [{"command": r.command, "rc": r.rc, "seconds": round(r.seconds, 2), "timed_out": r.timed_out,
                          "error": r.error_line(), "traceback": r.traceback_line(), "last": r.last_line()[:300]}
                         for r in self.runs]}


def _long_range_by_design(check, render) -> bool:
    """Issue 11: a stage range too long for one batch is a ``check`` note (its frames are valid
    and ``render --frames`` renders them), but ``render`` of the whole range is refused."""
    return ("more than one render batch takes" in (check.stdout or "")
            and "in one batch" in (render.error_line() or ""))


def _short(paths, root) -> str:
    shown = [p.replace(root, "<case>") for p in paths[:4]]
    return ", ".join(shown) + (f" (+{len(paths) - 4})" if len(paths) > 4 else "")


def judge(case: Case, ws: Workspace, runs: list[Run], fs: dict) -> list[Finding]:
    """The contract's findings for one case; ``fs[command] = (tree diff, escapes)``."""
    found: list[Finding] = []
    by = {r.command: r for r in runs}
    for r in runs:
        timeout = CHECK_TIMEOUT if r.command == "check" else RENDER_TIMEOUT
        tb = r.traceback_line()
        if r.timed_out:
            found.append(Finding("timeout", r.command, f"no exit after {timeout:g} s ({r.last_line()[:120]})"))
        elif r.rc is not None and r.rc < 0:
            found.append(Finding("crash", r.command, f"killed by {signal.Signals(-r.rc).name}"
                                 + (f" ({tb})" if tb else f" ({r.last_line()[:120]})")))
        if tb and not r.timed_out and not (r.rc is not None and r.rc < 0):
            exit_ = "escaped qcusd.cli.main" if r.escaped else f"exit {r.rc}" + (
                ", frames failed" if r.frames_failed() else "")
            found.append(Finding("traceback", r.command, f"{tb} ({exit_})"))
        if r.timed_out or r.rc is None or r.rc < 0 or tb:
            pass  # one finding for the exit status: the traceback explains it
        elif r.frames_failed():
            found.append(Finding("frames-failed", "render", next(
                (l for l in r.stderr.splitlines() if re.match(r"qcusd: frame .* failed: ", l)), r.last_line())[:300]))
        elif r.rc not in (0, 2):
            found.append(Finding("bad-exit", r.command, f"exit {r.rc}: {r.last_line()[:200]}"))
        if r.rc == 2 and not r.error_line() and not tb:
            found.append(Finding("no-error-line", r.command, f"exit 2, stderr ends {r.last_line()[:200]!r}"))
        changes, escaped = fs.get(r.command, ([], []))
        if escaped:
            found.append(Finding("wrote-outside", r.command, f"{r.command} wrote {_short(escaped, ws.root)}"))
        if r.command == "check":
            if changes:
                found.append(Finding("wrote-outside", "check", f"check changed {_short([p for _, p in changes], ws.root)}"))
            continue
        inside = [(w, p) for w, p in changes if any(_inside(p, a) for a in ws.allowed)]
        outside = [(w, p) for w, p in changes if (w, p) not in inside]
        # a symlink's target that render wrote through counts as outside (it is not under allowed)
        if outside:
            found.append(Finding("wrote-outside", "render",
                                 "render " + ", ".join(sorted({w for w, _ in outside})) + " "
                                 + _short([p for _, p in outside], ws.root)))
        if r.rc != 0 or r.timed_out:
            # the output folder itself may be created empty; nothing else may appear in it
            written = [p for w, p in inside if not (w == "new" and p in ws.allowed and os.path.isdir(p)
                                                    and not os.listdir(p))]
            if written and r.rc == 2 and not r.timed_out:
                found.append(Finding("wrote-on-error", "render", f"exit 2 but wrote {_short(written, ws.root)}"))
        elif r.rc == 0:
            exrs = [p for w, p in inside if p.endswith(".exr") and os.path.isfile(p)]
            if not exrs:
                found.append(Finding("ok-but-empty", "render", "exit 0 but no EXR in the output folder"))
    check, render = by.get("check"), by.get("render")
    decided = [r for r in (check, render) if r is not None and r.rc in (0, 2) and not r.timed_out]
    if check in decided and render in decided and not case.render_only:
        if check.rc == 2 and render.rc == 0:
            found.append(Finding("mismatch", "render", f"check rejects ({check.error_line() or '?'}) but render exit 0"))
        elif check.rc == 0 and render.rc == 2 and not _long_range_by_design(check, render):
            found.append(Finding("mismatch", "check", f"check ok but render rejects: {render.error_line() or '?'}"))
    first = check if check in decided else render if render in decided and not case.render_only else None
    if case.render_only and check in decided and check.rc == 2:
        found.append(Finding("valid-rejected", "check", f"intact shot rejected: {check.error_line()}"))
    if first is not None:
        if ws.expect == "invalid" and first.rc == 0:
            found.append(Finding("invalid-accepted", first.command, f"{case.kind}:{case.op} accepted (exit 0)"))
        elif ws.expect == "valid" and first.rc == 2:
            found.append(Finding("valid-rejected", first.command, first.error_line() or "exit 2"))
        elif ws.expect == "either" and first.rc == 0 and is_garbage(case):
            found.append(Finding("garbage-accepted", first.command, f"{case.kind}:{case.op} accepted"))
    if case.render_only and render in decided and ws.expect == "invalid" and render.rc == 0:
        found.append(Finding("invalid-accepted", "render", f"{case.kind}:{case.op} accepted (exit 0)"))
    if case.render_only and render in decided and ws.expect == "valid" and render.rc == 2:
        found.append(Finding("valid-rejected", "render", render.error_line() or "exit 2"))
    return found


def classify(findings: list[Finding], runs: list[Run]) -> str:
    kinds = {f.kind for f in findings}
    for k in FAILURE_KINDS + NOTE_KINDS:
        if k in kinds:
            return k
    by = {r.command: r for r in runs}
    if "render" in by and by["render"].rc == 0:
        return "ok-render"
    if all(r.rc == 0 for r in runs):
        return "ok-check"
    return "clean-error"


def _use_subprocess(case: Case, mode: str) -> bool:
    if mode == "subprocess" or case.heavy:
        return True
    if mode == "inprocess":
        return False
    return zlib.crc32(repr(case).encode()) % 10 == 0  # mixed: a sample of the cases as subprocesses


def run_case(case: Case, base: str, *, mode: str = "subprocess", keep: bool = False) -> Outcome:
    """Materialize the case under ``base``, run its commands, judge them, clean up."""
    os.makedirs(base, exist_ok=True)
    root = tempfile.mkdtemp(prefix="c", dir=base)
    sub = _use_subprocess(case, mode)
    runner = run_subprocess if sub else run_inprocess
    runs: list[Run] = []
    fs: dict = {}
    try:
        try:
            ws = materialize(case, root)
        except Inapplicable as exc:
            return Outcome(case, [], [], "skipped", "-", note=str(exc))
        for command in case.commands:
            if command == "check":
                argv, timeout = ["check", ws.shot], CHECK_TIMEOUT
            else:
                argv, timeout = ["render", ws.shot, "-o", ws.out, *RENDER_ARGS, *ws.render_args], RENDER_TIMEOUT
            w = watch_before(ws)
            run = runner(command, argv, ws, timeout)
            after = snapshot(ws.root)
            esc = escapes(ws, w)
            clean_escapes(esc)
            fs[command] = (diff(w.tree, after), esc)
            runs.append(run)
        findings = judge(case, ws, runs, fs)
        return Outcome(case, findings, runs, classify(findings, runs), "subprocess" if sub else "inprocess", ws.expect)
    finally:
        if not keep:
            shutil.rmtree(root, ignore_errors=True)
            if os.path.exists(root):  # a 5000-char name or a read-only folder: try harder
                subprocess.run(["rm", "-rf", "--", root], check=False)


# ============================================================================================
# Exploring a group with Hypothesis, and reporting
# ============================================================================================

@contextlib.contextmanager
def _hermetic_hypothesis():
    """Hypothesis (≥ 6.131) mixes constants found in the *local* modules loaded so far (any of
    qcusd/, tests/) into its draws, so the cases would change with whichever modules a session
    imported or another developer edited. Draw without them: the cases then depend on these
    strategies and the Hypothesis version only."""
    try:
        from hypothesis.internal.conjecture import providers
        saved = providers._get_local_constants
        empty = providers.Constants()
        cache = providers.CONSTANTS_CACHE.cache
    except (ImportError, AttributeError, TypeError):  # an older or newer Hypothesis: nothing to do
        yield
        return
    cache.clear()
    providers._get_local_constants = lambda: empty
    try:
        yield
    finally:
        providers._get_local_constants = saved
        cache.clear()


_BODIES: list = []


def _fuzz_case(case: Case) -> None:
    """The one function Hypothesis drives (with ``derandomize`` its source seeds the draws, so
    ``draw`` and ``explore`` see the same cases): hands each case to the current body."""
    _BODIES[-1](case)


def _drive(group: str, body, *, profile: str, max_examples: int | None) -> None:
    """Call ``body(case)`` for the group's canonical cases, then for Hypothesis-drawn ones."""
    n = max_examples if max_examples is not None else group_budget(group, profile)
    test = given(case=STRATEGIES[group](group))(_fuzz_case)
    for c in reversed(canonical_cases(group)):
        test = example(case=c)(test)
    parent = settings.get_profile(f"qcusd-fuzz-{profile}")
    chosen = settings(parent, max_examples=n) if n > 0 else settings(parent, phases=(Phase.explicit,))
    _BODIES.append(body)
    try:
        with _hermetic_hypothesis():
            chosen(test)()
    finally:
        _BODIES.pop()


def draw(group: str, *, profile: str | None = None, max_examples: int | None = None) -> list[Case]:
    """The cases ``explore`` would run, without running them."""
    cases: list[Case] = []
    seen: set = set()

    def body(case):
        if repr(case) not in seen:
            seen.add(repr(case))
            cases.append(case)

    _drive(group, body, profile=profile or profile_name(), max_examples=max_examples)
    return cases


def explore(group: str, base: str, *, profile: str | None = None, mode: str | None = None, keep: bool = False,
            progress=None, max_examples: int | None = None) -> list[Outcome]:
    """Run the group's canonical cases and ``group_budget`` Hypothesis-drawn ones; never raises
    for a finding (every outcome is returned, so one run shows every failure class)."""
    profile = profile or profile_name()
    mode = mode or profile_mode(profile)
    outcomes: list[Outcome] = []
    seen: set = set()

    def body(case):
        key = repr(case)
        if key in seen:  # Hypothesis may draw a case twice from a small space
            return
        seen.add(key)
        o = run_case(case, base, mode=mode, keep=keep)
        outcomes.append(o)
        if progress:
            progress(o)

    _drive(group, body, profile=profile, max_examples=max_examples)
    return outcomes


def _signature(f: Finding) -> str:
    """A finding's detail with case paths, quoted values and numbers folded, for de-duplication."""
    s = re.sub(r"/[^\s:'\"]*/c[a-z0-9_]{8}/", "<case>/", f.detail)
    s = re.sub(r"<case>[^\s:'\"]*", "<path>", s)
    s = re.sub(r"'[^']*'|\"[^\"]*\"", "'…'", s)
    s = re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "N", s)
    return f"{f.kind} [{f.command}] {s[:160]}"


def summary_table(outcomes: list[Outcome]) -> str:
    groups = sorted({o.case.group for o in outcomes}, key=lambda g: GROUPS.index(g) if g in GROUPS else 99)
    counts = {(o.case.group, o.klass): 0 for o in outcomes}
    for o in outcomes:
        counts[(o.case.group, o.klass)] += 1
    classes = [c for c in CLASSES if any(o.klass == c for o in outcomes)]
    head = f"{'class':<18}" + "".join(f"{g:>9}" for g in groups) + f"{'total':>8}"
    lines = [head, "-" * len(head)]
    for c in classes:
        row = [counts.get((g, c), 0) for g in groups]
        lines.append(f"{c:<18}" + "".join(f"{n:>9}" for n in row) + f"{sum(row):>8}")
    lines.append("-" * len(head))
    lines.append(f"{'cases':<18}" + "".join(f"{sum(1 for o in outcomes if o.case.group == g):>9}" for g in groups)
                 + f"{len(outcomes):>8}")
    modes = {m: sum(1 for o in outcomes if o.mode == m) for m in ("subprocess", "inprocess")}
    lines.append(f"(subprocess {modes['subprocess']}, in-process {modes['inprocess']}; a case's class is its "
                 f"most severe finding)")
    return "\n".join(lines)


def failure_groups(outcomes: list[Outcome], *, notes: bool = False) -> list[tuple[str, list[tuple[Outcome, Finding]]]]:
    groups: dict[str, list] = {}
    for o in outcomes:
        for f in o.findings:
            if f.kind in FAILURE_KINDS or (notes and f.kind in NOTE_KINDS):
                groups.setdefault(_signature(f), []).append((o, f))
    order = {k: i for i, k in enumerate(FAILURE_KINDS + NOTE_KINDS)}
    return sorted(groups.items(), key=lambda kv: (order[kv[1][0][1].kind], -len(kv[1]), kv[0]))


def format_failures(outcomes: list[Outcome], *, limit: int = 40, notes: bool = False) -> str:
    groups = failure_groups(outcomes, notes=notes)
    failed = sum(1 for o in outcomes if o.failed)
    lines = [f"{failed} of {len(outcomes)} fuzz cases break the bad-input contract; {len(groups)} distinct findings:"]
    for sig, items in groups[:limit]:
        o, f = items[0]
        lines.append(f"- {f.kind} [{f.command}] x{len(items)}: {f.detail[:220]}")
        rcs = ", ".join(f"{r.command}={'escaped' if r.escaped else 'timeout' if r.timed_out else r.rc}" for r in o.runs)
        lines.append(f"    e.g. {o.case.describe()}  ({rcs})")
    if len(groups) > limit:
        lines.append(f"… and {len(groups) - limit} more")
    return "\n".join(lines)
