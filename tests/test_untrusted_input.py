"""Shots from others: hostile or broken input honours README's bad-input contract.

Every case here is a regression test of one item of the "untrusted input" issue, written as
the specification of the expected behaviour:

* ``check`` exits 2 and prints a ``qcusd: error:`` line naming the prim/attribute;
* ``render -o OUT`` exits 2 with exactly one ``qcusd: error:`` line on stderr and no traceback,
  and writes nothing: no new file or folder anywhere under ``tmp_path`` (OUT included), and
  nothing at the path an escaping product name resolves to;
* odd but valid input renders (exit 0) and ``check`` exits 0 with a ``note:`` saying what it
  assumed.

Most cases run in-process (``qcusd.cli.main``). The few whose failure mode is a hang or an
unbounded allocation (a billion frames, a gigapixel PNG header, 2^2147483647 shadow colours, a
frame step of 1e-7) run as a subprocess with a timeout and an address-space limit, so a
regression fails its test instead of stalling or OOM-killing the suite; the worst path escapes
run as a subprocess too (the console tool's contract).
"""

from __future__ import annotations

import glob
import math
import os
import stat
import struct
import subprocess
import sys
import uuid
import zlib

import numpy as np
import pytest
from shotkit import H, W, edit, make_shot

from qcusd import schema as qc
from qcusd.cli import main
from qcusd.imageio import write_exr, write_png

from pxr import Gf, Sdf, Usd, UsdGeom, UsdRender, Vt

NAN = float("nan")
INF = float("inf")
SUBPROCESS_TIMEOUT = 60  # seconds: far above a 64x48 check or one-frame render
ADDRESS_SPACE = 8 << 30  # a child that tries to decode a gigapixel image gets MemoryError, not the OOM killer


# --------------------------------------------------------------------------------------------
# harness
# --------------------------------------------------------------------------------------------

@pytest.fixture(autouse=True)
def _image_limit_env(monkeypatch):
    """``--max-image-pixels`` may set $QCUSD_MAX_IMAGE_PIXELS for worker processes: never let an
    in-process run leak a changed limit into the next test."""
    monkeypatch.setenv("QCUSD_MAX_IMAGE_PIXELS", "1")
    monkeypatch.delenv("QCUSD_MAX_IMAGE_PIXELS")


@pytest.fixture
def shot(tmp_path):
    """A clean 64x48 shot in ``tmp_path/shot`` (its outputs are named ``shot.<frame>``)."""
    return make_shot(str(tmp_path / "shot"))


@pytest.fixture
def outside():
    """Watch paths outside ``tmp_path`` that a broken render might write (an escaping product
    name): ``watch(path)`` records them; any that appear are removed after the test."""
    watched: list[str] = []
    existed: set[str] = set()

    def watch(*paths):
        for p in paths:
            watched.append(p)
            existed.update(q for q in _matches(p))
        return list(paths)

    yield watch
    for p in watched:
        for q in _matches(p):
            if q in existed:
                continue
            try:
                if os.path.isdir(q) and not os.path.islink(q):
                    os.rmdir(q)
                else:
                    os.unlink(q)
            except OSError:
                pass


def _matches(path: str) -> list[str]:
    """The path itself and the temporaries atomic writes would leave beside it."""
    folder, base = os.path.split(path)
    hits = [path] if os.path.lexists(path) else []
    if folder and os.path.isdir(folder):
        stem = os.path.splitext(base)[0]
        hits += glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(stem)}.*.tmp*"))
    return hits


def tree(root) -> set[str]:
    """Every file, folder and link under ``root`` (links not followed)."""
    root = str(root)
    found = set()
    for folder, dirs, files in os.walk(root, followlinks=False):
        for name in dirs + files:
            found.add(os.path.relpath(os.path.join(folder, name), root))
    return found


def assert_nothing_new(before: set[str], root, out_dir=None) -> None:
    new = tree(root) - before
    if out_dir is not None and os.path.isdir(out_dir):
        rel = os.path.relpath(str(out_dir), str(root))
        new.discard(rel)  # an empty output folder is tolerated, nothing in it
    assert not new, f"files written on bad input: {sorted(new)[:10]}"


def cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def _env():
    env = dict(os.environ)  # PYTHONPATH (the source tree) passes through
    env.pop("QCUSD_MAX_IMAGE_PIXELS", None)
    return env


def _limit_memory():
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def cli_subprocess(args, *, cwd=None, timeout=SUBPROCESS_TIMEOUT, limit_memory=True):
    """``python -m qcusd ARGS`` -> (code, out, err); a hang fails the test."""
    try:
        run = subprocess.run([sys.executable, "-m", "qcusd", *map(str, args)], capture_output=True, text=True,
                             env=_env(), cwd=cwd, timeout=timeout,
                             preexec_fn=_limit_memory if limit_memory else None, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"qcusd {' '.join(map(str, args))[:200]} did not finish within {timeout} s")
    return run.returncode, run.stdout, run.stderr


def _has(line: str, fragment) -> bool:
    """``fragment`` is a string, or a tuple of alternatives (any one will do)."""
    if isinstance(fragment, tuple):
        return any(f in line for f in fragment)
    return fragment in line


def _short(text: str) -> str:
    return text if len(text) < 3000 else text[:1500] + "\n…\n" + text[-1500:]


def assert_check_problem(code, err, *fragments) -> str:
    """check exited 2 with a ``qcusd: error:`` line holding every fragment; returns the line."""
    assert "Traceback" not in err, _short(err)
    assert code == 2, f"check exit {code}, expected 2; stderr:\n{_short(err)}"
    lines = [l for l in err.splitlines() if l.startswith("qcusd: error: ")]
    hits = [l for l in lines if all(_has(l, f) for f in fragments)]
    assert hits, f"no 'qcusd: error:' line with {fragments}; stderr:\n{_short(err)}"
    return hits[0]


def assert_one_line_error(code, err, *fragments) -> str:
    """Exit 2, stderr exactly one line ``qcusd: error: …`` holding every fragment, no traceback."""
    assert "Traceback" not in err, _short(err)
    assert code == 2, f"exit {code}, expected 2; stderr:\n{_short(err)}"
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{_short(err)}"
    assert lines[0].startswith("qcusd: error: "), lines[0]
    assert all(_has(lines[0], f) for f in fragments), f"{fragments} not all in: {lines[0]}"
    return lines[0]


def assert_rejected(shot, tmp_path, capsys, *fragments, render_args=()):
    """The whole contract for a bad shot: check 2 naming it, render 2 in one line, nothing written."""
    before = tree(tmp_path)
    code, out, err = cli(["check", shot], capsys)
    assert_check_problem(code, err, *fragments)
    out_dir = tmp_path / "out"
    code, out, err = cli(["render", shot, "-o", out_dir, "-q", *render_args], capsys)
    assert_one_line_error(code, err, *fragments)
    assert_nothing_new(before, tmp_path, out_dir)


