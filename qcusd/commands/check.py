"""``qcusd check SHOT``: validate a shot (see :mod:`qcusd.check`)."""

import sys


def register(sub) -> None:
    p = sub.add_parser("check", help="validate a shot and print a summary and its problems")
    p.add_argument("shot", help="the shot's USD file")
    p.add_argument("--time", type=float, default=None, help="time code to evaluate (default: first frame)")
    p.add_argument("--allow-absolute-output", action="store_true",
                   help="accept RenderProduct names that resolve outside the output folder")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..check import run_check

    return run_check(args.shot, time=args.time, out=sys.stdout, allow_absolute_output=args.allow_absolute_output)
