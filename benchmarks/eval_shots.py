"""Render every bundled shot that has ground truth and print its ``qcusd eval`` rows.

    python benchmarks/eval_shots.py [--out /tmp/qcusd_eval] [SHOT ...]

A shot has ground truth when its folder holds ``truth.png``, ``plate.png`` and
``truth_object_mask.png`` (the path-traced scene with and without the CG object, and the
object's pixels). The markdown tables it prints are the ones in the README: PSNR per shot, then
the error budget (``qcusd eval``'s split of the changed region by geometry, from the frame's
EXR; see qcusd/evaluate.py): per part the composite's PSNR (dB), its share of the composite's
squared error over the changed region, and the part's pixel count.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SHOTS = os.path.join(os.path.dirname(HERE), "shots")


def main(argv=None) -> int:
    from qcusd.cli import main as qcusd
    from qcusd.evaluate import PARTS, evaluate, geometry_from_exr
    from qcusd.imageio import read_image
    from qcusd.shot import open_shot

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shots", nargs="*", help="shot folder names (default: all with truth)")
    ap.add_argument("--out", default="/tmp/qcusd_eval")
    args = ap.parse_args(argv)
    names = args.shots or sorted(
        os.path.basename(os.path.dirname(p)) for p in glob.glob(os.path.join(SHOTS, "*", "truth_object_mask.png"))
        if os.path.isfile(os.path.join(os.path.dirname(p), "shot.usda")))
    print("| shot | changed px | composite frame / changed | paste frame / changed | plate frame / changed "
          "| gain over paste (changed) |")
    print("|---|---|---|---|---|---|")
    budgets = []
    for name in names:
        folder = os.path.join(SHOTS, name)
        shot = open_shot(os.path.join(folder, "shot.usda"))
        frame = shot.frames[0]
        out = os.path.join(args.out, name)
        if qcusd(["render", os.path.join(folder, "shot.usda"), "-o", out, "--frames", f"{frame:g}", "-q"]) != 0:
            print(f"| {name} | render failed | | | | |")
            continue
        comp = read_image(os.path.join(out, f"{shot.frame_name(frame)}.png"), channels=3)
        truth = read_image(os.path.join(folder, "truth.png"), channels=3)
        plate = read_image(os.path.join(folder, "plate.png"), channels=3)
        obj = read_image(os.path.join(folder, "truth_object_mask.png"))[..., 0] > 0.5
        geometry = geometry_from_exr(os.path.join(out, f"{shot.frame_name(frame)}.exr"), truth.shape[:2])
        r = evaluate(comp, truth, plate, obj, geometry)
        budgets.append((name, r))
        c, pa, pl = r.row("composite"), r.row("paste"), r.row("plate")
        print(f"| {name} | {r.changed_pixels} | {c.psnr_frame:.2f} / **{c.psnr_changed:.2f}** | "
              f"{pa.psnr_frame:.2f} / {pa.psnr_changed:.2f} | {pl.psnr_frame:.2f} / {pl.psnr_changed:.2f} | "
              f"+{c.psnr_changed - pa.psnr_changed:.1f} dB |", flush=True)
    print()
    print("| shot | " + " | ".join(PARTS) + " |")
    print("|---|" + "---|" * len(PARTS))
    for name, r in budgets:
        cells = []
        for part in PARTS:
            p = next((p for p in r.parts if p.name == part), None)
            if p is None:
                cells.append("n/a")
            elif p.pixels == 0:
                cells.append("— (0 px)")
            else:
                cells.append(f"{p.psnr['composite']:.1f} dB, {100 * p.share['composite']:.0f}% ({p.pixels} px)")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