def assert_rejected_subprocess(shot, tmp_path, *fragments, render_args=()):
    before = tree(tmp_path)
    code, out, err = cli_subprocess(["check", shot])
    assert "MemoryError" not in err
    assert_check_problem(code, err, *fragments)
    out_dir = tmp_path / "out"
    code, out, err = cli_subprocess(["render", shot, "-o", out_dir, "-q", *render_args])
    assert "MemoryError" not in err
    assert_one_line_error(code, err, *fragments)
    assert_nothing_new(before, tmp_path, out_dir)


def assert_valid_with_note(shot, tmp_path, capsys, *note_fragments):
    """Odd but valid: check 0 with a ``note:`` holding the fragments, render 0 and a frame written."""
    code, out, err = cli(["check", shot], capsys)
    assert "Traceback" not in err, _short(err)
    assert code == 0, f"check exit {code}; stderr:\n{_short(err)}"
    notes = [l for l in out.splitlines() if l.startswith("note: ")]
    assert any(all(_has(n, f) for f in note_fragments) for n in notes), \
        f"no note with {note_fragments}; stdout:\n{_short(out)}"
    out_dir = tmp_path / "out"
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert code == 0, f"render exit {code}; stderr:\n{_short(err)}"
    assert (out_dir / "shot.0001.exr").is_file()


def authored(shot, prim_path, attr, time=None):
    """The attribute's value as a fresh reader of the saved file sees it."""
    layer = Sdf.Layer.FindOrOpen(shot)
    layer.Reload()
    stage = Usd.Stage.Open(layer)
    a = stage.GetPrimAtPath(prim_path).GetAttribute(attr)
    assert a and a.HasAuthoredValue(), f"<{prim_path}>.{attr} not authored"
    return a.Get(Usd.TimeCode.Default() if time is None else time)


def same(a, b) -> bool:
    """Equal, NaN equal to NaN, component-wise for vectors."""
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    try:
        xs, ys = list(a), list(b)
    except TypeError:
        xs, ys = [a], [b]
    return len(xs) == len(ys) and all(
        (math.isnan(x) and math.isnan(y)) or x == y or np.float32(x) == np.float32(y)  # float attributes
        for x, y in zip(map(float, xs), map(float, ys)))


def assert_authored(shot, prim_path, attr, value, time=None):
    got = authored(shot, prim_path, attr, time)
    assert same(got, value), f"<{prim_path}>.{attr} = {got!r}, meant {value!r}"


def set_attr(shot, prim_path, attr, value, time=None):
    stage = edit(shot)
    a = stage.GetPrimAtPath(prim_path).GetAttribute(attr)
    assert a, f"<{prim_path}> has no {attr}"
    a.Set(value) if time is None else a.Set(value, time)
    stage.GetRootLayer().Save()


def retype(shot, prim_path, attr, type_name, value):
    """Author ``attr`` with the wrong type, as another tool (or a hand edit) might."""
    layer = Sdf.Layer.FindOrOpen(shot)
    spec = layer.GetPrimAtPath(prim_path)
    if attr in spec.properties:
        del spec.properties[attr]
    Sdf.AttributeSpec(spec, attr, type_name).default = value
    layer.Save()


def set_product_name(shot, name):
    stage = edit(shot)
    product = UsdRender.Product.Define(stage, "/Render/Products/Comp")
    product.CreateProductNameAttr(name)
    UsdRender.Settings(stage.GetPrimAtPath("/Render/Settings")).CreateProductsRel().SetTargets([product.GetPath()])
    stage.GetRootLayer().Save()
    assert str(authored(shot, "/Render/Products/Comp", "productName")) == name


def add_camera(shot, **attrs):
    """A perspective plate camera 100 units above the ground looking down (36x27 mm back, 4:3 like
    the plate); ``attrs`` override its attributes."""
    stage = edit(shot)
    cam = UsdGeom.Camera.Define(stage, "/Shot/Camera")
    cam.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    UsdGeom.XformCommonAPI(cam.GetPrim()).SetTranslate(Gf.Vec3d(0, 0, 100))
    qc.Plate(stage.GetPrimAtPath("/Shot/Plate")).CreateCameraRel().SetTargets([cam.GetPath()])
    for name, value in attrs.items():
        cam.GetPrim().GetAttribute(name).Set(value)
    stage.GetRootLayer().Save()
    for name, value in attrs.items():
        assert_authored(shot, "/Shot/Camera", name, value)


def add_depth_proxy(shot, depth=None, **attrs):
    """A QcMock3D depth proxy (like test_check's and cleargrasp_table's) from ``depth`` (default 5
    everywhere), written as a full-float EXR; ``attrs`` are QcMock3D attributes (qc:depthScale …)."""
    folder = os.path.dirname(shot)
    if depth is None:
        depth = np.full((H, W), 5.0, np.float32)
    write_exr(os.path.join(folder, "depth.exr"), {"Z": np.asarray(depth, np.float32)}, half=False,
              compression="zip")
    stage = edit(shot)
    mock = qc.Mock3D.Define(stage, "/Shot/Proxies/Depth")
    mock.CreateMapTypeAttr(qc.MAP_TYPE_DEPTH)
    mock.CreateMapAttr(Sdf.AssetPath("./depth.exr"))
    api = qc.ProxyAPI.Apply(mock.GetPrim())
    api.CreateLayerAttr(1)
    api.CreateShadowModelRel().SetTargets(["/Shot/ShadowModels/Ground"])
    for name, value in attrs.items():
        mock.GetPrim().GetAttribute(name).Set(value)
    stage.GetRootLayer().Save()
    for name, value in attrs.items():
        assert_authored(shot, "/Shot/Proxies/Depth", name, value)


def add_gprim_proxies(shot):
    """A Cube and a Sphere proxy beside the cube object (the Plane is the shot's ground)."""
    stage = edit(shot)
    box = UsdGeom.Cube.Define(stage, "/Shot/Proxies/Box")
    box.CreateSizeAttr(4.0)
    UsdGeom.XformCommonAPI(box.GetPrim()).SetTranslate(Gf.Vec3d(-16, 0, 2))
    ball = UsdGeom.Sphere.Define(stage, "/Shot/Proxies/Ball")
    ball.CreateRadiusAttr(2.0)
    UsdGeom.XformCommonAPI(ball.GetPrim()).SetTranslate(Gf.Vec3d(16, 0, 2))
    ground = UsdGeom.Plane(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    ground.CreateWidthAttr(64.0)
    ground.CreateLengthAttr(48.0)
    for prim in (box, ball):
        api = qc.ProxyAPI.Apply(prim.GetPrim())
        api.CreateShadowModelRel().SetTargets(["/Shot/ShadowModels/Ground"])
    stage.GetRootLayer().Save()


def author_normals(shot, bad_index=None):
    """Vertex normals on the (polygonal) cube mesh, one of them NaN if ``bad_index`` is given."""
    stage = edit(shot)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Shot/CG/Object/Cube"))
    pts = np.asarray(mesh.GetPointsAttr().Get(), np.float64)
    n = pts - pts.mean(axis=0)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    if bad_index is not None:
        n[bad_index] = NAN
    mesh.CreateNormalsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, v)) for v in n]))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    stage.GetRootLayer().Save()


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def write_png_header_only(path, width, height):
    """A syntactically valid PNG (signature, IHDR, a tiny IDAT, IEND, correct CRCs) whose header
    claims ``width`` x ``height`` 8-bit RGB: a few bytes on disk, gigabytes if decoded."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    idat = zlib.compress(b"\x00" * 64)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", idat) + png_chunk(b"IEND", b""))


def png_size(path):
    """(width, height) from a PNG's IHDR, its CRC verified (without any image library: OpenImageIO
    itself refuses to open a header this large)."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, kind = struct.unpack(">I4s", data[8:16])
    body = data[16:16 + length]
    assert kind == b"IHDR" and struct.unpack(">I", data[16 + length:20 + length])[0] == zlib.crc32(kind + body)
    return struct.unpack(">II", body[:8])


