"""What the shot-editing commands (``camera``, ``proxy plane``, ``place``) share: parsing plate
positions, and the end of every edit — save the stage atomically unless ``--dry-run``, then print
the report (``--json``) or its lines."""

from __future__ import annotations

import json

from qcusd.exceptions import AuthoringError


def xy(text: str, what: str) -> tuple[float, float]:
    """A plate position ``x,y`` (floats, pixels)."""
    try:
        x, y = (float(c) for c in text.split(","))
    except ValueError:
        raise AuthoringError(f"{what} {text!r}: expected x,y (plate pixels)") from None
    return x, y


def ints(text: str, n: int, what: str) -> tuple[int, ...]:
    """``n`` comma-separated integers."""
    try:
        v = tuple(int(c) for c in text.split(","))
        if len(v) != n:
            raise ValueError
    except ValueError:
        raise AuthoringError(f"{what} {text!r}: expected {n} comma-separated integers") from None
    return v


def finish(stage, shot_path: str, report: dict, args, lines) -> int:
    """Save ``stage`` over ``shot_path`` unless ``args.dry_run`` (report["written"] says which),
    then print the report as JSON (``args.json``) or ``lines(report)``."""
    from qcusd.lights.authoring import save_stage

    if not args.dry_run:
        save_stage(stage, shot_path)
    report["written"] = not args.dry_run
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        out = list(lines(report))
        if not report["written"]:
            out.append("  (dry run: nothing written)")
        print("\n".join(out))
    return 0
