"""A directional light from shadow correspondences (Akleman, Ch. 8.2).

Each correspondence joins a sharp occluder point o_k to its shadow s_k in the plate; the line
through them is the projection of a shadow ray. Two hypotheses:

* **parallel** — the projected rays are parallel (the light direction is parallel to the image
  plane): n_L = (cos θ, sin θ, 0) in camera space, θ the lines' common direction;
* **converging** — they meet in a vanishing point (A, B) (relative to the principal point,
  +Y up); with the focal length f in pixels, n_L = (A, B, f)/‖(A, B, f)‖ in the book's camera
  frame, whose z axis points *into* the scene. qcusd's camera space is USD's (+Z toward the
  viewer), so the book's (a, b, c) is (a, b, −c) here.

The book's formula fixes the line, not which way along it the light is. The light is where
the shadow ray comes from: moving from the shadow point toward the occluder moves toward the
light. For the parallel case that picks the sign of (cos θ, sin θ); for the converging case,
the projection of a point moving toward the light approaches the vanishing point when the
light is in front of the camera (n_L·(−Z) > 0, a back-lit scene) and recedes from it when the
light is behind the camera — so n_L = +(A, B, −f)/‖·‖ when the occluders lie on the vanishing
point's side of their shadows, and −(A, B, −f)/‖·‖ otherwise.

Pixels: (x, y) = (column, row) from the top-left; camera-plane coordinates are
X = x − cx, Y = cy − y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qcusd.exceptions import QcusdError

__all__ = ["LightFit", "angle_between", "fit_directional_light"]

#: How much worse (px) the parallel fit may be than the vanishing point's and still win: the
#: vanishing point has two more degrees of freedom, so it always fits at least as well (with
#: two pairs, exactly); an improvement within the click accuracy is no evidence.
CLICK_NOISE_PX = 1.0


@dataclass(frozen=True)
class LightFit:
    """The result of :func:`fit_directional_light` (directions in camera space, unit)."""

    direction: np.ndarray  # the chosen hypothesis
    hypothesis: str  # "parallel" | "converging"
    parallel_direction: np.ndarray
    converging_direction: np.ndarray | None  # None when the lines have no finite meeting point
    vanishing_point: tuple[float, float] | None  # (A, B), camera-plane pixels, +Y up
    residual_parallel: float  # RMS distance (px) of the points from the best parallel lines
    residual_converging: float | None  # RMS distance (px) of the points from the lines through V
    spread_deg: float  # the largest angle between a line and the lines' mean direction
    hypotheses_angle_deg: float | None  # the angle between the two hypotheses' directions
    focal: float | None

    def as_dict(self) -> dict:
        f = lambda v: None if v is None else [float(x) for x in v]
        return {"hypothesis": self.hypothesis, "direction_camera": f(self.direction),
                "parallel_direction": f(self.parallel_direction),
                "converging_direction": f(self.converging_direction),
                "vanishing_point": f(self.vanishing_point), "focal": self.focal,
                "residual_parallel_px": self.residual_parallel,
                "residual_converging_px": self.residual_converging, "spread_deg": self.spread_deg,
                "hypotheses_angle_deg": self.hypotheses_angle_deg}


def angle_between(a, b) -> float:
    """The angle in degrees between two vectors."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(max(-1.0, min(1.0, float(c)))))