def write_png_bits(path, img, bits):
    """A PNG of ``img`` (H, W, C) in [0, 1] with 8 or 16 bits per channel (OpenImageIO)."""
    import OpenImageIO as oiio

    fmt, scale, dtype = (oiio.UINT16, 65535.0, np.uint16) if bits == 16 else (oiio.UINT8, 255.0, np.uint8)
    data = np.ascontiguousarray(np.clip(np.rint(img * scale), 0, scale).astype(dtype))
    h, w, c = data.shape
    out = oiio.ImageOutput.create(path)
    assert out.open(path, oiio.ImageSpec(w, h, c, fmt))
    assert out.write_image(data)
    out.close()


def image_header(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(path)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    inp.close()
    return spec.width, spec.height, spec.nchannels, str(spec.format)


# --------------------------------------------------------------------------------------------
# the harness itself: the base shots these cases corrupt are clean and render
# --------------------------------------------------------------------------------------------

def _base_plain(shot):
    pass


def _base_perspective_camera(shot):
    add_camera(shot)


def _base_depth_proxy(shot):
    add_depth_proxy(shot)


def _base_gprim_proxies(shot):
    add_gprim_proxies(shot)


def _base_authored_normals(shot):
    author_normals(shot)


def _base_exr_plate_and_mask(shot):
    folder = os.path.dirname(shot)
    rgb = np.full((H, W), 0.5, np.float32)
    write_exr(os.path.join(folder, "plate.exr"), {"R": rgb, "G": rgb, "B": rgb}, half=False, compression="zip")
    one = np.ones((H, W), np.float32)
    write_exr(os.path.join(folder, "sunmask.exr"), {"R": one, "G": one, "B": one}, half=False, compression="zip")
    set_attr(shot, "/Shot/Plate", "qc:file", Sdf.AssetPath("./plate.exr"))
    set_attr(shot, "/Shot/Lights/Sun", "qc:light:shadowMask", Sdf.AssetPath("./sunmask.exr"))


def _base_animated_translate(shot):
    stage = edit(shot)
    op = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/CG/Object")).AddTranslateOp()
    op.Set(Gf.Vec3d(0, 0, 0), 1.0)
    op.Set(Gf.Vec3d(1, 0, 0), 2.0)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1)
    stage.GetRootLayer().Save()


def _base_product_name(shot):
    set_product_name(shot, "comp.####.exr")


BASES = {
    "plain": (_base_plain, "shot.0001.exr"),
    "perspective-camera": (_base_perspective_camera, "shot.0001.exr"),
    "depth-proxy": (_base_depth_proxy, "shot.0001.exr"),
    "cube-and-sphere-proxies": (_base_gprim_proxies, "shot.0001.exr"),
    "authored-normals": (_base_authored_normals, "shot.0001.exr"),
    "exr-plate-and-mask": (_base_exr_plate_and_mask, "shot.0001.exr"),
    "animated-translate": (_base_animated_translate, "shot.0001.exr"),
    "product-name": (_base_product_name, "comp.0001.exr"),
}


@pytest.mark.parametrize("base", list(BASES))
def test_base_shot_is_clean_and_renders(base, shot, tmp_path, capsys):
    """Each case below corrupts one of these; clean, they check 0 and render their frame (so a
    case's exit 2 and empty output folder come from its bad value, not from the base)."""
    build, exr = BASES[base]
    build(shot)
    code, out, err = cli(["check", shot], capsys)
    assert code == 0, _short(err)
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q"], capsys)
    assert code == 0, _short(err)
    assert (tmp_path / "out" / exr).is_file()


# --------------------------------------------------------------------------------------------
# product names that resolve outside the output folder, or to nothing usable
# --------------------------------------------------------------------------------------------

def _deep_up(name):
    return "../" * 40 + name  # more '..' than any tmp folder is deep: resolves from /


PRODUCT_NAMES = {
    "parent-folder": "../{u}.####.exr",
    "four-up-to-tmp": "../../../../tmp/{u}.####.exr",
    "root-then-tmp": _deep_up("tmp/{u}.####.exr"),
    "absolute": "/tmp/{u}.####.exr",
    "root": "/",
    "dev-null": "/dev/null",
    "dot": ".",
    "dotdot": "..",
    "only-extension": ".exr",
    "300-characters": "n" * 291 + ".####.exr",
    "proc-folder": "/proc/{u}/x.####.exr",
}


def _product_targets(out_dir, name):
    """Where a render that trusted ``name`` would write frame 1 (EXR, preview, sidecar)."""
    expanded = name.replace("####", "0001")
    joined = os.path.join(str(out_dir), expanded)
    resolved = os.path.normpath(joined) if expanded not in ("/",) else "/"
    stem = resolved[:-4] if resolved.lower().endswith(".exr") else resolved
    if expanded in (".", "..", ".exr"):  # as a naive join leaves them: out/..exr, out/...exr, out/.exr
        stem = joined[:-4] if joined.endswith(".exr") else joined
    return [stem + ext for ext in (".exr", ".png", ".json")]


def _escape_case(case, shot, tmp_path, outside):
    """An escaping product name with a unique token, authored; the paths it would reach are
    watched (and removed afterwards) by ``outside``."""
    u = f"qcusd-test-{uuid.uuid4().hex[:12]}"
    name = PRODUCT_NAMES[case].format(u=u)
    set_product_name(shot, name)
    out_dir = tmp_path / "out"
    targets = outside(*_product_targets(out_dir, name))
    outside(*sorted({os.path.dirname(t) for t in targets if not os.path.exists(os.path.dirname(t))}, reverse=True))
    return u, name, out_dir, targets


