"""Read a shot (a USD stage following qcusd's schema) into plain values.

``read_shot(path)`` opens the stage and returns a :class:`Shot`: the plate, its camera, the
proxies, lights, shadow models, materials, the CG objects, render settings and frame range,
plus every problem found on the way (``Shot.problems``). ``open_shot`` does the same but
raises :class:`~qcusd.exceptions.ShotError` on the first problem, for the commands that render.

Only :mod:`qcusd.schema` spells ``qc:`` attribute names; this module uses its accessors.
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass, field

import numpy as np

from . import schema as qc
from .exceptions import ImageError, ShotError
from .frames import FrameRange, frame_label
from .domains import qc_domain, usd_domain
from .limits import MAX_FRAMES, MAX_INDEXED_LIGHTS, MAX_PRIMS, MAX_TIME_CODE
from .imageio import DEPTH_CHANNELS, image_info, read_channel, read_image, read_matte
from .problems import Problems
from .usdgeom import gprim_params, mesh_geometry, mesh_triangles, plate_camera, transform_normals, \
    transform_points, vertex_normals, world_matrix
from .values import (Camera, CGMesh, LightSpec, MaterialSpec, ProxySpec, Receives, RenderSettings,
                     ShadowModelSpec)

from pxr import Ar, Gf, Sdf, Tf, Usd, UsdGeom, UsdLux, UsdShade  # noqa: E402  (after qcusd registers schemas)

DISTANT_TYPES = ("DistantLight",)
MAX_DEPTH = 1e10  # a decoded depth beyond this (world units) is no data
SPHERE_TYPES = ("SphereLight",)
DOME_TYPES = ("DomeLight", "DomeLight_1")


@dataclass
class Plate:
    """The photograph: resolved file (per frame when ``qc:file`` is time-sampled)."""

    prim: str
    path: str
    width: int
    height: int
    color_space: str = qc.COLOR_SPACE_ENCODED
    caustic_free_path: str | None = None
    files_by_time: dict[float, str] = field(default_factory=dict)
    caustic_light_index: int = 0  # the light index of qc:causticLight (Ch. 17); L0 when unset
    #: an absolute path with frame tokens (``####``, ``<F>``, ``<F4>``) when qc:file is a sequence
    pattern: str | None = None

    FRAME_TOKENS = re.compile(r"#+|<F(\d{0,9})>")
    MAX_TOKEN_WIDTH = 32  # a frame number padded wider than this is no file name anyone means

    @staticmethod
    def has_frame_tokens(path: str) -> bool:
        return bool(Plate.FRAME_TOKENS.search(path or ""))

    @staticmethod
    def expand_frame(path: str, time: float) -> str:
        """``path`` with every ``####`` (zero-padded to the number of #), ``<F>`` (unpadded) and
        ``<F4>`` (padded to 4) replaced by the frame ``time`` (3 decimals if not integral)."""
        def sub(m: re.Match) -> str:
            width = len(m.group(0)) if m.group(0).startswith("#") else int(m.group(1) or 0)
            if width > Plate.MAX_TOKEN_WIDTH:
                raise ShotError(f"{path[:80]!r}: a frame token {m.group(0)[:40]!r} of width {width} (expected at most "
                                f"{Plate.MAX_TOKEN_WIDTH} digits)")
            if float(time).is_integer():
                return f"{int(time):0{width}d}"
            return f"{time:0{width + 4 if width else 0}.3f}"
        return Plate.FRAME_TOKENS.sub(sub, path)

    def file_at(self, time: float) -> str:
        if self.pattern:
            return self.expand_frame(self.pattern, time)
        if not self.files_by_time:
            return self.path
        keys = sorted(self.files_by_time)
        held = [k for k in keys if k <= time]  # held (step) interpolation, like USD's for assets
        return self.files_by_time[held[-1] if held else keys[0]]

    def files_at(self, times) -> list[str]:
        """The distinct files that the frames ``times`` read, in order (a plate that is one
        file, or a long range of held time samples, without walking every frame)."""
        if not self.pattern and not self.files_by_time:
            return [self.path]
        if not self.pattern and len(times) > MAX_FRAMES:
            return list(dict.fromkeys(self.files_by_time.values()))
        return list(dict.fromkeys(self.file_at(t) for t in times))

    def pixels(self, time: float) -> np.ndarray:
        """The plate at ``time`` as (H, W, 3) float32 encoded values; ImageError naming the file
        and the count when some are NaN or inf (a band of them in an EXR plate)."""
        return read_plate(self.file_at(time))


def read_plate(path: str) -> np.ndarray:
    """A plate file as (H, W, 3) float32; ImageError naming the file (and the count of bad
    pixels when some are NaN or inf)."""
    rgb = read_image(path, channels=3)
    bad = int(np.count_nonzero(~np.all(np.isfinite(rgb), axis=-1)))
    if bad:
        raise ImageError(f"{path}: {bad} NaN/inf pixels (expected finite plate colours)")
    return rgb


@dataclass
class CGObject:
    """A prim with QcInsertAPI and the meshes under it."""

    prim: str
    mesh_prims: list[str]
    casts_shadows: bool = True
    reflected: bool = True
    refracted: bool = True


@dataclass
class Shot:
    """Everything a frame needs, read from one stage; the stage itself stays with the shot for
    time-dependent reads (``cg_meshes(time)``)."""

    path: str
    name: str
    plate: Plate | None
    camera: Camera | None
    proxies: list[ProxySpec]
    lights: list[LightSpec]
    shadow_models: list[ShadowModelSpec]
    materials: list[MaterialSpec]
    objects: list[CGObject]
    settings: RenderSettings
    frames: FrameRange
    problems: Problems
    stage: Usd.Stage | None = field(default=None, repr=False)
    material_of_mesh: dict[str, int] = field(default_factory=dict)
    #: prims of the camera, proxies and lights whose transform or attributes are time-sampled
    animated: list[str] = field(default_factory=list)
    #: the time code the camera, proxies, lights, shadow models and materials were read at
    time: float = 1.0
    #: the properties the first read found of the wrong type or outside their domain (it checks
    #: every time sample once per shot; a read at another time reuses this instead)
    checked: frozenset | None = field(default=None, repr=False)

    def read_at(self, time: float) -> "Shot":
        """The shot read at ``time`` with every problem collected (``qcusd check``); the shot
        itself when nothing is animated."""
        if not self.animated or float(time) == self.time or self.stage is None:
            return self
        return _Reader(self.stage, self.path, time=float(time), checked=self.checked).read()

    def at(self, time: float) -> "Shot":
        """The shot with its camera, proxies and lights (and everything else) read at ``time``;
        the shot itself when none of them is animated. Raises ShotError on the first problem at
        that time (a NaN transform on one frame, a missing mask of a sequence)."""
        shot = self.read_at(time)
        if shot is not self:
            shot.problems.raise_first(f"at frame {float(time):g}")
        return shot

    @property
    def indexed_lights(self) -> list[LightSpec]:
        """Lights that cast distinct shadows (L0…Ln−1), in index order."""
        return sorted((l for l in self.lights if l.kind != "dome" and l.index >= 0), key=lambda l: l.index)

    @property
    def dome(self) -> LightSpec | None:
        return next((l for l in self.lights if l.kind == "dome"), None)

    def time_code(self, time: float) -> Usd.TimeCode:
        # Always a numeric time code: it returns held/interpolated time samples and, where an
        # attribute has none, its default (Usd.TimeCode.Default() would ignore time samples).
        return Usd.TimeCode(time)

    def cg_meshes(self, time: float) -> list[CGMesh]:
        """The CG object's triangulated world-space meshes at ``time`` (visible ones only)."""
        tc = self.time_code(time)
        out = []
        for obj in self.objects:
            for path in obj.mesh_prims:
                prim = self.stage.GetPrimAtPath(path)
                if UsdGeom.Imageable(prim).ComputeVisibility(tc) == UsdGeom.Tokens.invisible:
                    continue
                points, faces, normals = mesh_geometry(prim, tc)
                if len(faces) == 0:
                    continue
                m = world_matrix(prim, tc)
                wp = transform_points(m, points)
                if normals is None:
                    wn = vertex_normals(wp, faces)
                else:
                    wn = transform_normals(m, normals).astype(np.float32)
                out.append(CGMesh(path, wp.astype(np.float32), faces, wn, self.material_of_mesh.get(path, -1),
                                  obj.casts_shadows, obj.reflected, obj.refracted))
        return out

    def frame_name(self, time: float) -> str:
        return f"{self.name}.{frame_label(time)}"


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def open_shot(path: str) -> Shot:
    """Read a shot and raise ShotError naming the first problem, if there is any."""
    shot = read_shot(path)
    shot.problems.raise_first()
    return shot


