"""Seconds of the Ch. 7.1 light-path heights (``qc:normalPositions = "lightPath"``) per light.

    python benchmarks/light_path.py [--size 1280x720] [--radii 50 150 300]

A spherical-cap normal map (the analytic cap of ``tests/test_light_path.py``) of each radius
in px centred on a plate of the given size, one distant light at 30° in the image: the time of
``qcusd.proxy.lightpath.light_path_height`` (a walk of every pixel of the shape toward the
light, O(pixels × path length)), and the mean error of the heights against the exact cap.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from qcusd.proxy.lightpath import light_path_height


def cap(h, w, radius, beta=60.0):
    ys, xs = np.mgrid[0:h, 0:w]
    x, y = xs + 0.5 - w / 2, -(ys + 0.5 - h / 2)
    big = radius / np.sin(np.radians(beta))  # the sphere whose cap has this rim radius
    r2 = x * x + y * y
    region = r2 < radius * radius
    zs = np.sqrt(np.clip(big * big - r2, 0.0, None))
    truth = np.where(region, zs - big * np.cos(np.radians(beta)), np.nan)
    return np.stack([x, y, zs], -1) / big, region, truth


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--radii", type=int, nargs="+", default=[50, 150, 300])
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    toward = np.array([np.cos(np.radians(30)), np.sin(np.radians(30))])
    print("| plate | cap radius px | shape pixels | seconds per light | mean error px (cap height) |")
    print("|---|---:|---:|---:|---:|")
    for r in args.radii:
        normals, region, truth = cap(h, w, float(r))
        t0 = time.perf_counter()
        z = light_path_height(normals, region, toward)
        dt = time.perf_counter() - t0
        err = np.nanmean(np.abs(z - truth)[region])
        print(f"| {w}x{h} | {r} | {int(region.sum())} | {dt:.2f} | {err:.2f} ({np.nanmax(truth):.0f}) |")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