def fit_directional_light(occluders, shadows, *, principal_point=(0.0, 0.0), focal: float | None = None,
                          hypothesis: str | None = None, noise_px: float = CLICK_NOISE_PX) -> LightFit:
    """Fit the light direction to occluder/shadow pixel pairs (≥ 2).

    ``focal`` (pixels) is needed for the converging hypothesis; without it (an orthographic
    camera) the lines are parallel by construction and only that hypothesis is made.
    ``hypothesis`` forces "parallel" or "converging"; by default the hypothesis is chosen by
    residual: parallel when parallel lines fit the points no worse than the vanishing point does
    plus ``noise_px`` (the click accuracy), else converging. (An earlier rule let the lines'
    angular spread decide, so a few pixels of clicking flipped a good parallel fit to a
    converging one with twice its residual.)
    """
    o = np.asarray(occluders, np.float64).reshape(-1, 2)
    s = np.asarray(shadows, np.float64).reshape(-1, 2)
    if o.shape != s.shape or len(o) < 2:
        raise QcusdError(f"{len(o)} correspondence(s): expected at least 2 occluder:shadow pairs")
    if not (np.isfinite(o).all() and np.isfinite(s).all()):
        raise QcusdError("correspondences: expected finite pixel coordinates")
    cx, cy = principal_point
    # camera-plane coordinates, +Y up
    O = np.stack([o[:, 0] - cx, cy - o[:, 1]], 1)
    S = np.stack([s[:, 0] - cx, cy - s[:, 1]], 1)
    d = O - S  # from the shadow toward the occluder: toward the light
    lengths = np.linalg.norm(d, axis=1)
    if np.any(lengths < 1e-9):
        k = int(np.argmin(lengths))
        raise QcusdError(f"correspondence {k}: occluder and shadow are the same pixel (expected two points)")
    u = d / lengths[:, None]

    # parallel: the mean direction (weighted by length: long lines are better measured)
    mean = (u * lengths[:, None]).sum(0)
    if np.linalg.norm(mean) < 1e-9:
        raise QcusdError("correspondences point in opposite directions (expected shadows on one side)")
    mean /= np.linalg.norm(mean)
    spread = max(angle_between(np.r_[ui, 0], np.r_[mean, 0]) for ui in u)
    normal = np.array([-mean[1], mean[0]])
    mid = 0.5 * (O + S)
    # each pair's two points against the line of the mean direction through their midpoint
    res_par = float(np.sqrt(np.mean((((O - mid) @ normal) ** 2 + ((S - mid) @ normal) ** 2) / 2.0)))
    parallel = np.array([mean[0], mean[1], 0.0])

    conv = vp = None
    res_conv = None
    if focal is not None and focal > 0:
        # least squares: minimise Σ (n_k · (V − S_k))² over V
        # Each line's direction is known to about (pixel noise / its length) radians, so its
        # distance to V is uncertain by ∝ |V − midpoint| / length: weight by the inverse square
        # (iteratively reweighted; the first pass weights by length²).
        n = np.stack([-u[:, 1], u[:, 0]], 1)
        V = None
        wts = lengths ** 2
        for _ in range(5):
            A = (n * wts[:, None]).T @ n
            b = (n * (wts * (n * S).sum(1))[:, None]).sum(0)
            if np.linalg.cond(A) >= 1e10:
                V = None
                break
            V = np.linalg.solve(A, b)
            dist = np.linalg.norm(V - mid, axis=1)
            wts = (lengths / np.maximum(dist, lengths)) ** 2
        if V is not None:
            vp = (float(V[0]), float(V[1]))
            # the same measure as the parallel residual: each pair's two points against the
            # line through V and the pair's midpoint
            to_mid = mid - V
            nv = np.stack([-to_mid[:, 1], to_mid[:, 0]], 1)
            nv /= np.maximum(np.linalg.norm(nv, axis=1, keepdims=True), 1e-300)
            res_conv = float(np.sqrt(np.mean(((((O - mid) * nv).sum(1)) ** 2
                                              + (((S - mid) * nv).sum(1)) ** 2) / 2.0)))
            toward = np.sign(np.sum(((V - S) * d).sum(1)))  # occluders on V's side of their shadows?
            toward = 1.0 if toward >= 0 else -1.0
            vec = np.array([V[0], V[1], -float(focal)]) * toward
            conv = vec / np.linalg.norm(vec)
    elif hypothesis == "converging":
        raise QcusdError("converging hypothesis: needs a focal length (qc:light:focal or a perspective camera)")

    if hypothesis is None:
        # by residual: parallel unless the vanishing point explains the points clearly better
        # than parallel lines do (by more than the click noise)
        parallel_ok = conv is None or res_par <= res_conv + noise_px
        hypothesis = "parallel" if parallel_ok else "converging"
    if hypothesis == "converging" and conv is None:
        raise QcusdError("converging hypothesis: the lines are parallel (no finite vanishing point)")
    chosen = parallel if hypothesis == "parallel" else conv
    return LightFit(chosen, hypothesis, parallel, conv, vp, res_par, res_conv, spread,
                    None if conv is None else angle_between(parallel, conv), focal)