def open_stage(path: str) -> Usd.Stage:
    """The shot's USD stage; ShotError naming the file (and USD's reason) when it cannot open."""
    if not os.path.isfile(path):
        raise ShotError(f"{path}: no such file (expected a USD shot)")
    layers = _layer_files(path)  # held open until the stage has them
    _check_composed_size(layers, path)
    try:
        stage = Usd.Stage.Open(path)
    except Tf.ErrorException as exc:
        try:
            reason = _usd_error_reason(str(exc))
        except UnicodeDecodeError:  # USD quotes the offending bytes in its message
            reason = "USD's parser rejected it and quoted bytes that are not UTF-8: the file is not valid text"
        raise ShotError(f"{path}: cannot open as a USD stage ({reason})") from None
    except UnicodeDecodeError:
        raise ShotError(f"{path}: cannot open as a USD stage (not valid UTF-8 text)") from None
    if stage is None:
        raise ShotError(f"{path}: cannot open as a USD stage")
    return stage


_MAX_LAYERS = 10_000


def _text_layer_problem(path: str) -> str | None:
    """A text .usda with a NUL byte is no text (USD's parser would take what precedes it)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if data.startswith(b"#usda") and b"\0" in data:
        offset = data.index(b"\0")
        return f"has a NUL byte at offset {offset} (expected USD text)"
    return None


#: what qcusd does with a binary layer, done first in a child process (see _crate_layer_problem):
#: every field and time sample, its composition arcs, and the stage it makes with every value
_CRATE_PROBE = """
import sys
from pxr import Sdf, Tf, Usd
try:
    layer = Sdf.Layer.FindOrOpen(sys.argv[1])
    if layer is not None:
        def visit(path):
            spec = layer.GetObjectAtPath(path)
            for key in spec.ListInfoKeys() if spec else ():
                spec.GetInfo(key)
            for t in (layer.ListTimeSamplesForPath(path) if path.IsPropertyPath() else ()):
                layer.QueryTimeSample(path, t)
        layer.Traverse(Sdf.Path.absoluteRootPath, visit)
        layer.GetCompositionAssetDependencies()
        stage = Usd.Stage.Open(layer)
        for prim in stage.Traverse():
            for prop in prim.GetAuthoredProperties():
                prop.GetPropertyStack(Usd.TimeCode.Default())
                if isinstance(prop, Usd.Attribute):
                    prop.Get()
                    for t in prop.GetTimeSamples():
                        prop.Get(t)
except Exception:
    pass  # errors USD raises are the parent's to report; only a crash matters here
"""


def _crate_layer_problem(path: str) -> str | None:
    """A binary (crate) layer read once in a child process: USD's C++ crate reader aborts the
    whole process on some corrupt files (SIGABRT, and a crash report in $TMPDIR), which no
    Python code can catch. The child's own temporary folder is removed with it."""
    import signal
    import subprocess
    import sys
    import tempfile

    try:
        with open(path, "rb") as f:
            if f.read(8) != b"PXR-USDC":
                return None
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    with tempfile.TemporaryDirectory(prefix="qcusd-crate-") as tmp:
        env = dict(os.environ, TMPDIR=tmp)
        try:
            proc = subprocess.run([sys.executable, "-c", _CRATE_PROBE, path], env=env, capture_output=True,
                                  timeout=600)
        except subprocess.TimeoutExpired:
            return "took over 600 s to read (expected a USD layer)"
    if proc.returncode < 0:
        name = signal.Signals(-proc.returncode).name
        return f"is a corrupt binary layer: USD's crate reader crashed on it ({name}; expected an intact .usdc)"
    return None


def _layer_files(path: str) -> list:
    """Every layer the shot's composition reaches (sublayers, references, payloads), opened one
    by one after checking that each is a regular file: a FIFO or a device named as a sublayer
    would otherwise block USD's reader for ever. ShotError naming the layer and the asset path."""
    held, seen = [], set()
    todo = [(os.path.abspath(path), None, None)]
    while todo:
        file, parent, asset = todo.pop()
        real = os.path.realpath(file)
        if real in seen:
            continue  # a cycle (USD reports it) or a shared layer
        seen.add(real)
        if len(seen) > _MAX_LAYERS:
            raise ShotError(f"{path}: more than {_MAX_LAYERS} layers in its composition (expected fewer)")
        where = path if parent is None else f"{parent}: @{asset}@"
        package, packaged = Ar.SplitPackageRelativePathOuter(file)
        if packaged:  # ok.usdz[inner.usda]: the package is the file; its inner layer is walked too
            real = os.path.realpath(package)
        if _virtual_file(real):
            raise ShotError(f"{where}: {real} is under {_virtual_file(real)} (expected a USD layer on a real "
                            "filesystem; kernel files there can block a reader for ever)")
        try:
            st = os.stat(real)
        except OSError:
            continue  # missing: USD says so when it composes
        if not stat.S_ISREG(st.st_mode):
            raise ShotError(f"{where}: {real} is not a regular file (expected a USD layer; a pipe or device "
                            "would block the reader)")
        problem = None if packaged else (_text_layer_problem(real) or _crate_layer_problem(real))
        if problem:
            raise ShotError(f"{where}: {real} {problem}")
        try:
            layer = Sdf.Layer.FindOrOpen(file if packaged else real)
        except Tf.ErrorException:
            continue  # USD reports the parse error when the stage opens
        except UnicodeDecodeError:
            raise ShotError(f"{where}: cannot open as a USD layer (not valid UTF-8 text)") from None
        if layer is None:
            continue
        held.append(layer)
        deps = list(layer.GetCompositionAssetDependencies())
        for clip_set in _clip_assets(layer):  # value clips: layers USD opens too
            deps.append(clip_set)
        for dep in deps:
            if not dep:
                continue
            target = dep
            if dep.startswith("`") and dep.endswith("`"):  # an expression: what USD will open
                result = Sdf.VariableExpression(dep).Evaluate(dict(layer.expressionVariables))
                if result.errors or not isinstance(result.value, str) or not result.value:
                    continue  # USD reports it
                target = result.value
            todo.append((layer.ComputeAbsolutePath(target), real, dep))
    return held


def _check_composed_size(layers: list, path: str) -> None:
    """ShotError when the stage would compose more than MAX_PRIMS prims: an upper bound from the
    layer graph (each layer's prim specs, plus for every sublayer, reference and payload the
    bound of what it brings), worked out before USD composes anything — a few small files that
    reference each other tenfold per level would otherwise take all memory first."""
    by_path = {os.path.realpath(l.realPath): l for l in layers if l.realPath}
    arcs: dict[str, tuple[int, list[str]]] = {}
    for real, layer in by_path.items():
        count, targets = 0, []

        def visit(p, layer=layer, targets=targets):
            nonlocal count
            if not p.IsPrimPath():
                return
            count += 1
            spec = layer.GetPrimAtPath(p)
            for items in (spec.referenceList.GetAddedOrExplicitItems(), spec.payloadList.GetAddedOrExplicitItems()):
                for arc in items:
                    asset = arc.assetPath
                    targets.append(os.path.realpath(layer.ComputeAbsolutePath(asset)) if asset else real)

        layer.Traverse(Sdf.Path.absoluteRootPath, visit)
        targets += [os.path.realpath(layer.ComputeAbsolutePath(s)) for s in layer.subLayerPaths if s]
        arcs[real] = (count, targets)
    sizes: dict[str, int] = {}

    def size(real: str, depth: int = 0) -> int:
        if real in sizes:
            return sizes[real]
        if real not in arcs or depth > 256:
            return 0
        sizes[real] = 0  # a cycle adds nothing (USD refuses it)
        count, targets = arcs[real]
        total = count
        for t in targets:
            total += count if t == real else size(t, depth + 1)  # an internal arc: at most the layer
            if total > MAX_PRIMS:
                break
        sizes[real] = min(total, MAX_PRIMS + 1)
        return sizes[real]

    root = os.path.realpath(path)
    if size(root) > MAX_PRIMS:
        raise ShotError(f"{path}: its layers would compose more than {MAX_PRIMS} prims (sublayers, references "
                        f"and payloads multiplied out; expected a shot of at most {MAX_PRIMS})")


def _virtual_file(path: str) -> str | None:
    """/proc, /sys or /dev when ``path`` lies there (files that may block any reader)."""
    for root in ("/proc", "/sys", "/dev"):
        if path == root or path.startswith(root + os.sep):
            return root
    return None


