"""A quick benchmark: seconds per pass and rays/s of one frame at plate resolution.

    python -m qcusd.renderer.benchmark [--width 1280 --height 720 --lights 1 3 --frames 3]

The synthetic shot: a perspective plate camera over a ground plane (shadow + ambient receiver,
also the proxy mesh), a CG sphere resting near it, default RenderSettings (256 shadow samples,
64 AO samples, 4 spp). The first frame includes kernel compilation; the report is the median of
the later frames.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from qcusd.light_kinds import LightKind
from qcusd.values import LightSpec, RenderSettings

from .synthetic import look_at, plane_gbuffer, quad_proxy, uv_sphere

LIGHTS = [
    LightSpec("/sun", LightKind.DISTANT, index=0, direction=np.array([0.5, 0.3, 0.81]), angle=0.53),
    LightSpec("/lamp", LightKind.SPHERE, index=1, position=np.array([-120.0, 40.0, 160.0]), radius=10.0),
    LightSpec("/fill", LightKind.DISTANT, index=2, direction=np.array([-0.2, -0.6, 0.77]), angle=8.0),
]
DOME = LightSpec("/dome", LightKind.DOME, ground_normal=np.array([0.0, 0.0, 1.0]))


def run(width: int, height: int, n_lights: int, frames: int, settings: RenderSettings) -> dict:
    from .frame import FrameRenderer

    cam = look_at((0.0, -420.0, 260.0), (0.0, 0.0, 20.0), (0, 0, 1), width, height, 0.9 * width)
    gb = plane_gbuffer(cam, (0, 0, 0), (0, 0, 1))
    fr = FrameRenderer(cam, gb, quad_proxy((0, 0, 0), (0, 0, 1), 2000.0), LIGHTS[:n_lights] + [DOME], settings)
    runs = []
    for f in range(frames):
        mesh = uv_sphere((10.0 * f, 0.0, 41.0), 40.0, segments=128, rings=64)
        runs.append(fr.render([mesh], [(0.0, 1.0)], frame_seed=f).stats)
    later = runs[1:] or runs
    keys = [k for k in later[0] if isinstance(later[0][k], (int, float)) and not isinstance(later[0][k], bool)]
    out = {k: statistics.median(r[k] for r in later) for k in keys}
    out["first_frame_seconds"] = runs[0]["total_seconds"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--lights", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--frames", type=int, default=3)
    args = ap.parse_args(argv)
    settings = RenderSettings()
    for n in args.lights:
        s = run(args.width, args.height, n, args.frames, settings)
        print(f"{args.width}x{args.height}, {n} light(s), shadow {settings.shadow_samples} / ao "
              f"{settings.ao_samples} / spp {settings.spp}  (first frame {s['first_frame_seconds']:.2f} s)")
        for p in ("shadow", "ao", "object"):
            print(f"  {p:7s} {s[p + '_seconds']:7.3f} s  {s[p + '_pixels']:8.0f} px  "
                  f"{s[p + '_rays'] / 1e6:8.2f} Mrays  {s[p + '_rays_per_s'] / 1e6:6.2f} Mrays/s")
        print(f"  update  {s['scene_update_seconds']:7.3f} s")
        print(f"  total   {s['total_seconds']:7.3f} s  {s['rays'] / 1e6:8.2f} Mrays  "
              f"{s['rays_per_s'] / 1e6:6.2f} Mrays/s")


if __name__ == "__main__":
    main()
