"""The progressive preview: the composite rendered at rising samples per pixel in a worker
process, so the page stays responsive, and a new edit cancels a stale render.

One worker at a time: :meth:`Preview.start` ends the one running (it renders a shot that is no
longer on disk) and starts another on the shot as it is now. Each pass sends PNG bytes of the
composite and its AOVs, and the report's numbers, over a pipe of its own (a terminated worker
can leave nothing half-written in a shared queue).
"""

from __future__ import annotations

import multiprocessing
import threading
import traceback
from dataclasses import dataclass, field

import numpy as np

#: the successive passes: (object samples per pixel, shadow samples, ambient samples); None
#: keeps the shot's own (qc:render:spp, qc:render:shadowSamples, qc:render:aoSamples)
STEPS = ((1, 16, 16), (4, 64, 32), (None, None, None))
#: seconds after the last edit before the preview starts
DEBOUNCE_S = 1.0


def _aov_images(frame) -> dict[str, np.ndarray]:
    """The AOVs the page's selector offers, as 8-bit RGB: the composite, each light's new
    visibility, ambient occlusion, the object over black, bounce and bleed (linear, as stored)."""
    from .images import rgb8

    layers = frame.layers
    result = frame.result  # in the plate's own colour, as the preview PNG (the EXR's layers are linear)
    out = {"comp": rgb8(result.comp[..., :3])}
    for i in range(result.aovs.shadow.shape[0]):  # by index, as the page names lights' passes
        out[f"shadow.L{i}"] = rgb8(result.aovs.shadow[i])
    out["ao.A"] = rgb8(result.aovs.ao)
    if result.obj is not None:
        out["obj"] = rgb8(result.obj[..., :3])
    for layer in ("bounce", "bleed"):
        if f"{layer}.R" in layers:
            out[layer] = rgb8(np.stack([layers[f"{layer}.{c}"] for c in "RGB"], -1))
    return out


def report_numbers(frame) -> tuple[dict, np.ndarray, np.ndarray]:
    """The report's checks (a) and (b) on a rendered frame (qcusd.report's functions), the
    changed region and the brightness ratio composite/plate."""
    from ..report.consistency import outside_proportionality, predicted_change, shadow_ratios

    shot, result = frame.shot, frame.result
    plate = result.plate[..., :3]
    a = result.aovs
    comp = result.comp[..., :3]
    changed = predicted_change(a.shadow, a.ao, result.obj[..., 3])
    shape = plate.shape[:2]
    regions = [sm.region > 0.5 if sm.region is not None else np.ones(shape, bool) for sm in shot.shadow_models]
    numbers = {"changed_pixels": int(changed.sum()), "total_pixels": int(changed.size),
               "proportionality_outside": outside_proportionality(comp, plate, changed)}
    try:
        numbers["shadow_ratios"] = shadow_ratios(comp, plate, a.shadow, a.ao, result.obj[..., 3], shot.lights,
                                                 shot.shadow_models, lambda k: regions[k])
    except Exception as exc:  # a model without colours yet: the numbers say so, the preview stands
        numbers["shadow_ratios"] = f"unavailable ({exc})"
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(plate > 1e-4, comp / plate, 1.0)
    return numbers, changed, ratio


def preview_stage(shot_path: str, shadow_samples: int | None, ao_samples: int | None):
    """The shot as an in-memory stage whose session layer lowers the sample counts (the shot
    file is not touched; qcusd.api renders a Usd.Stage as it is)."""
    from pxr import Usd, UsdRender

    from .. import schema as qc
    from ..reading.layers import open_stage

    stage = open_stage(shot_path)
    if shadow_samples is None and ao_samples is None:
        return stage
    stage.SetEditTarget(Usd.EditTarget(stage.GetSessionLayer()))
    prims = [p for p in stage.Traverse() if p.IsA(UsdRender.Settings) and bool(qc.RenderSettingsAPI(p))]
    if prims:
        prim = prims[0]
    else:
        prim = UsdRender.Settings.Define(stage, "/QcusdStudioPreview").GetPrim()
        qc.RenderSettingsAPI.Apply(prim)
    api = qc.RenderSettingsAPI(prim)
    if shadow_samples is not None:
        api.CreateShadowSamplesAttr().Set(int(shadow_samples))
    if ao_samples is not None:
        api.CreateAoSamplesAttr().Set(int(ao_samples))
    return stage