def _clip_assets(layer) -> list[str]:
    """The asset paths of every prim's value clips (assetPaths, manifestAssetPath) in a layer."""
    out = []

    def visit(path):
        if not path.IsPrimPath():
            return
        spec = layer.GetPrimAtPath(path)
        clips = spec.GetInfo("clips") if spec and spec.HasInfo("clips") else None
        for clip_set in (clips or {}).values():
            if not isinstance(clip_set, dict):
                continue
            for key in ("assetPaths", "manifestAssetPath"):
                value = clip_set.get(key)
                for a in (value if isinstance(value, (list, tuple)) else [value]):
                    p = getattr(a, "path", None)
                    if p:
                        out.append(p)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    return out


def read_shot(path: str) -> Shot:
    """Read a shot, collecting every problem instead of stopping at the first."""
    return _Reader(open_stage(path), path).read()


class _Reader:
    def __init__(self, stage: Usd.Stage, path: str, *, time: float | None = None,
                 checked: frozenset | None = None):
        self.stage = stage
        self.path = path
        self.problems = Problems()
        self.frames = _frames(stage, path, self.problems)
        self.time = float(self.frames[0] if time is None else time)
        self.tc = Usd.TimeCode(self.time)  # numeric: time samples count even without a range
        self.animated: list[str] = []
        self.width = self.height = 0
        self.bad_attrs: set = set(checked or ())  # properties of the wrong type or outside their domain
        self.checked = checked  # set: the shot's first read already checked every time sample

    # -- helpers --------------------------------------------------------------------------

    def _asset(self, attr, prim, time=None) -> str | None:
        """Resolved path of an asset attribute, or None (with a problem when authored but bad)."""
        if not attr or not attr.HasAuthoredValue() or attr.GetPath() in self.bad_attrs:
            return None
        value = attr.Get(self.tc if time is None else time)
        if value is None:
            return None
        if not value.path:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              "an empty asset path @@ (expected a file, relative to the layer that authors it)")
            return None
        resolved = value.resolvedPath
        if not resolved or not os.path.isfile(resolved):
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"cannot resolve @{value.path}@ (expected an existing file, relative to "
                              "the layer that authors it)")
            return None
        return resolved

    def _image(self, attr, prim, *, what: str) -> np.ndarray | None:
        """A single-channel plate-sized image from an asset attribute (mask, shadow mask, region)."""
        path = self._asset(attr, prim)
        if path is None:
            return None
        try:
            info = image_info(path)
        except ImageError as exc:
            self.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a {what} image)")
            return None
        if self.width and (info.width, info.height) != (self.width, self.height):
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"{os.path.basename(path)} is {info.width}x{info.height} "
                              f"(expected the plate's {self.width}x{self.height})")
            return None
        try:
            matte = read_matte(path)
        except ImageError as exc:
            self.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a {what} image)")
            return None
        bad = int(np.count_nonzero(~np.isfinite(matte)))
        if bad:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"{bad} NaN/inf pixels in {os.path.basename(path)} (expected a finite {what} image)")
            return None
        if not np.any(matte > 0) and self.time == self.frames[0]:
            self.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {os.path.basename(path)} is zero "
                               f"everywhere (an empty {what}: it selects no pixel)")
        return matte

    def _authored(self, attr):
        """An authored attribute's value at the shot's time; None when it is not authored or was
        reported as of the wrong type or outside its domain (never a value of the wrong kind)."""
        if not attr or not attr.HasAuthoredValue() or attr.GetPath() in self.bad_attrs:
            return None
        return attr.Get(self.tc)

    def _has_bad_attrs(self, prim) -> bool:
        """Whether one of the prim's attributes was reported as of the wrong type or outside
        its domain (its geometry is then not built from it)."""
        return any(a.GetPath() in self.bad_attrs for a in prim.GetAuthoredAttributes())

    def _targets(self, rel, prim, *, expect: str) -> list[Usd.Prim]:
        if not rel:
            return []
        out = []
        for target in rel.GetForwardedTargets():
            tp = self.stage.GetPrimAtPath(target.GetPrimPath())
            if not tp:
                self.problems.add(prim.GetPath(), rel.GetName(),
                                  f"target <{target}> does not exist (expected {expect})")
                continue
            out.append(tp)
        return out

    def _value(self, attr, default=None):
        """An attribute's value at the shot's time, or ``default`` when it is missing or has the
        wrong type (that problem is reported once, by ``_check_properties``)."""
        if not attr:
            return default
        if attr.GetPath() in self.bad_attrs:
            return default
        v = attr.Get(self.tc)
        return default if v is None else v

    # -- the whole shot -------------------------------------------------------------------

    def _note_animated(self, prim, what: str) -> None:
        """Record a camera, proxy, light, shadow model or material whose world transform (its
        own or an ancestor's xformOps) or any attribute is time-sampled: each frame then reads
        the shot at its own time (``Shot.at``), and the G-buffer and BVH are rebuilt on the
        frames where the camera, proxies or lights change."""
        if len(self.frames) < 2 or not _might_vary(prim) or str(prim.GetPath()) in self.animated:
            return
        self.animated.append(str(prim.GetPath()))
        if self.time == self.frames[0]:
            rebuilt = "; the G-buffer and proxy BVH are rebuilt on the frames where it changes" \
                if what in ("plate camera", "proxy", "light") else ""
            self.problems.note(f"<{prim.GetPath()}>: the {what} is animated (re-read per frame{rebuilt})")

    def read(self) -> Shot:
        prims = []
        for p in self.stage.Traverse():
            prims.append(p)
            if len(prims) > MAX_PRIMS:
                self.problems.add(self.path, None, f"more than {MAX_PRIMS} prims (expected a shot of at most "
                                                   f"{MAX_PRIMS}: plate, camera, proxies, lights and CG objects)")
                prims = prims[:0]
                break
        if self.checked is None:  # time-independent (every sample): once per shot, not per frame
            self._check_stage_metadata()
            self._check_properties(prims)
        plate = self._read_plate(prims)
        camera = self._read_camera(plate)
        shadow_model_prims = [p for p in prims if qc.ShadowModel(p)]
        sm_index = {str(p.GetPath()): i for i, p in enumerate(shadow_model_prims)}
        lights = self._read_lights(prims)
        shadow_models = [self._read_shadow_model(p, lights) for p in shadow_model_prims]
        used = {i for m in shadow_models for i in m.light_indices}
        for light in lights:
            if light.kind != "dome" and light.index >= 0 and light.index not in used and self.time == self.frames[0]:
                self.problems.note(f"<{light.path}>: in no QcShadowModel's qc:lights, so its new shadows change "
                                   "nothing (add it to a model's qc:lights and sample its 2^n colours: qcusd sample)")
        proxies = self._read_proxies(prims, camera, sm_index)
        materials, objects, mat_of_mesh = self._read_objects(prims, sm_index)
        settings = self._read_settings(prims)
        name = os.path.splitext(os.path.basename(self.path))[0]
        if name == "shot":  # shots/<name>/shot.usda -> <name>
            name = os.path.basename(os.path.dirname(os.path.abspath(self.path))) or name
        return Shot(self.path, name, plate, camera, proxies, lights, shadow_models, materials, objects,
                    settings, self.frames, self.problems, self.stage, mat_of_mesh, self.animated, self.time,
                    frozenset(self.bad_attrs))

    # -- stage metadata -----------------------------------------------------------------------

    def _check_stage_metadata(self) -> None:
        """upAxis, metersPerUnit and the time-code rates: what USD itself would take on trust."""
        axis = UsdGeom.GetStageUpAxis(self.stage)
        if axis not in (UsdGeom.Tokens.y, UsdGeom.Tokens.z):
            self.problems.add(self.path, None, f"upAxis {str(axis)!r} (expected \"Y\" or \"Z\")")
        values = (("metersPerUnit", UsdGeom.GetStageMetersPerUnit(self.stage)),
                  ("timeCodesPerSecond", self.stage.GetTimeCodesPerSecond()),
                  ("framesPerSecond", self.stage.GetFramesPerSecond()))
        for name, value in values:
            if not (math.isfinite(value) and value > 0):
                self.problems.add(self.path, None, f"{name} = {value:g} (expected a finite number > 0)")

    # -- property names and types -----------------------------------------------------------

    def _check_properties(self, prims) -> None:
        known = qc.known_qc_attribute_names()
        for prim in prims:
            defined = prim.GetPrimDefinition()
            for prop in prim.GetAuthoredProperties():
                name = prop.GetName()
                if not name.startswith(qc.NAMESPACE_PREFIX):
                    continue
                if name not in known:
                    close = qc.closest_known_name(name)
                    hint = f"; did you mean {close}?" if close else ""
                    self.problems.add(prim.GetPath(), name, f"unknown qcusd attribute{hint}")
                    continue
                attr_def = defined.GetAttributeDefinition(name) if defined else None
                rel_def = defined.GetRelationshipDefinition(name) if defined else None
                if not attr_def and not rel_def:
                    owner = _owning_schema(name)
                    self.problems.add(prim.GetPath(), name,
                                      f"authored but the prim has no {owner} (expected "
                                      f"{'the API applied' if owner.endswith('API') else 'a prim of that type'})")
                    continue
                if isinstance(prop, Usd.Attribute):
                    if rel_def:
                        self.problems.add(prim.GetPath(), name, "is an attribute (expected a relationship)")
                        continue
                    # The composed type is the schema's; what the layers author may differ.
                    for spec in prop.GetPropertyStack(Usd.TimeCode.Default()):
                        authored = getattr(spec, "typeName", None)
                        if authored is not None and authored != attr_def.GetTypeName():
                            self.bad_attrs.add(prop.GetPath())
                            self.problems.add(prim.GetPath(), name,
                                              f"has type {authored} (expected {attr_def.GetTypeName()})")
                            break
                elif isinstance(prop, Usd.Relationship) and attr_def:
                    self.problems.add(prim.GetPath(), name,
                                      f"is a relationship (expected {attr_def.GetTypeName()})")
            self._check_domains(prim, defined)

    def _check_domains(self, prim, defined) -> None:
        """Every authored attribute the prim's schema defines: of its type, its tokens among the
        allowed ones, and every numeric value qcusd reads (default and every time sample) inside
        its declared domain (:mod:`qcusd.domains`); its xform ops evaluable."""
        type_name = prim.GetTypeName()
        for attr in prim.GetAuthoredAttributes():
            name = attr.GetName()
            if attr.GetPath() in self.bad_attrs:
                continue
            attr_def = defined.GetAttributeDefinition(name) if defined else None
            if attr_def and not name.startswith(qc.NAMESPACE_PREFIX):  # qc: ones: _check_properties
                authored = next((spec.typeName for spec in attr.GetPropertyStack(Usd.TimeCode.Default())
                                 if getattr(spec, "typeName", None) is not None), None)
                if authored is not None and authored != attr_def.GetTypeName():
                    self.bad_attrs.add(attr.GetPath())
                    self.problems.add(prim.GetPath(), name,
                                      f"has type {authored} (expected {attr_def.GetTypeName()})")
                    continue
            try:
                times = [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in attr.GetTimeSamples()]
            except Tf.ErrorException as exc:  # e.g. a value clip's manifest that does not parse
                self.bad_attrs.add(attr.GetPath())
                self.problems.add(prim.GetPath(), name, f"its time samples cannot be read "
                                                        f"({_usd_error_reason(_tf_text(exc))})")
                continue
            allowed = attr_def.GetMetadata("allowedTokens") if attr_def else None
            if allowed:
                for tc in times:
                    value = attr.Get(tc)
                    values = [value] if isinstance(value, str) else list(value or [])
                    bad = [v for v in values if v not in allowed]
                    if bad:
                        when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
                        self.bad_attrs.add(attr.GetPath())
                        self.problems.add(prim.GetPath(), name, f"{bad[0]!r}{when} (expected one of "
                                                                f"{', '.join(allowed)})")
                        break
                continue
            domain = qc_domain(name) if name.startswith(qc.NAMESPACE_PREFIX) else usd_domain(type_name, name)
            if domain is None:
                continue
            for tc in times:
                value = _numeric(attr, tc)
                if value is None:
                    continue
                if not domain.contains(value):
                    bad = domain.first_outside(value) if isinstance(value, np.ndarray) else value
                    when = "" if tc.IsDefault() else f" at time {tc.GetValue():g}"
                    self.bad_attrs.add(attr.GetPath())
                    self.problems.add(prim.GetPath(), name,
                                      f"{bad}{when} is outside its domain (expected {domain.text})")
                    break
        if prim.IsA(UsdGeom.Xformable):
            self._check_xform_ops(prim)

    def _check_xform_ops(self, prim) -> None:
        """The prim's xformOpOrder names ops USD can evaluate, at every time sample (a token
        where a vector belongs, a garbage op name): a problem, never a traceback later."""
        xf = UsdGeom.Xformable(prim)
        order = xf.GetXformOpOrderAttr()
        if order.GetPath() in self.bad_attrs:
            return
        for name in order.Get() or []:
            base = name[len("!invert!"):] if name.startswith("!invert!") else name
            if base != "!resetXformStack!" and not prim.GetAttribute(base):
                self.bad_attrs.add(order.GetPath())
                self.problems.add(prim.GetPath(), order.GetName(),
                                  f"names {name!r}, which the prim does not have (expected the prim's own xform "
                                  "ops, e.g. xformOp:translate)")
                return
        try:
            ops = xf.GetOrderedXformOps()
            for op in ops:
                op_attr = op.GetAttr()
                for t in [Usd.TimeCode.Default()] + [Usd.TimeCode(t) for t in op_attr.GetTimeSamples()]:
                    op.GetOpTransform(t)
        except Tf.ErrorException as exc:
            self.bad_attrs.add(order.GetPath())
            self.problems.add(prim.GetPath(), order.GetName(),
                              f"names xform ops USD cannot evaluate ({_usd_error_reason(_tf_text(exc))}; "
                              "expected ops such as xformOp:translate of their own types)")

    # -- plate and camera -------------------------------------------------------------------

    def _read_plate(self, prims) -> Plate | None:
        plates = [p for p in prims if qc.Plate(p)]
        if not plates:
            self.problems.add(self.path, None, "no QcPlate prim (expected one, with qc:file)")
            return None
        if len(plates) > 1:
            self.problems.add(plates[1].GetPath(), None,
                              f"a second QcPlate (expected one; <{plates[0].GetPath()}> is used)")
        prim = plates[0]
        sch = qc.Plate(prim)
        attr = sch.GetFileAttr()
        files: dict[float, str] = {}
        pattern = None
        samples = attr.GetTimeSamples() if attr and attr.GetPath() not in self.bad_attrs else []
        if samples:
            for t in samples:
                resolved = self._asset(attr, prim, Usd.TimeCode(t))
                if resolved:
                    files[float(t)] = resolved
            path = files[min(files)] if files else None
        else:
            value = self._authored(attr)
            if value is not None and Plate.has_frame_tokens(value.path):
                # a plate sequence (plate.####.png, plate.<F4>.png): one file per frame, relative
                # to the layer that authors qc:file
                pattern = attr.GetPropertyStack(Usd.TimeCode.Default())[0].layer.ComputeAbsolutePath(value.path)
                # a range too long for one batch: the frames a render names are checked then
                wanted = self.frames if len(self.frames) <= MAX_FRAMES else self.frames[:1]
                missing = []
                try:
                    for t in wanted:
                        f = Plate.expand_frame(pattern, t)
                        if os.path.isfile(f):
                            files[t] = f
                        else:
                            missing.append((t, f))
                except ShotError as exc:
                    self.problems.add(prim.GetPath(), attr.GetName(), str(exc))
                    wanted, missing = (), []
                if missing:  # once, with the count: a sequence of thousands missing is one problem
                    t, f = missing[0]
                    more = (f" and {len(missing) - 1} other frames' files do not exist" if len(missing) > 1
                            else " does not exist")
                    self.problems.add(prim.GetPath(), attr.GetName(),
                                      f"frame {t:g}: {os.path.basename(f)}{more} (expected one "
                                      f"file per frame of the sequence @{value.path}@)")
                path = files[min(files)] if wanted and len(files) == len(wanted) else None
            else:
                path = self._asset(attr, prim)
            if path is None and not (attr and attr.HasAuthoredValue()):
                self.problems.add(prim.GetPath(), qc.Tokens.qcFile,
                                  "not authored (expected the plate image file)")
        if path is None:
            return None
        try:
            info = image_info(path)
        except ImageError as exc:
            self.problems.add(prim.GetPath(), attr.GetName(), f"{exc} (expected a readable image)")
            return None
        self.width, self.height = info.width, info.height
        if self.time == self.frames[0]:
            name = os.path.basename(path)
            if len(info.channels) < 3:
                self.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {name} has {len(info.channels)} channel"
                                   f"{'s' if len(info.channels) != 1 else ''} {info.channels}: read as a gray plate "
                                   "(its first channel repeated into R, G and B)")
            if info.format in ("uint16", "int16", "uint", "int", "uint32", "int32"):
                bits = 16 if "16" in info.format else 32
                self.problems.note(f"<{prim.GetPath()}>.{attr.GetName()}: {name} is {bits}-bit: its values are read "
                                   f"as encoded colours in [0, 1] (value / {2 ** bits - 1}), like an 8-bit plate's")
        for t, f in files.items():
            try:
                fi = image_info(f)
            except ImageError as exc:
                self.problems.add(prim.GetPath(), attr.GetName(), f"at time {t:g}: {exc}")
                continue
            if (fi.width, fi.height) != (info.width, info.height):
                self.problems.add(prim.GetPath(), attr.GetName(),
                                  f"at time {t:g}: {os.path.basename(f)} is {fi.width}x{fi.height} "
                                  f"(expected {info.width}x{info.height} like the first frame)")
        color_space = str(self._value(sch.GetColorSpaceAttr(), qc.COLOR_SPACE_ENCODED))
        if color_space not in qc.COLOR_SPACES:
            self.problems.add(prim.GetPath(), sch.GetColorSpaceAttr().GetName(),
                              f"{color_space!r} (expected one of {', '.join(qc.COLOR_SPACES)})")
        caustic_free = self._asset(sch.GetCausticFreeFileAttr(), prim)
        if caustic_free is not None:
            attr_name = sch.GetCausticFreeFileAttr().GetName()
            try:
                cf = image_info(caustic_free)
            except ImageError as exc:
                self.problems.add(prim.GetPath(), attr_name, f"{exc} (expected the caustic-free plate image)")
                caustic_free = None
            else:
                if (cf.width, cf.height) != (info.width, info.height):
                    self.problems.add(prim.GetPath(), attr_name,
                                      f"{os.path.basename(caustic_free)} is {cf.width}x{cf.height} "
                                      f"(expected the plate's {info.width}x{info.height})")
                    caustic_free = None
        caustic_index = 0
        for light in self._targets(sch.GetCausticLightRel(), prim, expect="a light with QcLightAPI")[:1]:
            index_attr = qc.LightAPI(light).GetIndexAttr() if qc.LightAPI(light) else None
            if not index_attr or not index_attr.HasAuthoredValue():
                self.problems.add(prim.GetPath(), sch.GetCausticLightRel().GetName(),
                                  f"target <{light.GetPath()}> has no {qc.Tokens.qcLightIndex} (expected "
                                  "a light with QcLightAPI that casts shadows)")
            else:
                caustic_index = int(self._authored(index_attr) or 0)
        return Plate(str(prim.GetPath()), path, info.width, info.height, color_space, caustic_free, files,
                     caustic_index, pattern)

    def _read_camera(self, plate: Plate | None) -> Camera | None:
        if plate is None:
            return None
        prim = self.stage.GetPrimAtPath(plate.prim)
        rel = qc.Plate(prim).GetCameraRel()
        targets = self._targets(rel, prim, expect="a UsdGeom.Camera")
        if not targets:
            return plate_camera(None, plate.width, plate.height, self.tc)
        cam = targets[0]
        if self._has_bad_attrs(cam):  # reported already; projecting with it would divide by 0
            return plate_camera(None, plate.width, plate.height, self.tc)
        if not cam.IsA(UsdGeom.Camera):
            self.problems.add(prim.GetPath(), rel.GetName(),
                              f"target <{cam.GetPath()}> is a {cam.GetTypeName() or 'typeless prim'} "
                              "(expected a UsdGeom.Camera)")
            return plate_camera(None, plate.width, plate.height, self.tc)
        self._note_animated(cam, "plate camera")
        try:
            camera = plate_camera(cam, plate.width, plate.height, self.tc)
        except Tf.ErrorException:  # an ancestor's xform ops that USD cannot evaluate: reported
            return plate_camera(None, plate.width, plate.height, self.tc)
        if not (np.all(np.isfinite(camera.cam_to_world)) and np.isfinite(camera.fx) and camera.fx > 0
                and np.isfinite(camera.fy) and camera.fy > 0):
            self.problems.add(cam.GetPath(), None, "transform, focal length or apertures are not finite and "
                                                   "positive (expected a usable camera)")
            return plate_camera(None, plate.width, plate.height, self.tc)
        return camera

    # -- lights ------------------------------------------------------------------------------

    def _read_lights(self, prims) -> list[LightSpec]:
        lights: list[LightSpec] = []
        for prim in prims:
            type_name = prim.GetTypeName()
            if type_name not in DISTANT_TYPES + SPHERE_TYPES + DOME_TYPES:
                continue
            api = qc.LightAPI(prim)
            if not api:
                self.problems.note(f"<{prim.GetPath()}>: {type_name} without QcLightAPI is ignored "
                                   "(colours come from the plate)")
                continue
            m = world_matrix(prim, self.tc)
            if not np.all(np.isfinite(m)):
                self.problems.add(prim.GetPath(), None, "world transform has NaN/inf (expected a finite xform)")
                continue
            self._note_animated(prim, "light")
            spec = LightSpec(str(prim.GetPath()), "dome" if type_name in DOME_TYPES else
                             ("distant" if type_name in DISTANT_TYPES else "sphere"))
            spec.shadow_mask = self._image(api.GetShadowMaskAttr(), prim, what="shadow mask")
            spec.dropoff = bool(self._value(api.GetDropoffAttr(), False))
            form = str(self._value(api.GetDropoffFormAttr(), qc.DROPOFF_FORM_EXACT))
            if form not in qc.DROPOFF_FORMS:
                self.problems.add(prim.GetPath(), api.GetDropoffFormAttr().GetName(),
                                  f"{form!r} (expected one of {', '.join(qc.DROPOFF_FORMS)})")
                form = qc.DROPOFF_FORM_EXACT
            spec.dropoff_form = form
            ref_attr = api.GetDropoffReferenceAttr()
            if ref_attr and ref_attr.HasAuthoredValue():
                ref = np.asarray(self._value(ref_attr, (np.nan,) * 3), np.float64)
                if not np.all(np.isfinite(ref)):
                    self.problems.add(prim.GetPath(), ref_attr.GetName(),
                                      f"{ref.tolist()} (expected a finite world point)")
                else:
                    spec.dropoff_reference = ref
            if spec.kind == "dome":
                n = np.asarray(self._value(api.GetGroundNormalAttr(), (0, 1, 0)), dtype=np.float64)
                if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
                    self.problems.add(prim.GetPath(), api.GetGroundNormalAttr().GetName(),
                                      f"{tuple(n)} (expected a non-zero vector)")
                    n = np.array([0.0, 1.0, 0.0])
                spec.ground_normal = n / np.linalg.norm(n)
                lights.append(spec)
                continue
            index_attr = api.GetIndexAttr()
            if not index_attr or not index_attr.HasAuthoredValue():
                self.problems.add(prim.GetPath(), qc.Tokens.qcLightIndex,
                                  "not authored (expected the light's index L_i, 0…n−1)")
            else:
                value = self._value(index_attr, None)
                spec.index = int(value) if value is not None else -1
                if value is not None and not 0 <= spec.index < MAX_INDEXED_LIGHTS:
                    self.problems.add(prim.GetPath(), qc.Tokens.qcLightIndex,
                                      f"{value} (expected 0…{MAX_INDEXED_LIGHTS - 1}: at most {MAX_INDEXED_LIGHTS} "
                                      "lights cast distinct shadows, a shadow model holds 2^n colours)")
                    spec.index = -1
            z_axis = m[:3, 2] / np.linalg.norm(m[:3, 2])
            if spec.kind == "distant":
                spec.direction = z_axis  # UsdLux: the light emits along −Z, so +Z points to it
                angle_attr = UsdLux.DistantLight(prim).GetAngleAttr()
                spec.angle = float(self._value(angle_attr, 0.53))
                if not (math.isfinite(spec.angle) and 0.0 <= spec.angle < 180.0):
                    self.problems.add(prim.GetPath(), angle_attr.GetName(),
                                      f"{spec.angle} (expected an angular diameter in [0, 180) degrees)")
            else:
                light = UsdLux.SphereLight(prim)
                spec.position = m[:3, 3].copy()
                scale = float(np.cbrt(abs(np.linalg.det(m[:3, :3]))))
                spec.radius = float(self._value(light.GetRadiusAttr(), 0.5)) * scale
                if not (math.isfinite(spec.radius) and spec.radius >= 0.0):
                    self.problems.add(prim.GetPath(), light.GetRadiusAttr().GetName(),
                                      f"{spec.radius} (expected a radius ≥ 0)")
                spec.treat_as_point = bool(self._value(light.GetTreatAsPointAttr(), False))
                spec.axis = -z_axis
                if prim.HasAPI(UsdLux.ShapingAPI):
                    shaping = UsdLux.ShapingAPI(prim)
                    spec.cone_angle = float(self._value(shaping.GetShapingConeAngleAttr(), 90.0))
                    spec.cone_softness = float(self._value(shaping.GetShapingConeSoftnessAttr(), 0.0))
            lights.append(spec)
        indexed = sorted((l for l in lights if l.kind != "dome" and l.index >= 0), key=lambda l: l.index)
        seen: dict[int, str] = {}
        for l in indexed:
            if l.index in seen:
                self.problems.add(l.path, qc.Tokens.qcLightIndex,
                                  f"{l.index} is also <{seen[l.index]}>'s (expected unique indices)")
            seen.setdefault(l.index, l.path)
        expected = list(range(len(seen)))
        if sorted(seen) != expected and indexed:
            missing = sorted(set(range(max(seen) + 1)) - set(seen))
            first = next(l for l in indexed if l.index > len(seen) - 1 or l.index < 0) if missing else indexed[0]
            self.problems.add(first.path, qc.Tokens.qcLightIndex,
                              f"indices {sorted(seen)} have a gap at {missing} (expected 0…{len(seen) - 1})")
        domes = [l for l in lights if l.kind == "dome"]
        for extra in domes[1:]:
            self.problems.add(extra.path, None, f"a second DomeLight with QcLightAPI (expected one; "
                                                f"<{domes[0].path}> is the hemispherical light)")
        return lights

    # -- shadow models --------------------------------------------------------------------------

    def _read_shadow_model(self, prim, lights: list[LightSpec]) -> ShadowModelSpec:
        self._note_animated(prim, "shadow model")
        sch = qc.ShadowModel(prim)
        by_path = {l.path: l for l in lights}
        indices = []
        rel = sch.GetLightsRel()
        for target in self._targets(rel, prim, expect="a light with QcLightAPI"):
            light = by_path.get(str(target.GetPath()))
            if light is None or light.kind == "dome":
                self.problems.add(prim.GetPath(), rel.GetName(),
                                  f"target <{target.GetPath()}> is not a DistantLight/SphereLight with "
                                  "QcLightAPI (expected the lights L0…Ln−1; the DomeLight never belongs here)")
                continue
            indices.append(light.index)
        colors_attr = sch.GetColorsAttr()
        colors = np.asarray(self._value(colors_attr, []), dtype=np.float32).reshape(-1, 3)
        n = len(indices)
        if len(colors) != 2 ** n:
            self.problems.add(prim.GetPath(), colors_attr.GetName(),
                              f"has {len(colors)} colours for {n} light{'s' if n != 1 else ''} "
                              f"(expected 2^{n} = {2 ** n}, index Σ L_i·2^i)")
        elif not np.all(np.isfinite(colors)):
            self.problems.add(prim.GetPath(), colors_attr.GetName(), "has NaN/inf (expected finite colours)")
        elif np.any(colors[-1] <= 0):
            self.problems.add(prim.GetPath(), colors_attr.GetName(),
                              f"the all-lit colour {tuple(np.round(colors[-1], 4))} has a channel ≤ 0 "
                              "(expected > 0: F′ = S(C_1…1)⁻¹F divides by it, Ch. 12)")
        ambient_attr = sch.GetAmbientColorAttr()
        ambient_value = self._authored(ambient_attr)
        ambient = np.asarray(ambient_value, dtype=np.float32) if ambient_value is not None else None
        region = self._image(sch.GetRegionAttr(), prim, what="region mask")
        kernel_attr = sch.GetKernelAttr()
        if kernel_attr and kernel_attr.HasAuthoredValue() and kernel_attr.GetPath() not in self.bad_attrs:
            k = kernel_attr.Get(self.tc)
            if (k is None or int(k) < 1 or int(k) % 2 == 0) and self.time == self.frames[0]:
                # sampling metadata only (rendering does not use it): qcusd sample refuses it
                self.problems.note(f"<{prim.GetPath()}>.{kernel_attr.GetName()} = {k}: not an odd size ≥ 1 "
                                   "(qcusd sample needs --kernel to resample this model)")
        if ambient is None:
            self.problems.note(f"<{prim.GetPath()}>: no {qc.Tokens.qcAmbientColor}; the ambient pyramid uses the fully "
                               "shadowed colour F(0…0) instead of a contact colour (Ch. 12.5)")
        return ShadowModelSpec(str(prim.GetPath()), indices, colors, ambient, region)

    # -- proxies -----------------------------------------------------------------------------

    def _read_glass(self, prim, api, spec: ProxySpec) -> None:
        """qc:proxy:glass: a token of GLASS_MODELS; "solid" needs a closed proxy. Unset, the
        fallback (solid for closed proxies, shell otherwise) is resolved here, so the ProxySpec
        says what will be traced."""
        from .proxy import is_closed

        attr = api.GetGlassAttr()
        value = self._authored(attr)
        closed = is_closed(spec)
        if value is None:
            spec.glass = qc.GLASS_SOLID if closed else qc.GLASS_SHELL
            return
        value = str(value)
        if value not in qc.GLASS_MODELS:
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"{value!r} (expected one of {', '.join(qc.GLASS_MODELS)})")
            spec.glass = qc.GLASS_SHELL
        elif value == qc.GLASS_SOLID and not closed:
            what = "an open mesh" if spec.kind == "mesh" else f"a {spec.kind} proxy"
            self.problems.add(prim.GetPath(), attr.GetName(),
                              f"'solid' on {what} (expected a closed proxy: Sphere, Cube, Cylinder, Cone "
                              "or a Mesh whose every edge two faces share; or 'shell')")
            spec.glass = qc.GLASS_SHELL
        else:
            spec.glass = value

    def _read_proxies(self, prims, camera: Camera | None, sm_index: dict[str, int]) -> list[ProxySpec]:
        proxies = []
        for prim in prims:
            api = qc.ProxyAPI(prim)
            if not api:
                if qc.Mock3D(prim):
                    self.problems.add(prim.GetPath(), None,
                                      "QcMock3D without QcProxyAPI (expected the API applied: a mock-3D map "
                                      "is a proxy)")
                continue
            spec = self._proxy_geometry(prim, camera)
            if spec is None:
                continue
            self._note_animated(prim, "proxy")
            spec.layer = int(self._value(api.GetLayerAttr(), 0))
            tokens = list(self._value(api.GetReceivesAttr(), [qc.RECEIVES_SHADOW, qc.RECEIVES_AMBIENT]))
            bad = [t for t in tokens if t not in qc.RECEIVES]
            if bad:
                self.problems.add(prim.GetPath(), api.GetReceivesAttr().GetName(),
                                  f"{bad} (expected tokens from {', '.join(qc.RECEIVES)})")
            spec.receives = Receives.from_tokens(t for t in tokens if t in qc.RECEIVES)
            spec.ior = float(self._value(api.GetIorAttr(), 1.5))
            spec.thickness = float(self._value(api.GetThicknessAttr(), 1.0))
            spec.reflectance = float(self._value(api.GetReflectanceAttr(), 1.0))
            spec.roughness = float(self._value(api.GetRoughnessAttr(), 0.0))
            spec.holdout = bool(self._value(api.GetHoldoutAttr(), True))
            self._read_glass(prim, api, spec)
            for attr_name, value in (("ior", spec.ior), ("thickness", spec.thickness)):
                if not math.isfinite(value) or value <= 0:
                    attr = getattr(api, f"Get{attr_name.capitalize()}Attr")()
                    self.problems.add(prim.GetPath(), attr.GetName(), f"{value} (expected > 0)")
            mask = self._image(api.GetMaskAttr(), prim, what="mask")
            polygon_attr = api.GetMaskPolygonAttr()
            if self._authored(polygon_attr) is not None:
                poly = np.asarray(self._authored(polygon_attr), dtype=np.float64).reshape(-1, 2)
                if len(poly) < 3 or not np.all(np.isfinite(poly)):
                    self.problems.add(prim.GetPath(), polygon_attr.GetName(),
                                      f"{len(poly)} points (expected ≥ 3 finite plate-pixel points)")
                elif self.width:
                    from .proxy import rasterize_polygon

                    pmask = rasterize_polygon(poly, self.width, self.height)
                    mask = pmask if mask is None else mask * pmask
            if spec.mask is not None:  # the QcMock3D's own qc:mask
                mask = spec.mask if mask is None else mask * spec.mask
            spec.mask = None if mask is None else np.clip(mask, 0.0, 1.0).astype(np.float32)
            if spec.normal_positions == qc.NORMAL_POSITIONS_LIGHT_PATH and spec.mask is None:
                # Ch. 7.1 integrates from the shape's boundary, where the height is known
                self.problems.add(prim.GetPath(), qc.Mock3D(prim).GetNormalPositionsAttr().GetName(),
                                  f"{qc.NORMAL_POSITIONS_LIGHT_PATH!r} without a mask (expected qc:mask or "
                                  "qc:proxy:mask/maskPolygon: the shape's boundary, where its height is 0)")
            spec.translucency_mask = self._image(api.GetTranslucencyMaskAttr(), prim, what="translucency mask")
            sm_targets = self._targets(api.GetShadowModelRel(), prim, expect="a QcShadowModel")
            for t in sm_targets:
                if str(t.GetPath()) not in sm_index:
                    self.problems.add(prim.GetPath(), api.GetShadowModelRel().GetName(),
                                      f"target <{t.GetPath()}> is a {t.GetTypeName() or 'typeless prim'} "
                                      "(expected a QcShadowModel)")
                else:
                    spec.shadow_model = sm_index[str(t.GetPath())]
            proxies.append(spec)
        return proxies

    def _proxy_geometry(self, prim, camera) -> ProxySpec | None:
        path = str(prim.GetPath())
        m = world_matrix(prim, self.tc) if prim.IsA(UsdGeom.Xformable) else np.eye(4)
        if not np.all(np.isfinite(m)):
            self.problems.add(path, None, "world transform has NaN/inf (expected a finite xform)")
            return None
        mock = qc.Mock3D(prim)
        if mock:
            map_type = str(self._value(mock.GetMapTypeAttr(), qc.MAP_TYPE_DEPTH))
            if map_type not in qc.MAP_TYPES:
                self.problems.add(path, mock.GetMapTypeAttr().GetName(),
                                  f"{map_type!r} (expected one of {', '.join(qc.MAP_TYPES)})")
                return None
            spec = ProxySpec(path, map_type, to_world=m)
            spec.mask = self._image(mock.GetMaskAttr(), prim, what="mask")
            map_attr = mock.GetMapAttr()
            map_path = self._asset(map_attr, prim)
            if map_path is None:
                if not (map_attr and map_attr.HasAuthoredValue()):
                    self.problems.add(path, map_attr.GetName(), f"not authored (expected a {map_type} map image)")
                return None
            try:
                info = image_info(map_path)
                if (info.width, info.height) != (self.width, self.height) and self.width:
                    self.problems.add(path, map_attr.GetName(),
                                      f"{os.path.basename(map_path)} is {info.width}x{info.height} "
                                      f"(expected the plate's {self.width}x{self.height})")
                    return None
                if map_type == qc.MAP_TYPE_DEPTH:
                    raw = read_channel(map_path, DEPTH_CHANNELS)
                    bad = np.isinf(raw)
                    if bad.any():
                        self.problems.add(path, map_attr.GetName(),
                                          f"{int(bad.sum())} inf pixels in {os.path.basename(map_path)} "
                                          "(expected finite depth; 0 or NaN mark no data)")
                        return None
                    from .proxy import decode_depth

                    spec.map = decode_depth(raw, float(self._value(mock.GetDepthScaleAttr(), 1.0)),
                                            float(self._value(mock.GetDepthOffsetAttr(), 0.0)),
                                            bool(self._value(mock.GetPerspectiveDepthAttr(), False)))
                    with np.errstate(invalid="ignore"):
                        far = spec.map > MAX_DEPTH
                    spec.map[far] = np.nan  # 1e30 is no distance: no data, like NaN and ≤ 0
                    if not np.any(np.isfinite(spec.map)):
                        self.problems.add(path, map_attr.GetName(),
                                          f"no valid pixel in {os.path.basename(map_path)}: "
                                          f"{int(np.isnan(raw).sum())} NaN, {int(far.sum())} beyond {MAX_DEPTH:g}, "
                                          f"the other {int(raw.size - np.isnan(raw).sum() - far.sum())} ≤ 0 after "
                                          "scale and offset (expected a depth map with data: depth·qc:depthScale "
                                          "+ qc:depthOffset > 0)")
                        return None
                else:
                    rgb = read_image(map_path, channels=3)
                    bad = ~np.isfinite(rgb)
                    if bad.any():
                        self.problems.add(path, map_attr.GetName(),
                                          f"{int(bad.any(axis=-1).sum())} NaN/inf pixels in "
                                          f"{os.path.basename(map_path)} (expected a finite normal map)")
                        return None
                    from .proxy import decode_normal_map

                    in_blue = bool(self._value(mock.GetThicknessInBlueAttr(), False))
                    spec.map, thickness = decode_normal_map(rgb, in_blue)
                    # without thicknessInBlue, c = N·E per pixel (the G-buffer computes it)
                    spec.thickness_map = thickness if in_blue else None
                    positions = str(self._value(mock.GetNormalPositionsAttr(), qc.NORMAL_POSITIONS_PLANE))
                    if positions not in qc.NORMAL_POSITIONS:
                        self.problems.add(path, mock.GetNormalPositionsAttr().GetName(),
                                          f"{positions!r} (expected one of {', '.join(qc.NORMAL_POSITIONS)})")
                        positions = qc.NORMAL_POSITIONS_PLANE
                    spec.normal_positions = positions
            except ImageError as exc:
                self.problems.add(path, map_attr.GetName(), f"{exc} (expected a {map_type} map)")
                return None
            return spec
        if self._has_bad_attrs(prim):  # a size of the wrong type or outside its domain: reported
            return None
        kind, params = gprim_params(prim, self.tc)
        if not kind:
            self.problems.add(path, None, f"QcProxyAPI on a {prim.GetTypeName() or 'typeless prim'} "
                                          "(expected a UsdGeom Plane, Cube, Sphere, Cylinder, Cone, Mesh or a QcMock3D)")
            return None
        spec = ProxySpec(path, kind, to_world=m, params=params)
        if kind == "mesh":
            points, faces = mesh_triangles(prim, self.tc)
            spec.mesh_points = transform_points(m, points).astype(np.float32)
            spec.mesh_faces = faces
            spec.to_world = np.eye(4)
        return spec

    # -- CG objects and materials ---------------------------------------------------------------

    def _read_objects(self, prims, sm_index):
        materials: list[MaterialSpec] = []
        mat_index: dict[str, int] = {}
        objects: list[CGObject] = []
        mat_of_mesh: dict[str, int] = {}
        roots = [p for p in prims if qc.InsertAPI(p)]
        for root in roots:
            api = qc.InsertAPI(root)
            meshes = [p for p in Usd.PrimRange(root) if p.IsA(UsdGeom.Mesh)
                      and UsdGeom.Imageable(p).ComputePurpose() in (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)]
            if not meshes:
                self.problems.add(root.GetPath(), None, "QcInsertAPI prim has no UsdGeom.Mesh below it "
                                                        "(expected the CG object's meshes)")
            obj = CGObject(str(root.GetPath()), [str(m.GetPath()) for m in meshes],
                           bool(self._value(api.GetCastsShadowsAttr(), True)),
                           bool(self._value(api.GetReflectedAttr(), True)),
                           bool(self._value(api.GetRefractedAttr(), True)))
            objects.append(obj)
            for mesh in meshes:
                self._check_mesh(mesh)
                material, _ = UsdShade.MaterialBindingAPI(mesh).ComputeBoundMaterial()
                if not material or not qc.BarycentricMaterialAPI(material.GetPrim()):
                    what = (f"bound material <{material.GetPath()}> has no QcBarycentricMaterialAPI"
                            if material else "no material bound")
                    self.problems.add(mesh.GetPath(), None,
                                      f"{what} (expected a UsdShade.Material with QcBarycentricMaterialAPI)")
                    continue
                mpath = str(material.GetPath())
                if mpath not in mat_index:
                    mat_index[mpath] = len(materials)
                    materials.append(self._read_material(material.GetPrim(), sm_index))
                mat_of_mesh[str(mesh.GetPath())] = mat_index[mpath]
        if not roots:
            self.problems.note("no prim with QcInsertAPI: nothing to insert (the composite is the plate)")
        return materials, objects, mat_of_mesh

    def _check_mesh(self, prim) -> None:
        """Topology and finiteness of a CG mesh at the first frame, as problems (not tracebacks)."""
        if self._has_bad_attrs(prim):  # a points/indices attribute of the wrong type: reported
            return
        mesh = UsdGeom.Mesh(prim)
        points = np.asarray(mesh.GetPointsAttr().Get(self.tc) or [], dtype=np.float64).reshape(-1, 3)
        counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(self.tc) or [], dtype=np.int64)
        indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(self.tc) or [], dtype=np.int64)
        if len(points) == 0:
            self.problems.add(prim.GetPath(), mesh.GetPointsAttr().GetName(),
                              f"no points at time {self.tc.GetValue():g} (expected the mesh's vertices)")
        elif not np.all(np.isfinite(points)):
            self.problems.add(prim.GetPath(), mesh.GetPointsAttr().GetName(),
                              f"NaN/inf at time {self.tc.GetValue():g} (expected finite positions)")
        if counts.sum() != len(indices) or np.any(counts < 0):
            self.problems.add(prim.GetPath(), mesh.GetFaceVertexCountsAttr().GetName(),
                              f"sum {int(counts.sum())} ≠ {len(indices)} faceVertexIndices "
                              "(expected one index per face corner)")
        elif len(indices) and (indices.min() < 0 or indices.max() >= len(points)):
            self.problems.add(prim.GetPath(), mesh.GetFaceVertexIndicesAttr().GetName(),
                              f"index {int(indices.max() if indices.max() >= len(points) else indices.min())} "
                              f"outside 0…{len(points) - 1} (expected indices of existing points)")
        if not np.all(np.isfinite(world_matrix(prim, self.tc))):
            self.problems.add(prim.GetPath(), None, "world transform has NaN/inf (expected a finite xform)")

    def _read_material(self, prim, sm_index) -> MaterialSpec:
        self._note_animated(prim, "material")
        api = qc.BarycentricMaterialAPI(prim)
        spec = MaterialSpec(str(prim.GetPath()))
        spec.model = str(self._value(api.GetModelAttr(), qc.MODEL_DIFFUSE))
        if spec.model not in qc.MODELS:
            self.problems.add(prim.GetPath(), api.GetModelAttr().GetName(),
                              f"{spec.model!r} (expected one of {', '.join(qc.MODELS)})")
        for key in ("c00", "c01", "c10", "c11"):
            attr = getattr(api, f"Get{key.capitalize()}Attr")()
            value = self._authored(attr)
            if value is None and attr and attr.GetPath() in self.bad_attrs:
                continue  # reported: of the wrong type or outside its domain
            if value is None:
                if spec.model == qc.MODEL_DIFFUSE:
                    self.problems.add(prim.GetPath(), attr.GetName(),
                                      "not authored (expected a control colour for the diffuse model)")
                continue
            setattr(spec, key, np.asarray(value, dtype=np.float32))
        spec.tint = np.asarray(self._value(api.GetTintAttr(), (1, 1, 1)), dtype=np.float32)
        lo, hi = self._value(api.GetIlluminationRangeAttr(), (-1.0, 1.0))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            self.problems.add(prim.GetPath(), api.GetIlluminationRangeAttr().GetName(),
                              f"({lo}, {hi}) (expected cos θ0 ≤ cos θ1)")
        spec.illumination_range = (float(lo), float(hi))
        lo, hi = self._value(api.GetAmbientRangeAttr(), (-1.0, 1.0))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            self.problems.add(prim.GetPath(), api.GetAmbientRangeAttr().GetName(),
                              f"({lo}, {hi}) (expected cos θ0 ≤ cos θ1)")
        spec.ambient_range = (float(lo), float(hi))
        spec.illumination_form = str(self._value(api.GetIlluminationFormAttr(), qc.ILLUMINATION_FORM_SEGMENT))
        if spec.illumination_form not in qc.ILLUMINATION_FORMS:
            self.problems.add(prim.GetPath(), api.GetIlluminationFormAttr().GetName(),
                              f"{spec.illumination_form!r} (expected one of {', '.join(qc.ILLUMINATION_FORMS)})")
        spec.bounce_gain = float(self._value(api.GetBounceGainAttr(), 1.0))
        rel = api.GetShadowModelRel()
        targets = self._targets(rel, prim, expect="a QcShadowModel")
        for t in targets:
            if str(t.GetPath()) in sm_index:
                spec.shadow_model = sm_index[str(t.GetPath())]
            else:
                self.problems.add(prim.GetPath(), rel.GetName(),
                                  f"target <{t.GetPath()}> is not a QcShadowModel (expected one)")
        if spec.model == qc.MODEL_SHADOW_MODEL and spec.shadow_model < 0:
            self.problems.add(prim.GetPath(), rel.GetName(),
                              "no target (expected a QcShadowModel for qc:model = shadowModel)")
        return spec

    # -- render settings ----------------------------------------------------------------------

    def _read_settings(self, prims) -> RenderSettings:
        for prim in prims:
            api = qc.RenderSettingsAPI(prim)
            if api:
                values = dict(
                    shadow_samples=int(self._value(api.GetShadowSamplesAttr(), 256)),
                    ao_samples=int(self._value(api.GetAoSamplesAttr(), 64)),
                    ao_radius=float(self._value(api.GetAoRadiusAttr(), 0.0)),
                    seed=int(self._value(api.GetSeedAttr(), 0)),
                    spp=int(self._value(api.GetSppAttr(), 4)),
                    mirror_lights=bool(self._value(api.GetMirrorLightsAttr(), False)),
                    bounce=bool(self._value(api.GetBounceAttr(), True)),
                )
                # the sample counts' domains (qcusd.domains) were checked with every other value
                return RenderSettings(**values)
        return RenderSettings()


