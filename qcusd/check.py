"""``qcusd check SHOT``: a short summary of the shot and every problem, one line each.

Exit status 0 when the shot is clean, 2 when anything is wrong; never a traceback for bad input.
"""

from __future__ import annotations

import sys

import numpy as np

from . import schema as qc
from .exceptions import QcusdError
from .light_kinds import light as light_geometry
from .limits import MAX_FRAMES
from .shot import Shot, read_plate, read_shot


def summary_lines(shot: Shot, time: float) -> list[str]:
    lines = [f"shot: {shot.path}"]
    if shot.plate:
        p = shot.plate
        seq = f", {len(p.files_by_time)} plate frames" if p.files_by_time else ""
        lines.append(f"plate: {p.path} ({p.width}x{p.height}, {p.color_space}{seq})")
    if shot.camera:
        c = shot.camera
        lines.append(f"camera: {c.projection}, fx={c.fx:.2f} fy={c.fy:.2f} cx={c.cx:.2f} cy={c.cy:.2f}")
    kinds = ", ".join(f"{pr.kind} {pr.path} (layer {pr.layer})" for pr in shot.proxies) or "none"
    lines.append(f"proxies: {len(shot.proxies)}: {kinds}")
    lights = ", ".join(light_geometry(l).describe()
                       for l in sorted(shot.lights, key=lambda l: (not l.kind.casts_shadows, l.index)))
    lines.append(f"lights: {lights or 'none'}")
    lines.append(f"shadow models: {len(shot.shadow_models)}"
                 + "".join(f"; {m.path}: {len(m.light_indices)} lights, {len(m.colors)} colours"
                           for m in shot.shadow_models))
    n_tris = 0
    n_meshes = 0
    if shot.objects and shot.stage is not None:
        try:
            meshes = shot.cg_meshes(time)
            n_meshes = len({m.path for m in meshes})  # a mesh with per-face materials is one CGMesh per material
            n_tris = sum(len(m.faces) for m in meshes)
            for m in meshes:
                if not np.all(np.isfinite(m.points)):
                    shot.problems.add(m.path, "points", f"NaN/inf at time {time:g} (expected finite positions)")
        except QcusdError as exc:
            shot.problems.add(shot.path, None, str(exc))
        except Exception as exc:  # a malformed mesh the reader's checks did not foresee: one line
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            shot.problems.add(shot.path, None, f"cannot evaluate the CG meshes at time {time:g} ({first})")
    lines.append(f"CG objects: {len(shot.objects)} ({n_meshes} meshes, {n_tris} triangles at {time:g}), "
                 f"materials: {len(shot.materials)}")
    if n_meshes and shot.camera is not None:
        _note_ambient_reach(shot, meshes)
    f = shot.frames
    lines.append(f"frames: {f[0]:g}-{f[-1]:g} ({len(f)})" if len(f) > 1 else f"frames: {f[0]:g}")
    return lines


#: ``check`` notes an ambient radius whose reach covers more than this fraction of the frame
AMBIENT_REACH_NOTE = 0.15


def ambient_reach(camera, points: np.ndarray, radius: float) -> tuple[float, float, float]:
    """(fraction of the frame, object radius, ambient radius used) that the ambient pass can touch
    around the object: the plate ring between the CG objects' bounding sphere and that sphere grown
    by the ambient radius (the renderer's default, the sphere's diameter, when ``radius`` is 0). An
    estimate from the sphere's outline on a 4-px grid, not a render."""
    lo, hi = points.min(0), points.max(0)
    centre = 0.5 * (lo + hi)
    r = float(np.linalg.norm(points - centre, axis=1).max())
    reach = radius if radius > 0 else 2.0 * r
    px, py, depth = camera.project(centre[None])
    def outline(radius):  # the sphere's outline radius in pixels
        if camera.projection != "perspective":
            return camera.fx * radius
        if not depth[0] > radius:
            return np.inf  # the camera is inside it
        return camera.fx * radius / float(np.sqrt(depth[0] ** 2 - radius ** 2))

    yy, xx = np.mgrid[0:camera.height:4, 0:camera.width:4]
    d2 = (xx + 2.0 - px[0]) ** 2 + (yy + 2.0 - py[0]) ** 2
    ring = (d2 <= outline(r + reach) ** 2) & (d2 > outline(r) ** 2)
    return float(ring.mean()), r, reach


