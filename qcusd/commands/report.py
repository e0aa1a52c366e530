"""``qcusd report SHOT FRAME``: a contact sheet and the qualitative-consistency numbers (Ch. 3)."""

from __future__ import annotations

import json


def register(sub) -> None:
    p = sub.add_parser("report", help="contact sheet PNG + qualitative-consistency checks of one frame")
    p.add_argument("shot", help="the shot's USD file")
    p.add_argument("frame", help="the frame (time code) to report on")
    p.add_argument("-o", "--output", default=None, help="contact sheet PNG (default: ./out/<shot>/<shot>.<frame>.report.png)")
    p.add_argument("--exr", default=None, help="read the frame's AOVs from this EXR of `qcusd render` instead of rendering")
    p.add_argument("--spp", type=int, default=None, help="object samples per pixel when rendering")
    p.add_argument("--crop", default=None, metavar="X,Y,W,H", help="show only this plate rectangle in every tile")
    p.add_argument("--tile-width", type=int, default=None, metavar="PX",
                   help="widest tile in px (default: full resolution up to 960)")
    p.add_argument("--lit-radius", type=int, default=None, metavar="PX",
                   help="(b)'s local lit reference: block size in px (default 32)")
    p.add_argument("--json", action="store_true", help="print only the JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from qcusd.report import run_report

    report = run_report(args.shot, args.frame, output=args.output, exr=args.exr, spp=args.spp, crop=args.crop,
                        tile_width=args.tile_width, lit_radius=args.lit_radius)
    if not args.json:
        from qcusd.report import format_report

        for line in format_report(report):
            print(line)
    print(json.dumps(report, indent=2))
    return 0
