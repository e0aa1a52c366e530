"""``qcusd nuke SHOT FRAME.exr -o comp.nk``: a Nuke script that builds the comp tree from the
EXR's layers (see :mod:`qcusd.nuke_script`); the shot gives the lights' names, the plate and the
frame range. Writes only the file named with ``-o``."""

from __future__ import annotations

import os
import re

from ..exceptions import QcusdError
from ..imageio import atomic_path
from ..nuke_script import exr_layout, light_channels, nuke_script
from ..reading import open_shot

_NUMBERED = re.compile(r"^(?P<stem>.*\.)(?P<digits>\d+)(?P<ext>\.exr)$", re.IGNORECASE)


def register(sub) -> None:
    p = sub.add_parser("nuke", help="write a Nuke script (.nk) that builds the comp tree from a frame's EXR layers")
    p.add_argument("shot", help="the shot's USD file")
    p.add_argument("exr", help="a frame qcusd render wrote (FRAME.exr)")
    p.add_argument("-o", "--output", default=None, help="the .nk to write (default: FRAME.nk beside the EXR)")
    p.set_defaults(func=run)


def _light_names(shot, channels: tuple[str, ...]) -> dict[str, str]:
    """``shadow.L<i>`` → the UsdLux light's prim name, for the node names."""
    by_index = {f"shadow.L{l.index}": l.path.rsplit("/", 1)[-1] for l in shot.indexed_lights}
    return {c: by_index[c] for c in channels if c in by_index}


def run(args) -> int:
    shot = open_shot(args.shot)
    exr = os.path.abspath(args.exr)
    layout = exr_layout(exr)
    if shot.plate is not None and (layout.width, layout.height) != (shot.plate.width, shot.plate.height):
        raise QcusdError(f"{args.exr}: {layout.width}x{layout.height} (expected the shot's plate size "
                         f"{shot.plate.width}x{shot.plate.height}: a frame of this shot)")
    out = os.path.abspath(args.output or os.path.splitext(exr)[0] + ".nk")
    if os.path.isdir(out):
        raise QcusdError(f"-o {args.output}: is a folder (expected the .nk file to write)")
    if not os.path.isdir(os.path.dirname(out)):
        raise QcusdError(f"-o {args.output}: {os.path.dirname(out)} is not a folder (expected an existing folder)")
    sequence, first, last = None, None, None
    numbered = _NUMBERED.match(exr)
    if numbered and len(shot.frames) > 1:  # one frame of a sequence: the Read takes them all
        digits = len(numbered["digits"])
        sequence = f"{numbered['stem']}%0{digits}d{numbered['ext']}"
        first, last = int(shot.frames[0]), int(shot.frames[-1])
    plate = shot.plate.file_at(shot.time) if shot.plate is not None else None
    text = nuke_script(layout, plate=plate, first=first, last=last, sequence=sequence,
                       light_names=_light_names(shot, light_channels(layout.channels)))
    with atomic_path(out) as tmp, open(tmp, "w") as f:
        f.write(text)
    print(f"qcusd: wrote {out} ({len(light_channels(layout.channels))} light shuffles from {len(layout.channels)} "
          f"channels of {os.path.basename(exr)})")
    return 0
