"""The studio's tools: each edit goes through the library function behind the ``qcusd``
command that does the same, and returns that command's line, so what the page did can be
repeated in a script.

Edits are made in place on the shot file (the library functions write it atomically). Undo
restores the file's bytes from before the edit: the stack holds one snapshot per edit.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shlex
import threading
from dataclasses import dataclass, field

from ..exceptions import QcusdError, StudioError


@dataclass
class Edit:
    """One applied edit: what the page shows in its history, and how to take it back."""

    tool: str
    command: str
    before: bytes  # the shot file's bytes before the edit


@dataclass
class Session:
    """The studio's state between requests: the shot, its undo stack, and samples not yet
    written (a shadow model is written only once all of its 2^n combinations have a colour, as
    ``qcusd sample`` does)."""

    shot_path: str
    history: list[Edit] = field(default_factory=list)
    #: model path -> {combination label: (x, y)} clicked but not yet written
    pending: dict[str, dict[str, tuple[int, int]]] = field(default_factory=dict)
    #: model path -> (x, y) of a clicked ambient pixel not yet written
    pending_ambient: dict[str, tuple[int, int]] = field(default_factory=dict)

    @property
    def folder(self) -> str:
        return os.path.dirname(os.path.abspath(self.shot_path))

    @property
    def shot_arg(self) -> str:
        """The shot as the printed command lines name it (relative to the shot's folder)."""
        return shlex.quote(os.path.basename(self.shot_path))

    def _read(self) -> bytes:
        with open(self.shot_path, "rb") as f:
            return f.read()

    def run(self, tool: str, argv: "list[str] | str", edit) -> dict:
        """Apply ``edit()`` (which writes the shot through a library function) and record it
        with its command line ``qcusd <argv…>`` (a string: said as it is); the file is restored
        if it fails."""
        before = self._read()
        try:
            result = edit()
        except Exception:
            if self._read() != before:
                self._restore(before)
            raise
        command = argv if isinstance(argv, str) else \
            "qcusd " + " ".join(shlex.quote(a) if a != "SHOT" else self.shot_arg for a in argv)
        if self._read() != before:
            self.history.append(Edit(tool, command, before))
        return {"tool": tool, "command": command, "result": result}

    def _restore(self, data: bytes) -> None:
        from ..imageio import atomic_path

        with atomic_path(self.shot_path) as tmp:
            with open(tmp, "wb") as f:
                f.write(data)

    def undo(self) -> dict:
        if not self.history:
            raise StudioError("undo: nothing to undo")
        edit = self.history.pop()
        self._restore(edit.before)
        return {"undone": edit.tool, "command": edit.command}


def _xy(value, what: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise StudioError(f"{what}: expected [x, y] pixel coordinates") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise StudioError(f"{what}: expected finite pixel coordinates")
    return x, y


def _name(value, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise StudioError(f"{what}: expected a prim name or path")
    return value


# ------------------------------------------------------------------------------------------
# sample: the shadow model's 2^n colours and the ambient pixel (qcusd sample)
# ------------------------------------------------------------------------------------------


def sample(session: Session, params: dict) -> dict:
    """Click a pixel for one combination (or the ambient colour) of a shadow model. Written
    with ``qcusd sample``'s code as soon as the model is complete; until then held here."""
    from .. import sample as sampling

    model = _name(params.get("model"), "model")
    x, y = (int(round(v)) for v in _xy(params.get("xy"), "xy"))
    combo = params.get("combo")
    pend = session.pending.setdefault(model, {})
    if combo == "ambient":
        session.pending_ambient[model] = (x, y)
    else:
        if not isinstance(combo, str) or not combo or any(c not in "01" for c in combo):
            raise StudioError(f"combo {combo!r}: expected L0…Ln-1 as 0/1 characters, or 'ambient'")
        pend[combo] = (x, y)
    # the combinations already sampled are sampled again at their recorded qc:pixels, so that an
    # edit of one never leaves the others to qcusd sample's automatic choice (which it makes for
    # the combinations a call does not name, e.g. one with --ambient alone)
    clicked = dict(_recorded_pixels(session.shot_path, model))
    clicked.update(pend)
    combos = [f"{c}:{px},{py}" for c, (px, py) in sorted(clicked.items())]
    ambient = [f"{px},{py}" for px, py in [session.pending_ambient[model]]] if model in session.pending_ambient else []
    argv = ["sample", "SHOT", "--model", model]
    for c in combos:
        argv += ["--combo", c]
    for a in ambient:
        argv += ["--ambient", a]

    def edit():
        results = sampling.sample_shot(session.shot_path, [sampling.ModelRequest(
            model=model, combo_text={c.split(":")[0]: [c.split(":", 1)[1]] for c in combos},
            ambient=[sampling.parse_region(a, "ambient") for a in ambient])])
        r = results[0]
        return {"model": r.model, "n": r.n, "written": r.written, "report": r.report,
                "colors": {sampling.combo_label(k, r.n): [float(v) for v in c] for k, c in r.colors.items()}}

    done = session.run("sample", argv, edit)
    if done["result"]["written"]:
        session.pending.pop(model, None)
        session.pending_ambient.pop(model, None)
    return done


def _recorded_pixels(shot_path: str, model: str) -> dict[str, tuple[int, int]]:
    """The model's qc:pixels by combination label, for the combinations that have a colour."""
    from .. import schema as qc
    from ..lights.authoring import open_stage
    from ..sample import combo_label

    stage = open_stage(shot_path)  # held: its prims expire with it
    prim = stage.GetPrimAtPath(model) if model.startswith("/") else None
    sch = qc.ShadowModel(prim) if prim else None
    if not sch:
        return {}
    lights = sch.GetLightsRel().GetTargets() if sch.GetLightsRel() else []
    n = len(lights)
    cols = sch.GetColorsAttr().Get() if sch.GetColorsAttr() else None
    pix = sch.GetPixelsAttr().Get() if sch.GetPixelsAttr() else None
    if not cols or not pix or len(cols) != 1 << n or len(pix) != 1 << n:
        return {}
    return {combo_label(k, n): (int(p[0]), int(p[1])) for k, p in enumerate(pix) if p[0] >= 0 and p[1] >= 0}


# ------------------------------------------------------------------------------------------
# lights: a DistantLight from occluder → shadow lines, or from a chrome ball (qcusd lights)
# ------------------------------------------------------------------------------------------


def _pairs(params) -> list:
    pairs = params.get("pairs")
    if not isinstance(pairs, list) or len(pairs) < 2:
        raise StudioError("pairs: expected at least 2 [[x0, y0], [x1, y1]] occluder → shadow lines")
    out = []
    for i, p in enumerate(pairs):
        if not isinstance(p, list) or len(p) != 2:
            raise StudioError(f"pairs[{i}]: expected [[x0, y0], [x1, y1]]")
        out.append((list(_xy(p[0], f"pairs[{i}][0]")), list(_xy(p[1], f"pairs[{i}][1]"))))
    return out


def _pair_text(p) -> str:
    (x0, y0), (x1, y1) = p
    return f"{x0:.10g},{y0:.10g}:{x1:.10g},{y1:.10g}"


def _hypothesis(params) -> str | None:
    h = params.get("hypothesis") or None
    if h not in (None, "parallel", "converging"):
        raise StudioError(f"hypothesis {h!r}: expected parallel, converging or none (chosen by residual)")
    return h


def _elevation(report: dict) -> float | None:
    """The chosen direction's elevation over the ground, as ``qcusd lights`` reports it."""
    o = report.get("orientation") or {}
    chosen = o.get(report.get("hypothesis") or "") or o.get("3d") or o.get("light")
    if isinstance(chosen, dict) and "elevation_deg" in chosen:
        return float(chosen["elevation_deg"])
    return o.get("elevation_deg")


def light_fit(session: Session, params: dict) -> dict:
    """The live fit while lines are drawn: ``qcusd lights --dry-run``'s report (residuals of
    both hypotheses, the chosen one, why not 3-D, the direction and its elevation and azimuth
    over the ground)."""
    from ..lights import reconstruct

    light = _name(params.get("light", "Key"), "light")
    pairs = _pairs(params)
    hyp = _hypothesis(params)
    report = reconstruct.run_lights(session.shot_path, light=light, pairs=pairs, hypothesis=hyp, dry_run=True,
                                    pairs_given=True)
    report["elevation_deg"] = _elevation(report)
    report["command"] = ("qcusd lights " + session.shot_arg + f" --light {shlex.quote(light)} --pairs "
                         + " ".join(_pair_text(p) for p in pairs) + (f" --hypothesis {hyp}" if hyp else "")
                         + " --dry-run")
    return report


def light_lines(session: Session, params: dict) -> dict:
    from ..lights import reconstruct

    light = _name(params.get("light", "Key"), "light")
    pairs = _pairs(params)
    hyp = _hypothesis(params)
    add_to = params.get("add_to") or None
    if add_to is not None:
        add_to = _name(add_to, "add_to")
    argv = ["lights", "SHOT", "--light", light, "--pairs", *[_pair_text(p) for p in pairs]] + \
        (["--hypothesis", hyp] if hyp else []) + (["--add-to", add_to] if add_to else [])
    done = session.run("light from lines", argv, lambda: reconstruct.run_lights(
        session.shot_path, light=light, pairs=pairs, hypothesis=hyp, pairs_given=True, add_to=add_to))
    done["result"]["elevation_deg"] = _elevation(done["result"])
    return done


def chrome_ball(session: Session, params: dict) -> dict:
    """A light from a chrome ball in the plate: its circle clicked as centre and rim."""
    from ..lights import reconstruct
    from ..shot import read_shot

    light = _name(params.get("light", "Key"), "light")
    cx, cy = _xy(params.get("centre"), "centre")
    rx, ry = _xy(params.get("rim"), "rim")
    # the circle as the printed command line gives it (0.01 px), so both make the same light
    cx, cy = round(cx, 2), round(cy, 2)
    r = round(math.hypot(rx - cx, ry - cy), 2)
    if not r > 1:
        raise StudioError("rim: expected a point on the ball's outline, away from its centre")
    plate = read_shot(session.shot_path).plate
    if plate is None:
        raise StudioError(f"{session.shot_path}: no QcPlate with a readable qc:file (the ball is read from it)")
    circle = (cx, cy, r)
    plate_arg = os.path.relpath(plate.path, session.folder)
    argv = ["lights", "SHOT", "--light", light, "--chrome-ball", plate_arg, "--ball-circle",
            f"{cx:.10g},{cy:.10g},{r:.10g}"]
    return session.run("chrome ball", argv, lambda: reconstruct.run_lights(
        session.shot_path, light=light, chrome_ball=plate.path, ball_circle=circle))


# ------------------------------------------------------------------------------------------
# polygon masks for masked-3D proxies (qc:proxy:maskPolygon)
# ------------------------------------------------------------------------------------------


def polygon_mask(session: Session, params: dict) -> dict:
    """Write ``qc:proxy:maskPolygon`` (plate pixels) on a proxy prim."""
    from pxr import Gf, Vt

    from .. import schema as qc
    from ..lights.authoring import open_stage, save_stage

    proxy = _name(params.get("proxy"), "proxy")
    pts = params.get("points")
    if not isinstance(pts, list) or len(pts) < 3:
        raise StudioError("points: expected at least 3 [x, y] polygon corners")
    poly = [_xy(p, f"points[{i}]") for i, p in enumerate(pts)]

    def edit():
        stage = open_stage(session.shot_path)
        prim = stage.GetPrimAtPath(proxy) if proxy.startswith("/") else None
        if not prim or not qc.ProxyAPI(prim):
            raise StudioError(f"proxy {proxy}: expected the path of a prim with QcProxyAPI")
        qc.ProxyAPI(prim).CreateMaskPolygonAttr().Set(Vt.Vec2fArray([Gf.Vec2f(*p) for p in poly]))
        save_stage(stage, session.shot_path)
        return {"proxy": proxy, "points": [list(p) for p in poly]}

    # no qcusd subcommand writes a polygon (it is one attribute): the page says so and shows it
    text = "[" + ", ".join(f"({x:.10g}, {y:.10g})" for x, y in poly) + "]"
    line = f"# no qcusd command: in {os.path.basename(session.shot_path)}, <{proxy}> float2[] qc:proxy:maskPolygon = {text}"
    return session.run("polygon mask", line, edit)


# ------------------------------------------------------------------------------------------
# camera, ground plane, placement: the commands qcusd camera, proxy plane, place
# ------------------------------------------------------------------------------------------

_STDOUT = threading.Lock()  # the commands print their --json report; one edit at a time


def run_command(session: Session, argv: list[str]) -> dict:
    """Run a shot-editing subcommand as the console tool parses it (its own parser, its own
    ``run``), with ``--json``, and return its JSON report. ``SHOT`` in ``argv`` is the shot."""
    from ..cli import build_parser

    real = [session.shot_path if a == "SHOT" else a for a in argv] + ["--json"]
    out, err = io.StringIO(), io.StringIO()
    with _STDOUT, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            args = build_parser().parse_args(real)
        except SystemExit:  # a usage error: the parser's one 'qcusd: error:' line
            line = next((t for t in err.getvalue().splitlines() if t.startswith("qcusd: error: ")), "bad arguments")
            raise StudioError(f"{argv[0]}: {line.removeprefix('qcusd: error: ')}") from None
        args.func(args)
    text = out.getvalue()
    return json.loads(text[text.index("{"):]) if "{" in text else {}


def _opt(name: str, value: str) -> list[str]:
    """``--name value``, or ``--name=value`` when the value starts with '-' (argparse would
    take it for an option)."""
    return [f"{name}={value}"] if value.startswith("-") else [name, value]


def _num(params, key, what=None, *, positive=False, default=None):
    v = params.get(key, default)
    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise StudioError(f"{what or key}: expected a number") from None
    if not math.isfinite(v) or (positive and not v > 0):
        raise StudioError(f"{what or key}: expected a finite number{' > 0' if positive else ''}")
    return v


def camera(session: Session, params: dict) -> dict:
    """The plate camera from pinhole intrinsics (fx, fy, cx, cy in pixels)."""
    fx = _num(params, "fx", positive=True)
    if fx is None:
        raise StudioError("fx: expected the focal length in pixels")
    fy = _num(params, "fy", positive=True)
    cx, cy = _num(params, "cx"), _num(params, "cy")
    if cx is None or cy is None:
        raise StudioError("cx, cy: expected the principal point in pixels")
    argv = ["camera", "SHOT", "--fx", f"{fx:.10g}"] + (["--fy", f"{fy:.10g}"] if fy is not None else []) + \
        _opt("--cx", f"{cx:.10g}") + _opt("--cy", f"{cy:.10g}")
    return session.run("camera", argv, lambda: run_command(session, argv))


def plane(session: Session, params: dict) -> dict:
    """The ground plane fitted to the depth map in a dragged rectangle, or through 3 clicks."""
    name = _name(params.get("name", "Ground"), "name")
    argv = ["proxy", "plane", "SHOT", "--name", name]
    if params.get("region") is not None:
        r = params["region"]
        if not isinstance(r, list) or len(r) != 4:
            raise StudioError("region: expected [x0, y0, x1, y1] plate pixels")
        x0, y0, x1, y1 = (int(round(_num({"v": v}, "v", "region"))) for v in r)
        x0, x1 = sorted((x0, x1))
        y0, y1 = sorted((y0, y1))
        if x1 - x0 < 2 or y1 - y0 < 2:
            raise StudioError("region: expected a rectangle of a few pixels at least (drag it on the plate)")
        argv += ["--region", f"{x0},{y0},{x1},{y1}"]
    else:
        pts = params.get("points")
        if not isinstance(pts, list) or len(pts) != 3:
            raise StudioError("points: expected 3 [x, y] pixels the plane passes through (or a region)")
        xy3 = [_xy(p, "points") for p in pts]
        if any(x < 0 or y < 0 for x, y in xy3):
            raise StudioError("points: expected pixels on the plate (x, y >= 0)")
        argv += ["--points", *[f"{x:.10g},{y:.10g}" for x, y in xy3]]
    if params.get("shadow_model"):
        argv += ["--shadow-model", _name(params["shadow_model"], "shadow_model")]
    return session.run("ground plane", argv, lambda: run_command(session, argv))


def place(session: Session, params: dict) -> dict:
    """Stand the CG object on the surface seen at the clicked pixel (drag: again at the new
    pixel; scroll: a new yaw)."""
    obj = _name(params.get("object"), "object")
    x, y = _xy(params.get("xy"), "xy")
    argv = ["place", "SHOT", obj, *_opt("--at", f"{x:.10g},{y:.10g}")]
    yaw = _num(params, "yaw", default=0.0)
    if yaw:
        argv += _opt("--yaw", f"{yaw:.10g}")
    scale = _num(params, "scale", positive=True)
    if scale is not None:
        argv += ["--scale", f"{scale:.10g}"]
    if params.get("on"):
        argv += ["--on", _name(params["on"], "on")]
    if params.get("reference"):  # a new object: OBJECT referencing this USD asset
        argv += ["--reference", _name(params["reference"], "reference")]
    anchor = params.get("anchor", "bottom")
    if anchor not in ("bottom", "origin"):
        raise StudioError(f"anchor {anchor!r}: expected bottom (the bounding box's bottom centre) or origin")
    if anchor != "bottom":
        argv += ["--anchor", anchor]
    return session.run("place", argv, lambda: run_command(session, argv))


def shadows(session: Session, params: dict) -> dict:
    """Find a light's real shadows in the plate (``qcusd shadows --set``): a candidate mask and
    the brightness-ratio image, written beside the shot, the mask set as the light's
    qc:light:shadowMask (undo restores the shot file; the two images stay)."""
    light = _name(params.get("light"), "light")
    argv = ["shadows", "SHOT", "--light", light, "--set"]
    return session.run("real shadows", argv, lambda: run_command(session, argv))


TOOLS = {
    "shadows": shadows,
    "camera": camera,
    "plane": plane,
    "place": place,
    "sample": sample,
    "light_fit": light_fit,
    "light_lines": light_lines,
    "chrome_ball": chrome_ball,
    "polygon_mask": polygon_mask,
}


def apply(session: Session, tool: str, params: dict) -> dict:
    if tool not in TOOLS:
        raise StudioError(f"tool {tool!r}: expected one of {', '.join(TOOLS)}")
    if not isinstance(params, dict):
        raise StudioError(f"{tool}: expected a JSON object of parameters")
    try:
        return TOOLS[tool](session, params)
    except QcusdError:
        raise