def _numeric(attr: Usd.Attribute, tc: Usd.TimeCode):
    """An attribute's value as a float64 array, None when it has none or is not numeric, or
    the text "unreadable" when USD cannot give it."""
    try:
        value = attr.Get(tc)
    except Exception:  # noqa: BLE001 - a value USD cannot convert (or a clip it cannot read)
        return "unreadable"
    if value is None or isinstance(value, (str, bool, Sdf.AssetPath)):
        return None
    if isinstance(value, (Gf.Quatf, Gf.Quatd, Gf.Quath)):
        value = [value.GetReal(), *value.GetImaginary()]
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None


def _owning_schema(prop_name: str) -> str:
    for cls in (qc.Plate, qc.Mock3D, qc.ShadowModel, qc.ProxyAPI, qc.LightAPI, qc.BarycentricMaterialAPI,
                qc.InsertAPI, qc.RenderSettingsAPI):
        if any(p.name == prop_name for p in cls.GetPropertyInfos()):
            return cls.GetSchemaTypeName()
    return "qcusd schema"


def _tf_text(exc: Exception) -> str:
    """A Tf error's text, also when USD quotes bytes that are not UTF-8 in it."""
    try:
        return str(exc)
    except UnicodeDecodeError:
        return "USD quoted bytes that are not UTF-8"


