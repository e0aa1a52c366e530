"""Opening a shot's stage safely: every layer the composition reaches (sublayers, references,
payloads, value clips) must be a regular file off /proc, /sys and /dev, a text layer may hold
no NUL byte, a binary layer is first read in a child process (USD's crate reader aborts the
process on some corrupt files), and the layers may not compose more than MAX_PRIMS prims."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import tempfile

from ..exceptions import ShotError
from ..limits import MAX_PRIMS
from .diagnostics import usd_error_reason

from pxr import Ar, Sdf, Tf, Usd  # noqa: E402  (after qcusd registers schemas)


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
            reason = usd_error_reason(str(exc))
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