@pytest.mark.parametrize("case", list(PRODUCT_NAMES))
def test_product_name_outside_output_folder_is_refused(case, shot, tmp_path, capsys, outside):
    u, name, out_dir, targets = _escape_case(case, shot, tmp_path, outside)
    dev_null = os.stat("/dev/null")
    before = tree(tmp_path)

    code, out, err = cli(["check", shot], capsys)
    line = assert_check_problem(code, err, "productName")
    if "{u}" in PRODUCT_NAMES[case]:
        assert u in line, line  # names the offending name

    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    line = assert_one_line_error(code, err, "productName")
    if "{u}" in PRODUCT_NAMES[case] and case != "proc-folder":
        resolved = os.path.normpath(os.path.join(str(out_dir), name))
        assert resolved in line or targets[0] in line, f"resolved path {resolved} not in: {line}"
    assert_nothing_new(before, tmp_path, out_dir)
    written = [t for t in targets if os.path.lexists(t) and not t.startswith(str(tmp_path))]
    assert not written, f"written outside the output folder: {written}"
    now = os.stat("/dev/null")
    assert stat.S_ISCHR(now.st_mode) and now.st_rdev == dev_null.st_rdev  # /dev/null is still the device


@pytest.mark.parametrize("case", ["parent-folder", "root-then-tmp", "absolute"])
def test_product_name_escape_refused_by_the_console_tool(case, shot, tmp_path, outside):
    u, name, out_dir, targets = _escape_case(case, shot, tmp_path, outside)
    before = tree(tmp_path)
    code, out, err = cli_subprocess(["check", shot], limit_memory=False)
    assert_check_problem(code, err, "productName", u)
    code, out, err = cli_subprocess(["render", shot, "-o", out_dir, "-q"], limit_memory=False)
    assert_one_line_error(code, err, "productName")
    assert_nothing_new(before, tmp_path, out_dir)
    assert not [t for t in targets if os.path.lexists(t)]


def test_absolute_product_name_needs_allow_absolute_output(shot, tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    set_product_name(shot, str(elsewhere / "abs.####.exr"))
    out_dir = tmp_path / "out"
    before = tree(tmp_path)
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert_one_line_error(code, err, "productName")
    assert_nothing_new(before, tmp_path, out_dir)
    assert not elsewhere.exists()

    code, out, err = cli(["render", shot, "-o", out_dir, "-q", "--allow-absolute-output"], capsys)
    assert code == 0, _short(err)
    assert (elsewhere / "abs.0001.exr").is_file() and (elsewhere / "abs.0001.png").is_file()


@pytest.mark.parametrize("ext", [".exr", ".png", ".json"])
def test_symlink_at_the_destination_is_not_written_through(ext, shot, tmp_path, capsys):
    """OUT/shot.0001<ext> planted as a link to a file outside: render refuses (2) or replaces the
    link itself; the file it points to is never written."""
    victim = tmp_path / "outside" / f"victim{ext}"
    victim.parent.mkdir()
    victim.write_bytes(b"precious, not a frame\n")
    mtime = victim.stat().st_mtime_ns
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    link = out_dir / f"shot.0001{ext}"
    link.symlink_to(victim)
    assert link.is_symlink() and link.resolve() == victim.resolve()

    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert "Traceback" not in err, _short(err)
    assert code in (0, 2), _short(err)
    if code == 2:
        assert_one_line_error(code, err)
    else:
        assert not link.is_symlink() and link.is_file()
    assert victim.read_bytes() == b"precious, not a frame\n" and victim.stat().st_mtime_ns == mtime


# --------------------------------------------------------------------------------------------
# images whose header asks for too much
# --------------------------------------------------------------------------------------------

def test_gigapixel_png_header_on_a_few_bytes_is_refused(shot, tmp_path):
    plate = os.path.join(os.path.dirname(shot), "plate.png")
    write_png_header_only(plate, 30000, 20000)
    assert os.path.getsize(plate) < 200
    assert png_size(plate) == (30000, 20000)
    # in a subprocess with an address-space limit: a regression decodes 30000x20000 floats.
    # OpenImageIO itself refuses a header that claims far more than the file holds.
    assert_rejected_subprocess(shot, tmp_path, "/Shot/Plate", "qc:file", "header claims")


def write_png_zeros(path, width, height):
    """A complete, valid 8-bit RGB PNG of black pixels, compressed row by row: ~1.7 MB on disk
    for 30000x20000, 1.8 GB decoded (the issue's "real" gigapixel plate)."""
    comp = zlib.compressobj(1)
    row = b"\x00" * (1 + 3 * width)
    data = b"".join(comp.compress(row) for _ in range(height)) + comp.flush()
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr) + png_chunk(b"IDAT", data) + png_chunk(b"IEND", b""))


def test_real_gigapixel_png_plate_is_refused_from_its_header(shot, tmp_path):
    plate = os.path.join(os.path.dirname(shot), "plate.png")
    write_png_zeros(plate, 30000, 20000)
    assert os.path.getsize(plate) < 20_000_000
    assert_rejected_subprocess(shot, tmp_path, "/Shot/Plate", "qc:file", "30000x20000", "--max-image-pixels")


def test_max_image_pixels_lowered_refuses_the_plate(shot, tmp_path, capsys):
    before = tree(tmp_path)
    code, out, err = cli(["check", shot, "--max-image-pixels", 1000], capsys)
    assert_check_problem(code, err, "qc:file", f"{W * H}")
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q", "--max-image-pixels", 1000], capsys)
    assert_one_line_error(code, err, "qc:file", f"{W * H}")
    assert_nothing_new(before, tmp_path, tmp_path / "out")


def test_max_image_pixels_at_the_plate_size_is_fine(shot, tmp_path, capsys):
    code, out, err = cli(["check", shot, "--max-image-pixels", W * H], capsys)
    assert code == 0, _short(err)
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q", "--max-image-pixels", W * H], capsys)
    assert code == 0, _short(err)
    assert (tmp_path / "out" / "shot.0001.exr").is_file()


# --------------------------------------------------------------------------------------------
# frame ranges
# --------------------------------------------------------------------------------------------

@pytest.fixture
def billion_frames(shot):
    stage = edit(shot)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1_000_000_000)
    stage.GetRootLayer().Save()
    s = Usd.Stage.Open(shot)
    assert (s.GetStartTimeCode(), s.GetEndTimeCode()) == (1, 1e9)
    return shot


def test_billion_frame_range_check_does_not_hang(billion_frames):
    code, out, err = cli_subprocess(["check", billion_frames])
    assert "MemoryError" not in err and "Traceback" not in err, _short(err)
    assert code in (0, 2), _short(err)
    if code == 0:
        notes = [l for l in out.splitlines() if l.startswith("note: ")]
        assert any("frames" in n or "range" in n for n in notes), _short(out)
    else:
        assert_check_problem(code, err, ("endTimeCode", "frames"))


def test_billion_frame_range_renders_one_frame_with_frames_1(billion_frames, tmp_path):
    code, out, err = cli_subprocess(["render", billion_frames, "-o", tmp_path / "out", "-q", "--frames", "1"])
    assert code == 0, _short(err)
    assert (tmp_path / "out" / "shot.0001.exr").is_file()


def test_billion_frame_range_render_without_frames_is_refused(billion_frames, tmp_path):
    before = tree(tmp_path)
    code, out, err = cli_subprocess(["render", billion_frames, "-o", tmp_path / "out", "-q"])
    assert "MemoryError" not in err
    assert_one_line_error(code, err, ("1000000000", "1e+09"))
    assert_nothing_new(before, tmp_path, tmp_path / "out")