def _usd_error_reason(text: str) -> str:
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


def _might_vary(prim: Usd.Prim) -> bool:
    """Whether the prim's world transform or any of its attributes may change over time."""
    for attr in prim.GetAttributes():
        if attr.ValueMightBeTimeVarying():
            return True
    p = prim
    while p and not p.IsPseudoRoot():
        if p.IsA(UsdGeom.Xformable) and UsdGeom.Xformable(p).TransformMightBeTimeVarying():
            return True
        p = p.GetParent()
    return False


def _frames(stage: Usd.Stage, path: str, problems: Problems) -> FrameRange:
    """The stage's frames: every integral time code from start to end (one frame, 1, if unset),
    lazily (a range of a billion frames costs nothing until its frames are asked for)."""
    if not stage.HasAuthoredTimeCodeRange():
        return FrameRange(1.0, 1.0)
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    bad = False
    for name, value in (("startTimeCode", start), ("endTimeCode", end)):
        if not math.isfinite(value) or abs(value) > MAX_TIME_CODE:
            problems.add(path, None, f"{name} = {value:g} (expected a finite time code within ±{MAX_TIME_CODE:g})")
            bad = True
    if bad:
        t = start if math.isfinite(start) and abs(start) <= MAX_TIME_CODE else 1.0
        return FrameRange(t, t)
    if end < start:
        problems.add(path, None, f"endTimeCode {end:g} is before startTimeCode {start:g} (expected end ≥ start)")
        return FrameRange(float(start), float(start))
    frames = FrameRange(float(start), float(end), 1.0)
    if len(frames) > MAX_FRAMES:
        problems.note(f"the stage's range {start:g}-{end:g} has {len(frames)} frames, more than one render batch "
                      f"takes ({MAX_FRAMES}): render it in parts with --frames; check reads frame {start:g} only")
    return frames