def _worker(shot_path: str, steps, conn) -> None:
    """The worker process: render each pass and send (spp, images, numbers)."""
    try:
        from ..api import render_frame
        from .images import png_bytes, ratio_image, tint

        for n, (spp, shadow_samples, ao_samples) in enumerate(steps):
            frame = render_frame(preview_stage(shot_path, shadow_samples, ao_samples), spp=spp)
            spp = n + 1  # the pass's number: the page shows its progress
            images = {k: png_bytes(v) for k, v in _aov_images(frame).items()}
            numbers, changed, ratio = report_numbers(frame)
            images["changed"] = png_bytes(tint(changed, "changed"))
            images["ratio"] = png_bytes(ratio_image(ratio))
            conn.send(("pass", spp, images, numbers))
        conn.send(("done", None, None, None))
    except Exception as exc:  # the page shows the one line; the server goes on
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        conn.send(("error", None, None, {"error": text, "trace": traceback.format_exc(limit=3)}))
    finally:
        conn.close()


@dataclass
class PreviewState:
    generation: int = 0
    spp: int = 0
    status: str = "idle"  # idle | scheduled | rendering | done | error | cancelled
    images: dict = field(default_factory=dict)
    numbers: dict = field(default_factory=dict)
    error: str | None = None


class Preview:
    """The one preview worker of a studio session."""

    def __init__(self, shot_path: str, steps=STEPS):
        self.shot_path = shot_path
        self.steps = tuple(steps)
        self.state = PreviewState()
        self._lock = threading.Lock()
        self._proc = None
        self._ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server
        self._timer = None

    def schedule(self, delay: float = DEBOUNCE_S) -> None:
        """Start a render ``delay`` seconds after the last call: a burst of edits (a drag, the
        wheel, clicks in a row) starts one worker, not one each. The running render is stale
        at once, so it is ended now."""
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._stop_locked()
            self.state.status, self.state.error = "scheduled", None
            self._timer = threading.Timer(delay, self.start)
            self._timer.daemon = True
            self._timer.start()

    def start(self) -> int:
        """Cancel the running render (if any) and start one of the shot as it is now."""
        with self._lock:
            self._stop_locked()
            self.state = PreviewState(generation=self.state.generation + 1, status="rendering")
            recv, send = self._ctx.Pipe(duplex=False)
            proc = self._ctx.Process(target=_worker, args=(self.shot_path, self.steps, send), daemon=True)
            proc.start()
            send.close()
            self._proc = proc
            gen = self.state.generation
        threading.Thread(target=self._collect, args=(gen, recv, proc), daemon=True).start()
        return gen

    def _collect(self, gen: int, conn, proc) -> None:
        try:
            while True:
                kind, spp, images, numbers = conn.recv()
                with self._lock:
                    if self.state.generation != gen:
                        return
                    if kind == "pass":
                        self.state.spp, self.state.images, self.state.numbers = spp, images, numbers
                    elif kind == "done":
                        self.state.status = "done"
                        return
                    else:
                        self.state.status, self.state.error = "error", numbers["error"]
                        return
        except (EOFError, OSError):
            with self._lock:
                if self.state.generation == gen and self.state.status == "rendering":
                    self.state.status, self.state.error = "error", "the preview worker stopped"
        finally:
            conn.close()
            proc.join(timeout=1)

    def _stop_locked(self) -> None:
        proc, self._proc = self._proc, None
        if proc is not None and proc.is_alive():
            proc.terminate()
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
            if self.state.status == "rendering":
                self.state.status = "cancelled"

    def stop(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            self._stop_locked()

    def status(self) -> dict:
        with self._lock:
            s = self.state
            return {"generation": s.generation, "spp": s.spp, "status": s.status, "error": s.error,
                    "aovs": sorted(s.images), "numbers": s.numbers}

    def image(self, name: str) -> bytes | None:
        with self._lock:
            return self.state.images.get(name)
