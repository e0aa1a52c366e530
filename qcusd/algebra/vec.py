"""3-vector helpers on (..., 3) arrays, written per component or with einsum (np.cross,
np.linalg.norm and BLAS matmul are several times slower on plate-sized images)."""

from __future__ import annotations

import numpy as np

__all__: list[str] = []


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


def apply(m: np.ndarray, a: np.ndarray) -> np.ndarray:
    """m @ v for every 3-vector v of ``a`` (..., 3) and a 3x3 ``m`` (OpenBLAS matmul on
    (N, 3) @ (3, 3) is slow and spawns threads)."""
    return np.einsum("kj,...j->...k", m, a)


def norm(a: np.ndarray) -> np.ndarray:
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def unit(a: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return a / norm(a)[..., None]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)
