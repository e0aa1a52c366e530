"""Reflection, refraction and Fresnel at a proxy point (Akleman Ch. 7.2–7.4), numpy only.

Notation of the book: N_S = (a, b, c) the unit normal (facing the eye), E the unit eye vector
(from the surface toward the eye; (0, 0, 1) for the book's parallel projection, per pixel for a
pinhole camera), η = η2/η1 the relative index of refraction (``qc:proxy:ior``; the camera is in
air, η1 = 1).

* Ch. 7.2 reflection: R = −E + 2(N·E)N; with E = (0, 0, 1) that is (2ac, 2bc, 2c² − 1). The book
  prints the last component as 1 − 2c², a sign typo (a face-on mirror, c = 1, must send the ray
  back toward the eye, R = E); qcusd uses R = −E + 2(N·E)N as printed above it.
* Ch. 7.3 transmission: T = −E/η + (cos θi/η − √((cos²θi − 1)/η² + 1)) N, cos θi = E·N — the
  standard refraction vector (book's formula is that, printed with its radicand rearranged).
  Total internal reflection (radicand < 0, only for η < 1) has no transmitted ray: T = R there.
  The refracted point is p′ = p + c·T·``qc:proxy:thickness`` and its ray goes along −E.
* Ch. 7.4 Fresnel: the book prints f_e = (cos θT − η cos θi)/(η cos θT + η cos θi). Its
  denominator plainly means cos θT + η cos θi — the textbook amplitude coefficient of the
  p-polarised (parallel) wave r_p — and since f_e is a Barycentric mixing weight in [0, 1] for
  the natural light of a photograph it must be the (unpolarised) reflectance, the mean of the two
  polarisations' reflectances: f_e = (r_s² + r_p²)/2 with r_s = (cos θi − η cos θT)/(cos θi +
  η cos θT) (((η−1)/(η+1))² at normal incidence, 1 at grazing; r_p² alone would vanish at
  Brewster's angle and drop the reflection at glass rims). cos θT = T·(−N).
"""

from __future__ import annotations

import numpy as np

from .vec import dot, unit

__all__ = ["reflect", "refract", "fresnel_fe", "cos_transmitted", "refracted_point"]


def reflect(normal: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """R = −E + 2(N·E)N (Ch. 7.2) for unit N, E (…, 3)."""
    n = np.asarray(normal, np.float64)
    e = np.asarray(eye, np.float64)
    return -e + 2.0 * dot(n, e)[..., None] * n


def _radicand(cos_i: np.ndarray, eta: np.ndarray) -> np.ndarray:
    return (cos_i * cos_i - 1.0) / (eta * eta) + 1.0


def refract(normal: np.ndarray, eye: np.ndarray, eta) -> np.ndarray:
    """T of Ch. 7.3 (unit, …, 3); T = R where there is total internal reflection."""
    n = np.asarray(normal, np.float64)
    e = np.asarray(eye, np.float64)
    eta = np.asarray(eta, np.float64)
    cos_i = dot(e, n)
    rad = _radicand(cos_i, eta)
    k = cos_i / eta - np.sqrt(np.maximum(rad, 0.0))
    t = -e / eta[..., None] + k[..., None] * n
    t = np.where((rad < 0.0)[..., None], reflect(n, e), t)
    return unit(t)


def cos_transmitted(cos_i, eta) -> np.ndarray:
    """cos θT = T·(−N) = √(1 − (1 − cos²θi)/η²) (NaN under total internal reflection)."""
    cos_i = np.asarray(cos_i, np.float64)
    rad = _radicand(cos_i, np.asarray(eta, np.float64))
    with np.errstate(invalid="ignore"):
        return np.where(rad >= 0.0, np.sqrt(np.maximum(rad, 0.0)), np.nan)


def fresnel_fe(cos_i, eta) -> np.ndarray:
    """f_e of Ch. 7.4 (typo fixed; unpolarised reflectance (r_s² + r_p²)/2), in [0, 1].

    ``cos_i`` = E·N (clipped to [0, 1]), ``eta`` = η2/η1. Total internal reflection gives 1.
    """
    cos_i = np.clip(np.asarray(cos_i, np.float64), 0.0, 1.0)
    eta = np.asarray(eta, np.float64)
    cos_t = cos_transmitted(cos_i, eta)
    with np.errstate(invalid="ignore", divide="ignore"):
        # the book: (cos θT − η cos θi)/(η cos θT + η cos θi); its denominator means
        # cos θT + η cos θi (the p-polarised amplitude r_p). A mixing weight for natural
        # (unpolarised) light is the mean of the two reflectances, (r_s² + r_p²)/2 — r_p² alone
        # vanishes at Brewster's angle and drops the rims' reflection.
        r_p = (cos_t - eta * cos_i) / (cos_t + eta * cos_i)
        r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
        f = 0.5 * (r_p * r_p + r_s * r_s)
    f = np.where(np.isfinite(cos_t), f, 1.0)
    return np.clip(np.nan_to_num(f, nan=1.0), 0.0, 1.0)


def refracted_point(position: np.ndarray, normal: np.ndarray, eye: np.ndarray, eta, c, thickness) -> np.ndarray:
    """p′ = p + c·T·thickness (Ch. 7.3): where the refracted ray leaves along −E."""
    t = refract(normal, eye, eta)
    s = np.asarray(c, np.float64) * np.asarray(thickness, np.float64)
    return np.asarray(position, np.float64) + s[..., None] * t
