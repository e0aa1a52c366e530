"""Robust plane fits to 3-D points (``qcusd proxy plane``, ``qcusd place``).

A depth map of a table holds the table and whatever stands on it, with sensor noise and
dropouts, so a least-squares plane is pulled off by the objects. The fit is RANSAC (the plane
through three random points with the most points within ``threshold``) followed by iteratively
reweighted least squares with Tukey's biweight on the point-plane distance (scale from the
median absolute deviation), which keeps the RANSAC consensus but not its three-point noise.
Numpy only: the libraries that offer RANSAC (scikit-learn's RANSACRegressor, scikit-image's
``measure.ransac``) fit y = f(x) or need the plane model written anyway, and would pull in a
large dependency for forty lines.

The plane is ``n · p + d = 0`` with ``n`` a unit normal, oriented toward ``toward`` (the camera)
when given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import AuthoringError

#: RANSAC trials: with 3-point samples and half the points inliers, 400 trials miss the plane
#: with probability (1 − 0.5³)^400 ≈ 1e-23
RANSAC_ITERATIONS = 400
#: Tukey biweight tuning constant (95 % efficiency under Gaussian noise) and IRLS iterations
TUKEY_C = 4.685
IRLS_ITERATIONS = 20
#: MAD → standard deviation for Gaussian noise
MAD_SCALE = 1.4826


@dataclass(frozen=True)
class PlaneFit:
    """A fitted plane ``normal · p + offset = 0`` and how well the points support it.

    ``inlier_fraction``: points within the RANSAC ``threshold`` of the final plane; ``rms``: over
    all points; ``sigma``: the robust noise scale (MAD); ``inlier_rms``: over points within 3σ."""

    normal: np.ndarray
    offset: float
    centroid: np.ndarray
    points: int
    threshold: float
    inlier_fraction: float
    rms: float
    sigma: float
    inlier_rms: float

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance of points ``p`` (..., 3) from the plane (positive on the normal's side)."""
        return np.asarray(p, np.float64) @ self.normal + self.offset

    def as_dict(self) -> dict:
        return {"normal": [float(v) for v in self.normal], "offset": float(self.offset),
                "centroid": [float(v) for v in self.centroid], "points": self.points,
                "threshold": self.threshold, "inlier_fraction": self.inlier_fraction, "rms": self.rms,
                "sigma": self.sigma, "inlier_rms": self.inlier_rms}


def _finite_points(points) -> np.ndarray:
    p = np.asarray(points, np.float64).reshape(-1, 3)
    return p[np.all(np.isfinite(p), axis=1)]


def _orient(n: np.ndarray, d: float, centroid: np.ndarray, toward) -> tuple[np.ndarray, float]:
    if toward is not None and np.dot(n, np.asarray(toward, np.float64) - centroid) < 0:
        return -n, -d
    return n, d


def _summary(p: np.ndarray, n: np.ndarray, d: float, c: np.ndarray, threshold: float) -> PlaneFit:
    res = p @ n + d
    sigma = float(MAD_SCALE * np.median(np.abs(res - np.median(res))))
    inl = np.abs(res) <= 3.0 * sigma if sigma > 0 else np.abs(res) <= threshold
    return PlaneFit(n, float(d), c, int(len(p)), float(threshold), float(np.mean(np.abs(res) < threshold)),
                    float(np.sqrt(np.mean(res ** 2))), sigma,
                    float(np.sqrt(np.mean(res[inl] ** 2))) if inl.any() else 0.0)


def fit_plane(points, *, threshold: float, iterations: int = RANSAC_ITERATIONS, seed: int = 0,
              toward=None) -> PlaneFit:
    """RANSAC then Tukey-biweight IRLS (module docstring) on ``points`` (N, 3); non-finite points
    are dropped. ``threshold``: the inlier distance (world units). Deterministic for a ``seed``."""
    p = _finite_points(points)
    if not (np.isfinite(threshold) and threshold > 0):
        raise AuthoringError(f"plane fit: threshold {threshold} (expected a distance > 0)")
    if len(p) < 3:
        raise AuthoringError(f"plane fit: {len(p)} points with depth (expected at least 3)")
    rng = np.random.default_rng(seed)
    best = (-1, None, 0.0)
    for _ in range(int(iterations)):
        a, b, c = p[rng.choice(len(p), 3, replace=False)]
        nrm = np.cross(b - a, c - a)
        length = np.linalg.norm(nrm)
        if length < 1e-12:
            continue
        nrm /= length
        count = int((np.abs(p @ nrm - nrm @ a) < threshold).sum())
        if count > best[0]:
            best = (count, nrm, -nrm @ a)
    if best[1] is None:
        raise AuthoringError(f"plane fit: the {len(p)} points are collinear (expected points spanning a plane)")
    _, n, d = best
    c = p.mean(0)
    for _ in range(IRLS_ITERATIONS):  # Tukey biweight IRLS on the point-plane distance
        res = p @ n + d
        sigma = MAD_SCALE * np.median(np.abs(res - np.median(res)))
        if not sigma > 0:
            break  # exactly planar consensus: RANSAC's plane is the answer
        w = np.clip(1.0 - (res / (TUKEY_C * sigma)) ** 2, 0.0, None) ** 2
        c = (w[:, None] * p).sum(0) / w.sum()
        q = (p - c) * np.sqrt(w)[:, None]
        n = np.linalg.svd(q, full_matrices=False)[2][-1]
        d = -n @ c
    n, d = _orient(n, float(d), c, toward)
    return _summary(p, n, d, c, threshold)


def plane_through(points, *, toward=None) -> PlaneFit:
    """The plane through exactly three points (3, 3); AuthoringError when they are collinear."""
    p = _finite_points(points)
    if len(p) != 3:
        raise AuthoringError(f"plane through points: {len(p)} points with depth (expected 3)")
    n = np.cross(p[1] - p[0], p[2] - p[0])
    length = np.linalg.norm(n)
    scale = max(np.linalg.norm(p[1] - p[0]), np.linalg.norm(p[2] - p[0]), 1e-300)
    if length < 1e-9 * scale * scale:
        raise AuthoringError("plane through points: the three points are collinear (expected a triangle)")
    n = n / length
    c = p.mean(0)
    n, d = _orient(n, float(-n @ c), c, toward)
    return PlaneFit(n, d, c, 3, 0.0, 1.0, 0.0, 0.0, 0.0)


def plane_frame(normal, right, yaw_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A right-handed frame (x, y, z) on a plane: y = ``normal``, x = ``right`` projected into the
    plane (the camera's right, so an object faces the camera at yaw 0), turned by ``yaw_deg``
    about y (counter-clockwise seen from above)."""
    y = np.asarray(normal, np.float64)
    y = y / np.linalg.norm(y)
    r = np.asarray(right, np.float64)
    x = r - (r @ y) * y
    if np.linalg.norm(x) < 1e-6:  # looking straight down the normal: any in-plane axis
        x = np.cross(y, [0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.cross(y, [1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    z = np.cross(x, y)
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    return c * x - s * z, y, s * x + c * z
