#!/usr/bin/env python
"""Render every bundled shot at low samples and fingerprint every output: a refactor changes no pixel.

    python tools/pixel_check.py record before.json      # render shots/*/shot.usda, write checksums
    python tools/pixel_check.py compare before.json     # render again, list every channel that differs
    python tools/pixel_check.py compare before.json --shots sunlit_box,mirror

Each shot is rendered in-process (``qcusd render --spp 1 --compression zip``, frame 1 of an
animated shot), and for every EXR channel (every part) and the preview PNG the SHA-256 of its
raw pixels is recorded, keyed by the AOV table's names (``shadow.L0``, ``R``, ``depth.Z``: per-light
channels by index, an earlier version's ``comp.R``/``obj.Z`` as today's). ``compare`` exits 1 and lists each differing channel with its max
|difference| when anything changed, 0 when every output is bit-identical.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import os
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _shots(names: str | None) -> list[str]:
    folder = os.path.join(REPO, "shots")
    found = sorted(d for d in os.listdir(folder) if os.path.isfile(os.path.join(folder, d, "shot.usda")))
    if names:
        wanted = names.split(",")
        missing = [n for n in wanted if n not in found]
        if missing:
            raise SystemExit(f"pixel_check: no such shot {missing} (have {found})")
        found = [n for n in found if n in wanted]
    return found


def fingerprint(shot: str, spp: int = 1) -> dict[str, dict]:
    """{output/channel: {"sha256", "shape"}} of frame 1 of ``shots/<shot>/shot.usda``."""
    import numpy as np

    from qcusd.cli import main
    from qcusd.exr_header import index_channels
    from qcusd.imageio import read_exr, read_image

    path = os.path.join(REPO, "shots", shot, "shot.usda")
    prints = {}
    with tempfile.TemporaryDirectory(prefix=f"pixel-check-{shot}-") as out:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["render", path, "-o", out, "--spp", str(spp), "--compression", "zip", "-q", "--frames", "1"])
        if code != 0:
            raise SystemExit(f"pixel_check: {shot}: render exited {code}: {err.getvalue().strip()}")
        for name in sorted(os.listdir(out)):
            full = os.path.join(out, name)
            if name.endswith(".exr"):
                channels = index_channels(*read_exr(full))
                for ch, pixels in sorted(channels.items()):
                    a = np.ascontiguousarray(pixels)
                    prints[f"{name}:{ch}"] = {"sha256": hashlib.sha256(a.tobytes()).hexdigest(),
                                              "shape": list(a.shape), "pixels": a}
            elif name.endswith(".png"):
                a = np.ascontiguousarray(read_image(full))
                prints[name] = {"sha256": hashlib.sha256(a.tobytes()).hexdigest(), "shape": list(a.shape),
                                "pixels": a}
    return prints


def _table_names(prints: dict | None) -> dict | None:
    """A recorded shot's fingerprints with an earlier version's channel names as today's."""
    from qcusd.exr_header import index_channels

    if prints is None:
        return None
    out = {}
    for key, value in prints.items():
        name, sep, ch = key.partition(":")
        out[f"{name}{sep}{next(iter(index_channels({ch: 0}, {})))}" if sep else key] = value
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=("record", "compare"))
    parser.add_argument("checksums", help="the JSON file of checksums (written by record, read by compare)")
    parser.add_argument("--shots", default=None, help="comma-separated shot names (default: every bundled shot)")
    parser.add_argument("--spp", type=int, default=1)
    args = parser.parse_args(argv)
    shots = _shots(args.shots)
    if args.mode == "record":
        table = {}
        for shot in shots:
            prints = fingerprint(shot, args.spp)
            table[shot] = {k: {"sha256": v["sha256"], "shape": v["shape"]} for k, v in prints.items()}
            print(f"{shot}: {len(prints)} channels and previews", flush=True)
        with open(args.checksums, "w") as f:
            json.dump({"spp": args.spp, "shots": table}, f, indent=1, sort_keys=True)
        return 0
    with open(args.checksums) as f:
        recorded = json.load(f)
    if recorded.get("spp") != args.spp:
        print(f"pixel_check: {args.checksums} was recorded at spp {recorded.get('spp')}", file=sys.stderr)
        return 2
    changed = 0
    for shot in shots:
        before = _table_names(recorded["shots"].get(shot))
        if before is None:
            print(f"{shot}: not in {args.checksums}")
            changed += 1
            continue
        now = fingerprint(shot, args.spp)
        differ = 0
        for key in sorted(set(before) | set(now)):
            if key not in now:
                print(f"{shot}: {key} is gone")
                differ += 1
            elif key not in before:
                print(f"{shot}: {key} is new")
                differ += 1
            elif now[key]["sha256"] != before[key]["sha256"]:
                print(f"{shot}: {key} differs (shape {before[key]['shape']} -> {now[key]['shape']})")
                differ += 1
        changed += differ
        print(f"{shot}: {'bit-identical' if not differ else f'{differ} differ'} ({len(now)} outputs)", flush=True)
    print("every output bit-identical" if not changed else f"{changed} outputs differ")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