@pytest.mark.parametrize("which, value", [("startTimeCode", NAN), ("endTimeCode", INF)],
                         ids=["startTimeCode-nan", "endTimeCode-inf"])
def test_non_finite_time_code(which, value, shot, tmp_path, capsys):
    stage = edit(shot)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1)
    (stage.SetStartTimeCode if which == "startTimeCode" else stage.SetEndTimeCode)(value)
    stage.GetRootLayer().Save()
    s = Usd.Stage.Open(shot)
    got = s.GetStartTimeCode() if which == "startTimeCode" else s.GetEndTimeCode()
    assert same(got, value)
    assert_rejected(shot, tmp_path, capsys, which)


def test_frame_step_below_time_code_resolution(shot, tmp_path):
    before = tree(tmp_path)
    code, out, err = cli_subprocess(["render", shot, "-o", tmp_path / "out", "-q", "--frames", "1-2x0.0000001"])
    assert_one_line_error(code, err, "--frames", "step")
    assert_nothing_new(before, tmp_path, tmp_path / "out")


# --------------------------------------------------------------------------------------------
# light indices
# --------------------------------------------------------------------------------------------

def test_light_index_int_max(shot, tmp_path):
    set_attr(shot, "/Shot/Lights/Sun", "qc:light:index", 2147483647)
    assert_authored(shot, "/Shot/Lights/Sun", "qc:light:index", 2147483647)
    assert_rejected_subprocess(shot, tmp_path, "/Shot/Lights/Sun", "qc:light:index")


def test_light_index_authored_as_a_double_1e9(shot, tmp_path):
    retype(shot, "/Shot/Lights/Sun", "qc:light:index", Sdf.ValueTypeNames.Double, 1e9)
    assert_authored(shot, "/Shot/Lights/Sun", "qc:light:index", 1e9)
    assert_rejected_subprocess(shot, tmp_path, "/Shot/Lights/Sun", "qc:light:index")


# --------------------------------------------------------------------------------------------
# camera and proxy geometry
# --------------------------------------------------------------------------------------------

CAMERA_CASES = [
    ("verticalAperture", 0.0), ("verticalAperture", -36.0), ("verticalAperture", NAN),
    ("horizontalAperture", 0.0), ("horizontalAperture", -36.0), ("horizontalAperture", NAN),
    ("focalLength", 1e-30),
]


@pytest.mark.parametrize("attr, value", CAMERA_CASES, ids=[f"{a}={v:g}" for a, v in CAMERA_CASES])
def test_bad_camera(attr, value, shot, tmp_path, capsys):
    add_camera(shot, **{attr: value})
    assert_rejected(shot, tmp_path, capsys, "/Shot/Camera", attr)


def test_plane_width_authored_as_a_string(shot, tmp_path, capsys):
    retype(shot, "/Shot/Proxies/Ground", "width", Sdf.ValueTypeNames.String, "wide")
    assert_authored(shot, "/Shot/Proxies/Ground", "width", "wide")
    assert_rejected(shot, tmp_path, capsys, "/Shot/Proxies/Ground", "width")


PROXY_SIZES = [("/Shot/Proxies/Ground", "width"), ("/Shot/Proxies/Ground", "length"),
               ("/Shot/Proxies/Box", "size"), ("/Shot/Proxies/Ball", "radius")]
PROXY_SIZE_CASES = [(p, a, v) for p, a in PROXY_SIZES for v in (0.0, -1.0, NAN, INF)]


@pytest.mark.parametrize("prim, attr, value", PROXY_SIZE_CASES,
                         ids=[f"{p.rsplit('/', 1)[1]}.{a}={v:g}" for p, a, v in PROXY_SIZE_CASES])
def test_bad_proxy_size(prim, attr, value, shot, tmp_path, capsys):
    add_gprim_proxies(shot)
    set_attr(shot, prim, attr, value)
    assert_authored(shot, prim, attr, value)
    assert_rejected(shot, tmp_path, capsys, prim, attr)


# --------------------------------------------------------------------------------------------
# layers that are not valid UTF-8
# --------------------------------------------------------------------------------------------

UTF8_CORRUPTIONS = {
    "doc-with-ff-fe": (b"(\n", b'(\n    doc = "caf\xff\xfe"\n'),
    "flipped-byte-in-token": (b'axis = "Z"', b'axis = "\xda"'),  # 'Z' with its high bit set
    "flipped-byte-in-prim-name": (b'def Plane "Ground"', b'def Plane "Gr\xf6und"'),
}


@pytest.mark.parametrize("case", list(UTF8_CORRUPTIONS))
def test_layer_not_valid_utf8(case, shot, tmp_path, capsys):
    old, new = UTF8_CORRUPTIONS[case]
    with open(shot, "rb") as f:
        data = f.read()
    assert old in data
    with open(shot, "wb") as f:
        f.write(data.replace(old, new, 1))
    with open(shot, "rb") as f:
        raw = f.read()
    with pytest.raises(UnicodeDecodeError):
        raw.decode("utf-8")
    before = tree(tmp_path)
    code, out, err = cli(["check", shot], capsys)
    assert "UnicodeDecodeError" not in err
    assert_check_problem(code, err, "shot.usda")
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q"], capsys)
    assert "UnicodeDecodeError" not in err
    assert_one_line_error(code, err, "shot.usda")
    assert_nothing_new(before, tmp_path, tmp_path / "out")


# --------------------------------------------------------------------------------------------
# output folders
# --------------------------------------------------------------------------------------------

def _long_output(tmp_path):
    path = str(tmp_path)
    while len(path) < 5000:
        path += "/" + "d" * 99
    return path[:5000]


OUTPUT_FOLDERS = ["below-a-regular-file", "under-proc", "5000-characters", "empty-string", "summary-is-a-folder"]


