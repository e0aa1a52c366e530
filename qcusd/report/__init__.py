"""``qcusd report``: one frame's contact sheet and its qualitative-consistency checks (Ch. 3).

* :mod:`.consistency` — (a) qualitative proportionality (Ch. 3.1) of the composite against the
  plate outside the changed region; (b) the new shadows' colour ratios per light combination
  against the plate's own shadow ratios (measured from its real shadows through the lights'
  shadow masks); (c) monotonicity of the object's shading in its illumination parameters
  (every light's t_i and a).
* :mod:`.sheet` — the contact sheet (plate, composite, every AOV, |composite − plate|).
* :mod:`.run` — the command: render the frame (or read a ``qcusd render`` EXR), check, write.
"""

from .consistency import (
           predicted_change,
           object_monotonicity,
           outside_proportionality,
           plate_shadow_ratios,
           shadow_ratios,
)
from .run import format_report, run_report
from .sheet import contact_sheet

__all__ = ["predicted_change", "contact_sheet", "format_report", "object_monotonicity", "outside_proportionality",
           "plate_shadow_ratios", "run_report", "shadow_ratios"]
