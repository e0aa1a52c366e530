"""Reading a shot: USD → plain values, every value checked once, at this boundary.

One module per kind of prim — :mod:`.plate`, :mod:`.camera`, :mod:`.proxies` (with
:mod:`.mock3d`), :mod:`.lights`, :mod:`.shadow_models`, :mod:`.materials`, :mod:`.objects`
(the inserted CG objects and their meshes), :mod:`.settings` — each reading its prims into the
dataclasses of :mod:`qcusd.values`; shared by them: :mod:`.context` (the read's state and
attribute accessors), :mod:`.validation` (every property's type, tokens and domain),
:mod:`.animation` (which prims change over time), :mod:`.metadata` (stage metadata, frame
range), :mod:`.layers` (opening the stage safely) and :mod:`.diagnostics` (USD's messages).
:mod:`.shot` puts them together. Only :mod:`qcusd.schema` spells ``qc:`` attribute names.
"""

from .layers import open_stage
from .objects import CGObject
from .plate import Plate, read_plate
from .frame import Frame
from .shot import Shot, open_shot, read_shot, read_stage

__all__ = ["CGObject", "Frame", "Plate", "Shot", "open_shot", "open_stage", "read_plate", "read_shot", "read_stage"]
