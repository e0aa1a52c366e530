"""Where a traced world point falls on the plate: (inside, column, row), for the lookups of the
passes that gather what the camera sees there (mirror lights, bounce, bleed)."""

from __future__ import annotations

from qcusd.backend import mitsuba

mi = mitsuba()
import drjit as dr  # noqa: E402


def plate_pixel(proj, x):
    """(inside the frame, column, row) of the plate pixel world point ``x`` projects to
    (``proj``: :func:`.mirror_lights.camera_projection`)."""
    rows, fx, fy, cx, cy, persp, width, height = proj
    xc = [rows[r][0] * x.x + rows[r][1] * x.y + rows[r][2] * x.z + rows[r][3] for r in range(3)]
    if persp:
        px = cx + fx * xc[0] / (-xc[2])
        py = cy - fy * xc[1] / (-xc[2])
    else:
        px = cx + fx * xc[0]
        py = cy - fy * xc[1]
    inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
    ix = mi.Int32(dr.clip(px, 0, width - 1))
    iy = mi.Int32(dr.clip(py, 0, height - 1))
    return inside, ix, iy
