"""``qcusd camera``: the plate camera from pinhole intrinsics (Ch. 6.1's perspective camera).

The camera prim is the one the plate's ``qc:camera`` names, else ``--camera``, else
``/<defaultPrim>/Camera``; it is created when missing and its transform is kept (only the
projection is written). ``qc:camera`` is pointed at it. The intrinsics become USD's
apertures as :func:`qcusd.usdgeom.define_camera` writes them (the inverse of what the reader
does), and the result is checked by projecting known points through ``Gf.Camera``'s frustum.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

from .. import schema as qc
from ..exceptions import AuthoringError
from ..usdgeom import define_camera, plate_camera
from .intrinsics import Intrinsics

#: USD's default horizontal aperture (mm): a 35 mm film back's width
DEFAULT_APERTURE = 20.955

# the projection attributes define_camera writes: time samples on them would hide the new values
_PROJECTION_ATTRS = ("projection", "horizontalAperture", "verticalAperture", "focalLength",
                     "horizontalApertureOffset", "verticalApertureOffset")


def plate_prim(stage: Usd.Stage, shot_path: str) -> Usd.Prim:
    """The shot's one QcPlate prim (AuthoringError when there is none or several)."""
    plates = [p for p in stage.Traverse() if qc.Plate(p)]
    if len(plates) != 1:
        raise AuthoringError(f"{shot_path}: {len(plates)} QcPlate prims (expected exactly one, whose camera "
                             "is written)")
    return plates[0]


def camera_path(stage: Usd.Stage, plate: Usd.Prim, requested: str | None) -> Sdf.Path:
    """Where the camera goes: ``requested``, else the plate's ``qc:camera`` target, else
    ``/<defaultPrim>/Camera``."""
    if requested:
        if not Sdf.Path.IsValidPathString(requested) or not requested.startswith("/"):
            raise AuthoringError(f"--camera {requested!r}: expected an absolute prim path")
        return Sdf.Path(requested)
    targets = qc.Plate(plate).GetCameraRel().GetTargets()
    if targets:
        return targets[0]
    root = stage.GetDefaultPrim()
    return (root.GetPath() if root else Sdf.Path.absoluteRootPath).AppendChild("Camera")


def projection_residual(camera: UsdGeom.Camera, intr: Intrinsics, focal: float) -> float:
    """Largest distance (pixels) between where ``Gf.Camera``'s frustum projects camera-space points
    and where the intrinsics put them (fx = fy = ``focal``, the square-pixel camera written):
    USD's own projection, independent of qcusd's reader."""
    gf = camera.GetCamera(Usd.TimeCode.Default())
    w, h = intr.width, intr.height  # the apertures written have the plate's aspect: nothing to conform
    proj = gf.frustum.ComputeProjectionMatrix()
    worst = 0.0
    for x, y in ((0.5, 0.5), (w - 0.5, 0.5), (0.5, h - 0.5), (w - 0.5, h - 0.5), (intr.cx, intr.cy)):
        z = -2.0
        p = Gf.Vec3d((x - intr.cx) / focal * -z, -(y - intr.cy) / focal * -z, z)
        ndc = proj.Transform(p)
        px = (ndc[0] + 1.0) / 2.0 * w
        py = (1.0 - ndc[1]) / 2.0 * h
        worst = max(worst, float(np.hypot(px - x, py - y)))
    return worst


def author_camera(stage: Usd.Stage, shot_path: str, intr: Intrinsics, *, camera: str | None = None,
                  aperture: float = DEFAULT_APERTURE, plate_size: tuple[int, int]) -> dict:
    """Write the plate camera for ``intr`` (scaled to ``plate_size`` = (W, H) when calibrated at
    another size of the same aspect) and point the plate's ``qc:camera`` at it. Returns the report."""
    if not (np.isfinite(aperture) and aperture > 0):
        raise AuthoringError(f"--aperture {aperture}: expected a film-back width > 0 (mm)")
    intr = intr.at_size(*plate_size)
    focal, aspect_diff = intr.square()
    plate = plate_prim(stage, shot_path)
    path = camera_path(stage, plate, camera)
    existing = stage.GetPrimAtPath(path)
    if existing and not existing.IsA(UsdGeom.Camera):
        raise AuthoringError(f"<{path}> is a {existing.GetTypeName() or 'typeless prim'} (expected a UsdGeom "
                             "Camera or nothing there)")
    if existing:
        for name in _PROJECTION_ATTRS:
            attr = existing.GetAttribute(name)
            if attr and attr.GetNumTimeSamples():
                attr.Clear()
        clip = UsdGeom.Camera(existing).GetClippingRangeAttr().Get() or Gf.Vec2f(0.01, 100.0)
    else:
        clip = Gf.Vec2f(0.01, 100.0)
    cam = define_camera(stage, str(path), intr.width, intr.height, focal, focal, intr.cx, intr.cy,
                        horizontal_aperture=aperture, clipping=(float(clip[0]), float(clip[1])))
    qc.Plate(plate).CreateCameraRel().SetTargets([path])
    back = plate_camera(cam.GetPrim(), intr.width, intr.height, Usd.TimeCode.Default())
    return {
        "camera": str(path),
        "plate": str(plate.GetPath()),
        "intrinsics": {k: v for k, v in asdict(intr).items() if k != "distortion"},
        "focal_px": focal,
        "fx_fy_difference": aspect_diff,
        "focalLength_mm": float(cam.GetFocalLengthAttr().Get()),
        "horizontalAperture_mm": float(cam.GetHorizontalApertureAttr().Get()),
        "verticalAperture_mm": float(cam.GetVerticalApertureAttr().Get()),
        "horizontalApertureOffset_mm": float(cam.GetHorizontalApertureOffsetAttr().Get()),
        "verticalApertureOffset_mm": float(cam.GetVerticalApertureOffsetAttr().Get()),
        "read_back": {"fx": back.fx, "cx": back.cx, "cy": back.cy},
        "usd_projection_residual_px": projection_residual(cam, intr, focal),
        "distortion_ignored": list(intr.distortion),
    }


def format_report(r: dict) -> list[str]:
    i = r["intrinsics"]
    lines = [f"camera {r['camera']} for plate {r['plate']} ({i['width']}x{i['height']}, from {i['source']})",
             f"  fx {i['fx']:.6g}  fy {i['fy']:.6g} -> focal {r['focal_px']:.6g} px "
             f"(fx/fy differ by {r['fx_fy_difference']:.3%})",
             f"  principal point cx {i['cx']:.6g}  cy {i['cy']:.6g} (pixel centres at +0.5)",
             f"  focalLength {r['focalLength_mm']:.6g} mm  aperture {r['horizontalAperture_mm']:.6g} x "
             f"{r['verticalAperture_mm']:.6g} mm  offsets {r['horizontalApertureOffset_mm']:+.6g}, "
             f"{r['verticalApertureOffset_mm']:+.6g} mm",
             f"  Gf.Camera reprojects the corners and principal point within "
             f"{r['usd_projection_residual_px']:.2g} px"]
    if r["distortion_ignored"]:
        lines.append(f"  note: lens distortion {r['distortion_ignored']} ignored (a USD camera is a pinhole; "
                     "undistort the plate first)")
    return lines
