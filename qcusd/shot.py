"""Read a shot (a USD stage following qcusd's schema) into plain values: the names the rest of
qcusd imports, kept here; the reader itself is the :mod:`qcusd.reading` sub-package.

``read_shot(path)`` opens the stage and returns a :class:`Shot`: the plate, its camera, the
proxies, lights, shadow models, materials, the CG objects, render settings and frame range,
plus every problem found on the way (``Shot.problems``). ``open_shot`` does the same but raises
:class:`~qcusd.exceptions.ShotError` on the first problem, for the commands that render.
"""

from .reading import (CGObject, Frame, Plate, Shot, open_shot, open_stage, read_plate, read_shot,  # noqa: F401
                      read_stage)
from .reading.mock3d import MAX_DEPTH  # noqa: F401