def _note_ambient_reach(shot: Shot, meshes) -> None:
    points = np.concatenate([np.asarray(m.points, np.float64) for m in meshes])
    if not (len(points) and np.all(np.isfinite(points))):
        return
    frac, r, reach = ambient_reach(shot.camera, points, float(shot.settings.ao_radius))
    if frac > AMBIENT_REACH_NOTE:
        attr = qc.Tokens.qcRenderAoRadius
        how = attr if shot.settings.ao_radius > 0 else "the default ambient radius (the object's diameter)"
        shot.problems.note(f"{how}, {reach:.4g} units, lets the ambient pass darken up to {frac:.0%} of the frame "
                           f"around an object of radius {r:.4g} (more than {AMBIENT_REACH_NOTE:.0%}); if the plate's "
                           "real contact shadows are tighter (a room's light, not an open sky), set "
                           f"{attr} on the RenderSettings, e.g. {0.25 * r:.3g} for an object resting on "
                           "its receiver")


def _later_frames(shot: Shot, times) -> None:
    """An animated shot's problems that only occur at other frames, each once, with its frame."""
    seen = {str(p) for p in shot.problems}
    for t in times:
        for p in shot.read_at(t).problems:
            if str(p) not in seen:
                seen.add(str(p))
                shot.problems.add(p.where, p.prop, f"{p.message} (at frame {t:g})")


def _decode_plate(shot: Shot, times) -> None:
    """The reader only reads the plate's header: decode every plate file of the frames too (a
    truncated or corrupt file is bad input, not a failing frame)."""
    if shot.plate is None:
        return
    from .exceptions import ImageError
    from .schema import Tokens

    for f in shot.plate.files_at(times):
        try:
            read_plate(f)
        except (ImageError, OSError) as exc:
            shot.problems.add(shot.plate.prim, Tokens.qcFile, f"{exc}")


def _render_product(shot: Shot, allow_absolute: bool) -> None:
    """The product's layers, and its output names confined to the default output folder
    (``./out/<shot>``, as ``render`` without ``-o``): an escaping name is a problem here too."""
    import os

    from .batch.naming import check_product_layers, output_stems, product_layers, product_problems
    from .batch.outputs import check_output_folder

    for problem in product_problems(shot):
        shot.problems.add(shot.path, None, problem)
    try:
        check_product_layers(product_layers(shot))
    except QcusdError as exc:
        shot.problems.add(shot.path, None, str(exc))
    frames = shot.frames if len(shot.frames) <= MAX_FRAMES else shot.frames[:1]
    try:
        out_dir = check_output_folder(None, os.path.join("out", shot.name))
        output_stems(shot, out_dir, frames, allow_absolute=allow_absolute)
    except QcusdError as exc:
        shot.problems.add(shot.path, None, str(exc))


def run_check(path: str, *, time: float | None = None, out=None, allow_absolute_output: bool = False) -> int:
    out = out or sys.stdout
    shot = read_shot(path)
    t = shot.frames[0] if time is None else time
    if shot.animated:  # camera, proxies, lights, shadow models or materials animated
        base = shot
        shot = shot.read_at(t)
        shot.problems.notes[:0] = [n for n in base.problems.notes if n not in shot.problems.notes]
        if len(base.frames) <= MAX_FRAMES:  # a longer range is noted; its frames are read as rendered
            _later_frames(shot, [f for f in base.frames if f != t])
    _decode_plate(shot, [t] if time is not None or len(shot.frames) > MAX_FRAMES else shot.frames)
    _render_product(shot, allow_absolute_output)
    for line in summary_lines(shot, t):
        print(line, file=out)
    for note in shot.problems.notes:
        print(f"note: {note}", file=out)
    if shot.problems:
        out.flush()  # the summary first, then its problems, also when both streams go to one terminal
        for problem in shot.problems:
            print(f"qcusd: error: {problem}", file=sys.stderr)
        print(f"{len(shot.problems)} problem{'s' if len(shot.problems) != 1 else ''}", file=out)
        return 2
    print("ok", file=out)
    return 0
