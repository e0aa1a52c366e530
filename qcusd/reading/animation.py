"""Animation detection, in one place: which prims change over time (their world transform or
any attribute time-sampled), recorded while a shot is read so that each frame re-reads it at
its own time (:meth:`qcusd.reading.shot.Shot.at`)."""

from __future__ import annotations

from pxr import Usd, UsdGeom  # noqa: E402  (after qcusd registers schemas)

from .context import ReadContext


def might_vary(prim: Usd.Prim) -> bool:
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


def note_animated(ctx: ReadContext, prim, what: str) -> None:
    """Record a camera, proxy, light, shadow model or material whose world transform (its
    own or an ancestor's xformOps) or any attribute is time-sampled: each frame then reads
    the shot at its own time (``Shot.at``), and the G-buffer and BVH are rebuilt on the
    frames where the camera, proxies or lights change."""
    if len(ctx.frames) < 2 or not might_vary(prim) or str(prim.GetPath()) in ctx.animated:
        return
    ctx.animated.append(str(prim.GetPath()))
    if ctx.time == ctx.frames[0]:
        rebuilt = "; the G-buffer and proxy BVH are rebuilt on the frames where it changes" \
            if what in ("plate camera", "proxy", "light") else ""
        ctx.problems.note(f"<{prim.GetPath()}>: the {what} is animated (re-read per frame{rebuilt})")
