"""Render every bundled shot that has ground truth and print its ``qcusd eval`` rows.

    python benchmarks/eval_shots.py [--out /tmp/qcusd_eval] [--effects] [SHOT ...]

A shot has ground truth when its folder holds ``truth.png``, ``plate.png`` and
``truth_object_mask.png`` (the path-traced scene with and without the CG object, and the
object's pixels). The markdown tables it prints are the ones in the README: PSNR per shot, then
the error budget (``qcusd eval``'s split of the changed region by geometry, from the frame's
EXR; see qcusd/evaluate.py): per part the composite's PSNR (dB), its share of the composite's
squared error over the changed region, and the part's pixel count.

``--effects`` adds a third table, before/after for each effect issue 13 added: every shot is
rendered again from a copy of its folder with the effect turned off — "book": no light between
the real scene and the object (``qc:render:bounce = false``) and the book's F (every material's
``qc:illuminationForm = "segment"``); "+ ray form": the materials' authored forms; "all": the
shot as it is (+ bounce light on the object and colour bleeding). For a shot with a solid glass
proxy, also "shell": its solid proxies traced as the book's thin shell. Changed-region PSNR, dB.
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
    ap.add_argument("--effects", action="store_true", help="also the before/after table of each effect")
    ap.add_argument("--adaptive", action="store_true",
                    help="also adaptive shadow sampling against every sample everywhere (dB and render time)")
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
    if args.effects:
        print()
        print("| shot | book | + ray form | all (+ bounce, bleeding) | solid glass as shell |")
        print("|---|---|---|---|---|")
        for name, r in budgets:
            book = _variant_psnr(name, args.out, bounce=False, form="segment")
            ray = _variant_psnr(name, args.out, bounce=False)
            shell = _variant_psnr(name, args.out, glass="shell") if _has_solid_glass(name) else None
            print(f"| {name} | {book:.2f} | {ray:.2f} | **{r.row('composite').psnr_changed:.2f}** | "
                  f"{'—' if shell is None else f'{shell:.2f}'} |", flush=True)
    if args.adaptive:
        print()
        print("| shot | every sample: dB, s | adaptive: dB, s | change |")
        print("|---|---|---|---|")
        for name, _ in budgets:
            (full, t_full), (adapt, t_adapt) = (_variant_psnr(name, args.out, adaptive=False, timed=True),
                                                _variant_psnr(name, args.out, adaptive=True, timed=True))
            print(f"| {name} | {full:.2f}, {t_full:.1f} | {adapt:.2f}, {t_adapt:.1f} | {adapt - full:+.2f} dB |",
                  flush=True)
    return 0


def _has_solid_glass(name: str) -> bool:
    from qcusd.shot import open_shot
    from qcusd.values import Receives

    return any(getattr(p, "glass", None) == "solid" and int(p.receives) & int(Receives.REFRACTION)
               for p in open_shot(os.path.join(SHOTS, name, "shot.usda")).proxies)


def _variant_psnr(name: str, out: str, *, bounce: bool | None = None, form: str | None = None,
                  glass: str | None = None, adaptive: bool | None = None, timed: bool = False):
    """Changed-region PSNR of the shot rendered from a copy with the given effects changed (and,
    ``timed``, the render's wall time in seconds, in-process: imports and JIT cache warm)."""
    import shutil
    import tempfile
    import time

    from pxr import Usd, UsdRender

    from qcusd import schema as qc
    from qcusd.cli import main as qcusd
    from qcusd.evaluate import evaluate
    from qcusd.imageio import read_image
    from qcusd.shot import open_shot

    src = os.path.join(SHOTS, name)
    with tempfile.TemporaryDirectory() as tmp:
        # beside a copy of shots/_assets, for shots that reference ../_assets
        folder = os.path.join(tmp, name)
        shutil.copytree(src, folder)
        if os.path.isdir(os.path.join(SHOTS, "_assets")):
            os.symlink(os.path.join(SHOTS, "_assets"), os.path.join(tmp, "_assets"))
        path = os.path.join(folder, "shot.usda")
        stage = Usd.Stage.Open(path)
        for prim in list(stage.Traverse()):
            schemas = prim.GetAppliedSchemas()
            if form is not None and "QcBarycentricMaterialAPI" in schemas:
                qc.BarycentricMaterialAPI(prim).CreateIlluminationFormAttr(form)
            if glass is not None and "QcProxyAPI" in schemas:
                api = qc.ProxyAPI(prim)
                if api.GetGlassAttr().Get() == "solid" or (not api.GetGlassAttr().HasAuthoredValue()):
                    api.CreateGlassAttr(glass)
        if bounce is not None or adaptive is not None:
            settings = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings)]
            prim = settings[0] if settings else UsdRender.Settings.Define(stage, "/Render/Settings").GetPrim()
            api = qc.RenderSettingsAPI.Apply(prim)
            if bounce is not None:
                api.CreateBounceAttr(bounce)
            if adaptive is not None:
                api.CreateAdaptiveAttr(adaptive)
        stage.Save()
        shot = open_shot(path)
        frame = shot.frames[0]
        dest = os.path.join(out, "variants", name)
        t0 = time.perf_counter()
        if qcusd(["render", path, "-o", dest, "--frames", f"{frame:g}", "-q"]) != 0:
            return (float("nan"), float("nan")) if timed else float("nan")
        seconds = time.perf_counter() - t0
        comp = read_image(os.path.join(dest, f"{shot.frame_name(frame)}.png"), channels=3)
    truth = read_image(os.path.join(src, "truth.png"), channels=3)
    plate = read_image(os.path.join(src, "plate.png"), channels=3)
    obj = read_image(os.path.join(src, "truth_object_mask.png"))[..., 0] > 0.5
    psnr = evaluate(comp, truth, plate, obj).row("composite").psnr_changed
    return (psnr, seconds) if timed else psnr


if __name__ == "__main__":
    sys.exit(main())
