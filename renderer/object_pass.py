"""Pass 3, the CG object's primary pass: drives ``qc_aov`` with the plate camera's rays.

One wavefront over (candidate pixel × settings.spp) lanes — sample k of a pixel sits in stratum k
of a jittered √spp×√spp grid — through ``QcAovIntegrator.sample``; the per-sample values are then
reduced per pixel by name, each by its rule in the AOV table (``qcusd.aovs.SAMPLES``): coverage =
Σ weight / spp, depth = nearest visible hit, material = the visible hit nearest the pixel centre,
objlight / objlight.a = weight-averaged over the visible samples.
Large frames run the same kernel on chunks of pixels (results do not depend on the chunking).
"""

from __future__ import annotations

import numpy as np

from qcusd import aovs as table
from qcusd.backend import mitsuba
from qcusd.values import Camera

from .camera_rays import camera_rays
from .rng import LaneSampler, lane_rng
from .stratify import grid_sample

mi = mitsuba()
import drjit as dr  # noqa: E402

MAX_LANES = 1 << 21


def sample_columns(integrator, columns) -> dict[str, np.ndarray]:
    """qc_aov's per-sample outputs (in its ``aov_names`` order) by name."""
    return dict(zip(integrator.aov_names(), columns, strict=True))


def _trace_chunk(integrator, scene, camera: Camera, spp: int, key: int, gb: dict, pixels: np.ndarray):
    n_pix = len(pixels)
    lane = dr.arange(mi.UInt32, n_pix * spp)
    pix = dr.gather(mi.UInt32, mi.UInt32(np.ascontiguousarray(pixels, dtype=np.uint32)), lane // spp)
    k = lane % spp
    rng = lane_rng(key, pix, k)
    jitter = grid_sample(k, spp, mi.Point2f(rng.next_float32(), rng.next_float32()))
    px = mi.Float(pix % camera.width) + jitter.x
    py = mi.Float(pix // camera.width) + jitter.y
    ray = camera_rays(camera, px, py)
    hold_d = dr.gather(mi.Float, gb["holdout_depth"], pix)
    hold_c = dr.gather(mi.Float, gb["holdout_coverage"], pix)
    _, _, aovs = integrator.sample(scene, LaneSampler(rng), ray, None,
                                   dr.full(mi.Bool, True, n_pix * spp), hold_d, hold_c)
    centre = dr.square(jitter.x - 0.5) + dr.square(jitter.y - 0.5)
    dr.eval(*aovs, centre)
    cols = sample_columns(integrator, (np.asarray(a, dtype=np.float32).reshape(n_pix, spp) for a in aovs))
    return cols, np.asarray(centre, dtype=np.float32).reshape(n_pix, spp)


def trace_object(integrator, scene, camera: Camera, spp: int, key: int, gb: dict,
                 pixels: np.ndarray, n_lights: int) -> tuple[dict, int]:
    """Per-pixel object AOVs of the candidate ``pixels`` and the rays traced."""
    per_chunk = max(1, MAX_LANES // spp)
    parts = [_trace_chunk(integrator, scene, camera, spp, key, gb, pixels[s:s + per_chunk])
             for s in range(0, len(pixels), per_chunk)]
    cols = {name: np.concatenate([p[0][name] for p in parts]) for name in parts[0][0]}
    centre = np.concatenate([p[1] for p in parts])
    out = reduce_samples(cols, centre, spp, n_lights)
    return out, int(cols[table.RAYS].sum(dtype=np.float64))


def reduce_samples(cols: dict[str, np.ndarray], centre: np.ndarray, spp: int, n_lights: int) -> dict:
    """Per-pixel values from qc_aov's per-sample outputs by name (each (P, spp)), keyed by the AOV
    table's ``Sample.key``, each by its rule: coverage = Σ weight / spp, depth = nearest visible
    hit, material = the visible hit nearest the pixel centre, objlight / objlight.a =
    weight-averaged over the visible samples (a per-light output: a list, one per light)."""
    weight = cols[table.WEIGHT]
    n_pix = weight.shape[0]
    visible = weight > 0
    any_vis = visible.any(axis=1)
    wsum = weight.sum(axis=1, dtype=np.float32)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(wsum > 0, 1.0 / np.where(wsum > 0, wsum, 1.0), 0.0).astype(np.float32)
    best = np.argmin(np.where(visible, centre, np.inf), axis=1)
    rows = np.arange(n_pix)

    def reduce(s: table.Sample, x: np.ndarray) -> np.ndarray:
        if s.reduce == table.COVERAGE:
            v = wsum / np.float32(spp)
        elif s.reduce == table.NEAREST:
            v = np.where(visible, x, np.inf).min(axis=1)
        elif s.reduce == table.CENTRE:
            v = np.where(any_vis, x[rows, best], s.miss)
        elif s.reduce == table.WEIGHTED:
            v = (x * weight).sum(axis=1, dtype=np.float32) * inv
        else:
            raise ValueError(f"qc_aov output {s.name}: no per-pixel reduction {s.reduce!r}")
        return v.astype(s.dtype)

    out = {}
    for s in table.SAMPLES:
        if s.key is None:
            continue
        values = [reduce(s, cols[name]) for name in s.names(n_lights)]
        out[s.key] = values if s.per_light else np.stack(values, axis=-1) if s.channels else values[0]
    return out
