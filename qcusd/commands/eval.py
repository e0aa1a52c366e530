"""``qcusd eval COMPOSITE TRUTH PLATE``: PSNR against truth and baselines, and the error budget
by part (see :mod:`qcusd.evaluate`)."""

import sys


def register(sub) -> None:
    p = sub.add_parser("eval", help="PSNR of a composite against a ground-truth image and baselines")
    p.add_argument("composite")
    p.add_argument("truth")
    p.add_argument("plate")
    p.add_argument("--object-mask", default=None,
                   help="image of the CG object's pixels (the paste baseline; the error budget's object and edges)")
    p.add_argument("--exr", default=None, metavar="FRAME.exr",
                   help="the EXR qcusd render wrote for the frame (its shadow.L*, ao.A and fresnel.F layers "
                        "define the error budget's shadow, contact and reflection parts; default: the "
                        "composite itself when it is a qcusd EXR)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..evaluate import run_eval

    return run_eval(args.composite, args.truth, args.plate, object_mask=args.object_mask,
                    exr=args.exr, as_json=args.json, out=sys.stdout)
