"""The plate camera (QcPlate's qc:camera, else the UsdRender.Settings' ``camera``; a
UsdGeom.Camera) as a pinhole projection at the plate's size; the book's camera looking down −Z
when there is none or it is unusable."""

from __future__ import annotations

import numpy as np

from .. import schema as qc
from ..usdgeom import plate_camera
from ..values import Camera
from .animation import note_animated
from .context import ReadContext
from .plate import Plate
from .settings import settings_camera_rel

from pxr import Tf, UsdGeom  # noqa: E402  (after qcusd registers schemas)


def read_camera(ctx: ReadContext, plate: Plate | None) -> Camera | None:
    """The plate's camera at ctx.time (None without a plate: there is no size to project to)."""
    if plate is None:
        return None
    prim = ctx.stage.GetPrimAtPath(plate.prim)
    rel = qc.Plate(prim).GetCameraRel()
    if not rel.GetForwardedTargets():  # unset: the render settings' camera, as a renderer would use
        settings = settings_camera_rel(ctx.stage)
        if settings is not None and settings.GetForwardedTargets():
            rel, prim = settings, settings.GetPrim()
    targets = ctx.targets(rel, prim, expect="a UsdGeom.Camera")
    if not targets:
        return plate_camera(None, plate.width, plate.height, ctx.tc)
    cam = targets[0]
    if ctx.has_bad_attrs(cam):  # reported already; projecting with it would divide by 0
        return plate_camera(None, plate.width, plate.height, ctx.tc)
    if not cam.IsA(UsdGeom.Camera):
        ctx.problems.add(prim.GetPath(), rel.GetName(),
                         f"target <{cam.GetPath()}> is a {cam.GetTypeName() or 'typeless prim'} "
                         "(expected a UsdGeom.Camera)")
        return plate_camera(None, plate.width, plate.height, ctx.tc)
    note_animated(ctx, cam, "plate camera")
    try:
        camera = plate_camera(cam, plate.width, plate.height, ctx.tc)
    except Tf.ErrorException:  # an ancestor's xform ops that USD cannot evaluate: reported
        return plate_camera(None, plate.width, plate.height, ctx.tc)
    if not (np.all(np.isfinite(camera.cam_to_world)) and np.isfinite(camera.fx) and camera.fx > 0
            and np.isfinite(camera.fy) and camera.fy > 0):
        ctx.problems.add(cam.GetPath(), None, "transform, focal length or apertures are not finite and "
                                              "positive (expected a usable camera)")
        return plate_camera(None, plate.width, plate.height, ctx.tc)
    return camera
