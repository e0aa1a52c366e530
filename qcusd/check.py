"""``qcusd check SHOT``: a short summary of the shot and every problem, one line each.

Exit status 0 when the shot is clean, 2 when anything is wrong; never a traceback for bad input.
"""

from __future__ import annotations

import sys

import numpy as np

from .exceptions import QcusdError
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
    lights = ", ".join(f"L{l.index} {l.kind} {l.path}" if l.kind != "dome" else f"dome {l.path}"
                       for l in sorted(shot.lights, key=lambda l: (l.kind == "dome", l.index)))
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
    f = shot.frames
    lines.append(f"frames: {f[0]:g}-{f[-1]:g} ({len(f)})" if len(f) > 1 else f"frames: {f[0]:g}")
    return lines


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
        for problem in shot.problems:
            print(f"qcusd: error: {problem}", file=sys.stderr)
        print(f"{len(shot.problems)} problem{'s' if len(shot.problems) != 1 else ''}", file=out)
        return 2
    print("ok", file=out)
    return 0