@pytest.mark.parametrize("case", OUTPUT_FOLDERS)
def test_unusable_output_folder(case, shot, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # -o '' must not fall back to writing ./out/<shot> (here: under tmp_path)
    expect = ("-o", "output")
    if case == "below-a-regular-file":
        (tmp_path / "afile").write_text("a file\n")
        out_dir = str(tmp_path / "afile" / "out")
    elif case == "under-proc":
        out_dir = f"/proc/qcusd-test-{uuid.uuid4().hex[:12]}"
    elif case == "5000-characters":
        out_dir = _long_output(tmp_path)
        assert len(out_dir) == 5000
    elif case == "empty-string":
        out_dir = ""
    else:
        (tmp_path / "out" / "shot.summary.json").mkdir(parents=True)
        out_dir = str(tmp_path / "out")
        expect = "summary.json"
    before = tree(tmp_path)
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert_one_line_error(code, err, expect)
    assert_nothing_new(before, tmp_path)
    if case == "under-proc":
        assert not os.path.exists(out_dir)


# --------------------------------------------------------------------------------------------
# garbage values: check names them, render refuses them before writing anything
# --------------------------------------------------------------------------------------------

COLOR_CASES = [
    ("/Shot/Materials/Object", "qc:c00", Gf.Vec3f(NAN, 0.05, 0.05)),
    ("/Shot/Materials/Object", "qc:c01", Gf.Vec3f(0.2, INF, 0.3)),
    ("/Shot/Materials/Object", "qc:c10", Gf.Vec3f(0.65, 0.55, -INF)),
    ("/Shot/Materials/Object", "qc:c11", Gf.Vec3f(NAN, NAN, NAN)),
    ("/Shot/Materials/Object", "qc:tint", Gf.Vec3f(NAN, 1, 1)),
    ("/Shot/Materials/Object", "qc:tint", Gf.Vec3f(1, INF, 1)),
    ("/Shot/ShadowModels/Ground", "qc:ambientColor", Gf.Vec3f(NAN, 0.1, 0.12)),
    ("/Shot/ShadowModels/Ground", "qc:ambientColor", Gf.Vec3f(0.1, 0.1, INF)),
]


def _color_id(prim, attr, value):
    bad = next(f"{x:g}" for x in value if not math.isfinite(x))
    return f"{attr}-{bad}"


@pytest.mark.parametrize("prim, attr, value", COLOR_CASES, ids=[_color_id(*c) for c in COLOR_CASES])
def test_non_finite_colour(prim, attr, value, shot, tmp_path, capsys):
    stage = edit(shot)
    p = stage.GetPrimAtPath(prim)
    a = p.GetAttribute(attr) or p.CreateAttribute(attr, Sdf.ValueTypeNames.Color3f)
    a.Set(value)
    stage.GetRootLayer().Save()
    assert_authored(shot, prim, attr, value)
    assert_rejected(shot, tmp_path, capsys, prim, attr)


DEPTH_ATTR_CASES = [("qc:depthScale", 0.0), ("qc:depthScale", -1.0), ("qc:depthScale", NAN), ("qc:depthOffset", INF)]


@pytest.mark.parametrize("attr, value", DEPTH_ATTR_CASES, ids=[f"{a}={v:g}" for a, v in DEPTH_ATTR_CASES])
def test_bad_depth_decoding(attr, value, shot, tmp_path, capsys):
    add_depth_proxy(shot, **{attr: value})
    assert_rejected(shot, tmp_path, capsys, "/Shot/Proxies/Depth", attr)


DEPTH_MAPS = {"all-nan": NAN, "all-zero": 0.0, "all-negative": -5.0, "all-1e30": 1e30}


@pytest.mark.parametrize("case", list(DEPTH_MAPS))
def test_unusable_depth_map(case, shot, tmp_path, capsys):
    from qcusd.imageio import read_channel

    depth = np.full((H, W), DEPTH_MAPS[case], np.float32)
    add_depth_proxy(shot, depth)
    back = read_channel(os.path.join(os.path.dirname(shot), "depth.exr"))
    assert back.shape == (H, W) and np.array_equal(back, depth, equal_nan=True)
    assert_rejected(shot, tmp_path, capsys, "/Shot/Proxies/Depth", "qc:map")


SURFACE_CASES = [(a, v) for a in ("qc:proxy:reflectance", "qc:proxy:roughness") for v in (-0.5, 1.5, NAN)]


@pytest.mark.parametrize("attr, value", SURFACE_CASES, ids=[f"{a.rsplit(':', 1)[1]}={v:g}" for a, v in SURFACE_CASES])
def test_proxy_surface_value_outside_0_1(attr, value, shot, tmp_path, capsys):
    stage = edit(shot)
    api = qc.ProxyAPI(stage.GetPrimAtPath("/Shot/Proxies/Ground"))
    (api.CreateReflectanceAttr if attr.endswith("reflectance") else api.CreateRoughnessAttr)(value)
    stage.GetRootLayer().Save()
    assert_authored(shot, "/Shot/Proxies/Ground", attr, value)
    assert_rejected(shot, tmp_path, capsys, "/Shot/Proxies/Ground", attr)


def test_nan_normal_on_the_cg_mesh(shot, tmp_path, capsys):
    author_normals(shot, bad_index=3)
    normals = authored(shot, "/Shot/CG/Object/Cube", "normals")
    assert math.isnan(normals[3][0]) and all(map(math.isfinite, normals[0]))
    assert_rejected(shot, tmp_path, capsys, "/Shot/CG/Object/Cube", "normals")


def test_nan_in_a_time_sampled_transform(shot, tmp_path, capsys):
    stage = edit(shot)
    op = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/CG/Object")).AddTranslateOp()
    op.Set(Gf.Vec3d(NAN, 0, 0), 1.0)
    op.Set(Gf.Vec3d(1, 0, 0), 2.0)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(1)
    stage.GetRootLayer().Save()
    attr = authored(shot, "/Shot/CG/Object", "xformOp:translate", 1.0)
    assert math.isnan(attr[0])
    assert_rejected(shot, tmp_path, capsys, "/Shot/CG/Object", ("xformOp:translate", "transform"))


BAND = slice(10, 13)  # three rows of the 64-wide image: 192 pixels (576 values in RGB)
BAD_PIXEL_CASES = [(which, v) for which in ("plate", "mask") for v in (NAN, INF)]


@pytest.mark.parametrize("which, value", BAD_PIXEL_CASES, ids=[f"{w}-{v:g}" for w, v in BAD_PIXEL_CASES])
def test_exr_with_a_band_of_non_finite_pixels(which, value, shot, tmp_path, capsys):
    from qcusd.imageio import read_image

    folder = os.path.dirname(shot)
    img = np.full((H, W), 0.5 if which == "plate" else 1.0, np.float32)
    img[BAND] = value
    name = "plate.exr" if which == "plate" else "sunmask.exr"
    write_exr(os.path.join(folder, name), {"R": img, "G": img, "B": img}, half=False, compression="zip")
    prim, attr = ("/Shot/Plate", "qc:file") if which == "plate" else ("/Shot/Lights/Sun", "qc:light:shadowMask")
    set_attr(shot, prim, attr, Sdf.AssetPath(f"./{name}"))
    back = read_image(os.path.join(folder, name))
    assert (~np.isfinite(back[..., 0])).sum() == 3 * W
    assert_rejected(shot, tmp_path, capsys, prim, attr, (f"{3 * W}", f"{9 * W}"))


def test_empty_plate_asset_path(shot, tmp_path, capsys):
    set_attr(shot, "/Shot/Plate", "qc:file", Sdf.AssetPath(""))
    got = authored(shot, "/Shot/Plate", "qc:file")
    assert got.path == ""
    assert_rejected(shot, tmp_path, capsys, "/Shot/Plate", "qc:file")


# --------------------------------------------------------------------------------------------
# odd but valid: rendered, and check says what it assumed
# --------------------------------------------------------------------------------------------

def test_16_bit_png_plate(shot, tmp_path, capsys):
    plate = os.path.join(os.path.dirname(shot), "plate.png")
    write_png_bits(plate, 0.5 + 0.2 * np.random.default_rng(0).random((H, W, 3)), 16)
    assert image_header(plate) == (W, H, 3, "uint16")
    assert_valid_with_note(shot, tmp_path, capsys, "qc:file", "16")


def test_single_channel_gray_plate(shot, tmp_path, capsys):
    plate = os.path.join(os.path.dirname(shot), "plate.png")
    write_png_bits(plate, np.full((H, W, 1), 0.5), 8)
    assert image_header(plate) == (W, H, 1, "uint8")
    assert_valid_with_note(shot, tmp_path, capsys, "qc:file", ("gray", "grey", "channel"))


def test_all_zero_light_shadow_mask(shot, tmp_path, capsys):
    mask = os.path.join(os.path.dirname(shot), "sunmask.png")
    write_png(mask, np.zeros((H, W, 3)))
    from qcusd.imageio import read_matte

    assert not read_matte(mask).any()
    assert_valid_with_note(shot, tmp_path, capsys, "qc:light:shadowMask")


def test_all_zero_proxy_mask(shot, tmp_path, capsys):
    mask = os.path.join(os.path.dirname(shot), "groundmask.png")
    write_png(mask, np.zeros((H, W, 3)))
    stage = edit(shot)
    qc.ProxyAPI(stage.GetPrimAtPath("/Shot/Proxies/Ground")).CreateMaskAttr(Sdf.AssetPath("./groundmask.png"))
    stage.GetRootLayer().Save()
    assert authored(shot, "/Shot/Proxies/Ground", "qc:proxy:mask").path == "./groundmask.png"
    assert_valid_with_note(shot, tmp_path, capsys, "qc:proxy:mask")


# --------------------------------------------------------------------------------------------
# Findings of the fuzz suite (tests/test_fuzz_shots.py), each a named regression test
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("prim, attr, type_name, value, fragment", [
    ("/Shot/Materials/Object", "qc:c00", Sdf.ValueTypeNames.Token, "not_a_colour", "has type token"),
    ("/Shot/Plate", "qc:file", Sdf.ValueTypeNames.TokenArray, ["a", "b"], "has type token[]"),
    ("/Shot/CG/Object/Cube", "points", Sdf.ValueTypeNames.String, "not points", "has type string"),
    ("/Shot/CG/Object/Cube", "points", Sdf.ValueTypeNames.Float2Array, [(0.0, 1.0)] * 8, "has type float2[]"),
    ("/Shot/CG/Object/Cube", "faceVertexCounts", Sdf.ValueTypeNames.String, "4 4 4", "has type string"),
    ("/Shot/CG/Object/Cube", "faceVertexIndices", Sdf.ValueTypeNames.Int2Array, [(0, 1)] * 12, "has type int2[]"),
    ("/Shot/Proxies/Ground", "axis", Sdf.ValueTypeNames.Token, "Q", "'Q'"),
    ("/Shot/Lights/Sun", "xformOpOrder", Sdf.ValueTypeNames.TokenArray, ["xformOp:garbage"], "which the prim does not have"),
], ids=["c00-token", "file-token-array", "points-string", "points-float2", "counts-string",
        "indices-int2", "axis-garbage", "xformOpOrder-garbage"])
def test_fuzz_wrong_types_and_tokens_are_one_line_errors(prim, attr, type_name, value, fragment, shot, tmp_path,
                                                         capsys):
    retype(shot, prim, attr, type_name, value)
    assert_rejected(shot, tmp_path, capsys, prim, attr, fragment)


def test_fuzz_xform_op_of_the_wrong_type_is_one_line(shot, tmp_path, capsys):
    stage = edit(shot)
    xf = UsdGeom.Xformable(stage.GetPrimAtPath("/Shot/Lights/Sun"))
    ops = [op.GetOpName() for op in xf.GetOrderedXformOps()]
    stage.GetPrimAtPath("/Shot/Lights/Sun").CreateAttribute("xformOp:translate:bad", Sdf.ValueTypeNames.Token).Set("x")
    xf.GetXformOpOrderAttr().Set(ops + ["xformOp:translate:bad"])
    stage.GetRootLayer().Save()
    assert_rejected(shot, tmp_path, capsys, "/Shot/Lights/Sun", "xformOpOrder", "cannot evaluate")


@pytest.mark.parametrize("args, fragment", [
    (["--spp", "99999999999999999999"], "--spp"),
    (["--frames", "1-100000000000000000000"], "--frames"),
    (["--workers", "100000"], "--workers"),
], ids=["spp-huge", "frames-huge", "workers-huge"])
def test_fuzz_absurd_options_are_one_line_errors(args, fragment, shot, tmp_path, capsys):
    before = tree(tmp_path)
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q", *args], capsys)
    assert_one_line_error(code, err, fragment)
    assert_nothing_new(before, tmp_path, tmp_path / "out")


def test_fuzz_fifo_sublayer_does_not_hang(shot, tmp_path):
    folder = os.path.dirname(shot)
    os.mkfifo(os.path.join(folder, "fifo.usda"))
    layer = Sdf.Layer.FindOrOpen(shot)
    layer.subLayerPaths.append("./fifo.usda")
    layer.Save()
    assert_rejected_subprocess(shot, tmp_path, "fifo.usda", "not a regular file")


def test_fuzz_end_before_start_is_refused_by_check_too(shot, tmp_path, capsys):
    stage = edit(shot)
    stage.SetStartTimeCode(5)
    stage.SetEndTimeCode(1)
    stage.GetRootLayer().Save()
    assert_rejected(shot, tmp_path, capsys, "endTimeCode 1 is before startTimeCode 5")


def test_fuzz_nul_byte_in_a_text_layer(shot, tmp_path, capsys):
    data = open(shot, "rb").read()
    i = data.index(b"def ")
    with open(shot, "wb") as f:
        f.write(data[:i] + b"\0" + data[i:])
    assert_rejected(shot, tmp_path, capsys, "NUL byte")


@pytest.mark.parametrize("key, value, fragment", [
    ("upAxis", "Q", "upAxis 'Q'"),
    ("metersPerUnit", float("nan"), "metersPerUnit = nan"),
    ("timeCodesPerSecond", float("inf"), "timeCodesPerSecond = inf"),
    ("framesPerSecond", -24.0, "= -24"),  # timeCodesPerSecond falls back to it: both are named
])
def test_fuzz_stage_metadata_is_checked(key, value, fragment, shot, tmp_path, capsys):
    layer = Sdf.Layer.FindOrOpen(shot)
    layer.pseudoRoot.SetInfo(key, value)
    layer.Save()
    assert_rejected(shot, tmp_path, capsys, fragment)


def test_fuzz_corrupt_binary_layer_is_refused_without_a_crash_report(shot, tmp_path):
    """A crate file with three bytes flipped made USD's C++ reader abort the process (SIGABRT)
    and write a crash report into $TMPDIR; qcusd now reads binary layers in a child first."""
    folder = os.path.dirname(shot)
    crate = os.path.join(folder, "shot.usdc")
    Sdf.Layer.FindOrOpen(shot).Export(crate)
    b = bytearray(open(crate, "rb").read())
    for pos, xor in ((383, 86), (5325, 60), (2742, 59)):  # the fuzz suite's reproducer
        b[pos * len(b) // 10000] ^= xor
    open(crate, "wb").write(bytes(b))
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    env = dict(_env(), TMPDIR=str(tmp))
    proc = subprocess.run([sys.executable, "-m", "qcusd", "check", crate], capture_output=True, text=True,
                          env=env, timeout=SUBPROCESS_TIMEOUT)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [l for l in proc.stderr.splitlines() if l.startswith("qcusd: error:")]
    assert lines and "corrupt binary layer" in lines[0] and "Traceback" not in proc.stderr
    assert os.listdir(tmp) == []  # no crash report left behind


@pytest.mark.parametrize("rel, fragment", [("products", "products: target </Render/Nope>"),
                                           ("orderedVars", "orderedVars: target </Render/Nope>")])
def test_fuzz_render_relationships_to_missing_prims(rel, fragment, shot, tmp_path, capsys):
    set_product_name(shot, "shot.####.exr")
    stage = edit(shot)
    prim = stage.GetPrimAtPath("/Render/Settings" if rel == "products" else "/Render/Products/Comp")
    prim.GetRelationship(rel) or prim.CreateRelationship(rel)
    prim.GetRelationship(rel).AddTarget("/Render/Nope")
    stage.GetRootLayer().Save()
    assert_rejected(shot, tmp_path, capsys, fragment)


# --------------------------------------------------------------------------------------------
# Findings of the security review, each a named regression test
# --------------------------------------------------------------------------------------------

def _reference_layer(shot, asset, metadata=None):
    """Add a prim referencing ``asset`` (as authored) to the shot's root layer."""
    layer = Sdf.Layer.FindOrOpen(shot)
    if metadata:
        layer.expressionVariables = metadata
    spec = Sdf.CreatePrimInLayer(layer, "/Shot/Ref")
    spec.specifier = Sdf.SpecifierDef
    spec.referenceList.Prepend(Sdf.Reference(asset))
    layer.Save()


@pytest.mark.parametrize("how", ["expression", "uri-like", "plain"])
def test_review_fifo_reached_by_any_asset_path_does_not_hang(how, shot, tmp_path):
    fifo_dir = tmp_path / "fifo"
    fifo_dir.mkdir()
    os.mkfifo(fifo_dir / "p.usda")
    if how == "expression":
        _reference_layer(shot, f'`"{fifo_dir}/${{X}}.usda"`', {"X": "p"})
    elif how == "uri-like":
        _reference_layer(shot, f"{tmp_path}/x://../fifo/p.usda")
    else:
        _reference_layer(shot, f"{fifo_dir}/p.usda")
    assert_rejected_subprocess(shot, tmp_path, "not a regular file")


def test_review_kernel_files_are_never_read(shot, tmp_path, capsys):
    retype(shot, "/Shot/Plate", "qc:file", Sdf.ValueTypeNames.Asset, Sdf.AssetPath("/proc/self/status"))
    assert_rejected(shot, tmp_path, capsys, "qc:file", "/proc")
    layer = Sdf.Layer.FindOrOpen(shot)
    layer.subLayerPaths.append("/proc/self/status")
    layer.Save()
    code, out, err = cli(["check", shot], capsys)
    assert code == 2 and "under /proc" in err


def test_review_frame_token_width_is_bounded(shot, tmp_path, capsys):
    set_product_name(shot, "x.<F100000000>.exr")  # zero-padded to 10^8 digits: gigabytes of name
    assert_rejected(shot, tmp_path, capsys, "productName", "width 100000000")


@pytest.mark.parametrize("name", ["{shot}.summary.json/f.exr", ".qcusd.lock/f.exr"])
def test_review_product_names_cannot_take_the_batch_files(name, shot, tmp_path, capsys):
    set_product_name(shot, name.format(shot=os.path.basename(os.path.dirname(shot))))
    out_dir = tmp_path / "out"
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert_one_line_error(code, err, "productName", "takes")


def test_review_long_name_counts_the_temporary_name(shot, tmp_path, capsys):
    set_product_name(shot, "A" * 245 + ".exr")
    code, out, err = cli(["render", shot, "-o", tmp_path / "out", "-q"], capsys)
    assert_one_line_error(code, err, "productName", "temporary name")


def test_review_lock_file_that_is_a_fifo_does_not_block(shot, tmp_path, capsys):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    os.mkfifo(out_dir / ".qcusd.lock")
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert_one_line_error(code, err, ".qcusd.lock", "not a regular file")


def test_review_planted_symlink_lends_no_mode(shot, tmp_path, capsys):
    target = tmp_path / "suid"
    target.write_bytes(b"x")
    os.chmod(target, 0o6777)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    os.symlink(target, out_dir / "shot.0001.exr")
    code, out, err = cli(["render", shot, "-o", out_dir, "-q"], capsys)
    assert code == 0, err
    mode = os.stat(out_dir / "shot.0001.exr", follow_symlinks=False).st_mode
    assert not os.path.islink(out_dir / "shot.0001.exr") and mode & 0o7000 == 0
    assert target.read_bytes() == b"x"


def test_review_domain_parser_and_search():
    from qcusd import domains

    assert domains.parse(">=0").contains(0.0) and domains.parse("<=1").contains(1.0)
    with pytest.raises(ValueError):
        domains.parse("[1, 0]")
    big = np.zeros(3_000_000)
    big[-1] = np.nan
    assert math.isnan(domains.parse("finite").first_outside(big))  # vectorised: milliseconds


def test_review_frame_range_never_passes_its_end():
    from qcusd.frames import FrameRange

    r = FrameRange(0.0, 999.9999995, 1000.0)
    assert list(r) == [0.0] and 1000.0 not in r
    assert list(FrameRange(0.5, 3.4999999995)) == [0.5, 1.5, 2.5]
    assert len(FrameRange(0.0, 1.0, 0.1)) == 11


def test_review_reference_fan_out_bomb_is_refused_before_composing(shot, tmp_path, capsys):
    """Eight small files, each with ten prims referencing the level below: 10^8 prims if USD
    composed them (over 100 GB). The bound from the layer graph refuses it at once."""
    folder = os.path.dirname(shot)
    for level in range(8):
        layer = Sdf.Layer.CreateNew(os.path.join(folder, f"level{level}.usda"))
        root = Sdf.CreatePrimInLayer(layer, "/Root")
        root.specifier = Sdf.SpecifierDef
        layer.defaultPrim = "Root"
        for k in range(10 if level else 0):
            child = Sdf.CreatePrimInLayer(layer, f"/Root/C{k}")
            child.specifier = Sdf.SpecifierDef
            child.referenceList.Prepend(Sdf.Reference(f"./level{level - 1}.usda"))
        layer.Save()
    _reference_layer(shot, "./level7.usda")
    import time

    t0 = time.perf_counter()
    assert_rejected(shot, tmp_path, capsys, "would compose more than")
    assert time.perf_counter() - t0 < 60
