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
* Beyond the book, solid glass (``qc:proxy:glass = "solid"``): :func:`cross_interface` is one
  smooth interface crossed from either side (Snell with η = η_beyond/η_here, f_e of that
  interface, total internal reflection), :func:`solid_path` follows rays through a closed solid:
  in by Snell, intersected from inside, out by Snell (or internally reflected, up to
  :data:`MAX_INTERNAL_BOUNCES` times), the transmitted weights 1 − f_e of the two crossings
  multiplied.
"""

from __future__ import annotations

import numpy as np

from .vec import dot, unit

__all__ = ["reflect", "refract", "fresnel_fe", "mixing_weight", "cos_transmitted", "refracted_point", "cross_interface",
           "solid_path", "MAX_INTERNAL_BOUNCES", "PATH_LEFT", "PATH_TRAPPED", "PATH_LOST", "PATH_REFLECTED"]

#: total internal reflections followed inside a solid; a ray still inside after them carries no light
MAX_INTERNAL_BOUNCES = 4
#: :func:`solid_path` status per ray: left the solid / still inside after MAX_INTERNAL_BOUNCES
#: internal reflections / no exit found (a numerically missed surface) / reflected at the entry
#: (η < 1 only)
PATH_LEFT, PATH_TRAPPED, PATH_LOST, PATH_REFLECTED = 0, 1, 2, 3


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


def cross_interface(direction: np.ndarray, normal: np.ndarray, eta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A ray of unit ``direction`` (…, 3) crossing a smooth interface with unit ``normal`` (either
    orientation) into a medium of relative index ``eta`` = η_beyond/η_here (beyond the book: the
    exit from glass is η = 1/ior). Returns the new unit direction (Ch. 7.3's T, or the mirror
    direction R under total internal reflection), the transmitted weight 1 − f_e (Ch. 7.4; 0 under
    total internal reflection) and the total-internal-reflection mask."""
    d = np.asarray(direction, np.float64)
    n = np.asarray(normal, np.float64)
    eta = np.broadcast_to(np.asarray(eta, np.float64), d.shape[:-1])
    n = np.where((dot(n, d) > 0.0)[..., None], -n, n)  # the normal on the incoming side
    e = -d
    cos_i = np.clip(dot(e, n), 0.0, 1.0)
    tir = _radicand(cos_i, eta) < 0.0
    return refract(n, e, eta), np.where(tir, 0.0, 1.0 - fresnel_fe(cos_i, eta)), tir


def solid_path(origin: np.ndarray, direction: np.ndarray, normal: np.ndarray, eta, intersect, *,
               max_bounces: int = MAX_INTERNAL_BOUNCES, eps: float = 2e-5):
    """Rays through a closed solid of relative index ``eta`` (air outside; beyond the book, the
    solid glass of ``qc:proxy:glass``).

    ``origin`` (N, 3) the entry points on the surface, ``direction`` (N, 3) the incoming unit
    directions, ``normal`` (N, 3) the surface normal there (either orientation).
    ``intersect(o, d) -> (t, n)``: the nearest hit t > 0 (inf where none) of rays o + t·d with the
    solid's surface and its normal (either orientation) — the caller's geometry.

    Returns ``(exit_point, exit_direction, weight, status)``: where a ray left the solid and in
    which direction, its transmitted weight Π(1 − f_e) over the entry and the exit (an internal
    reflection under total internal reflection weighs 1), and its status (``PATH_LEFT``; or
    ``PATH_TRAPPED`` after ``max_bounces`` internal reflections, ``PATH_LOST`` when no exit is
    found, ``PATH_REFLECTED`` when the entry itself reflects — these carry weight 0 and keep
    their last point and direction). Each new segment starts ``eps``·(1 + |p|∞) along its
    direction (off the surface it leaves).
    """
    p = np.array(origin, np.float64).reshape(-1, 3)
    n_rays = len(p)
    eta = np.broadcast_to(np.asarray(eta, np.float64), (n_rays,))
    d, w, tir = cross_interface(np.asarray(direction, np.float64).reshape(-1, 3),
                                np.asarray(normal, np.float64).reshape(-1, 3), eta)
    status = np.where(tir, PATH_REFLECTED, PATH_TRAPPED)
    inside = ~tir
    for _ in range(max_bounces + 1):
        idx = np.flatnonzero(inside)
        if len(idx) == 0:
            break
        start = p[idx] + (eps * (1.0 + np.abs(p[idx]).max(axis=1)))[:, None] * d[idx]
        t, n_hit = intersect(start, d[idx])
        t = np.asarray(t, np.float64)
        lost = ~np.isfinite(t)
        status[idx[lost]] = PATH_LOST
        inside[idx[lost]] = False
        idx, start, t, n_hit = idx[~lost], start[~lost], t[~lost], np.asarray(n_hit, np.float64)[~lost]
        p[idx] = start + t[:, None] * d[idx]
        d_new, w_new, tir_new = cross_interface(d[idx], n_hit, 1.0 / eta[idx])
        d[idx] = d_new
        w[idx] *= np.where(tir_new, 1.0, w_new)  # an internal reflection keeps all the light
        left = idx[~tir_new]
        status[left] = PATH_LEFT
        inside[left] = False
    w = np.where(status == PATH_LEFT, w, 0.0)
    return p, d, w, status


def mixing_weight(normal, view, ior, reflectance, refraction, reflection, valid) -> np.ndarray:
    """The per-pixel mixing weight f of Ch. 7.4 (H, W) float64: f_e (:func:`fresnel_fe`, with
    cos θi = N·E) on refraction receivers, the mirror's reflectance (Ch. 14) on reflection-only
    receivers, 0 elsewhere. ``normal`` (H, W, 3) is normalised here where ``valid`` (else
    (0, 0, 1)); ``ior`` ≤ 0 or NaN counts as 1; ``refraction``/``reflection``/``valid`` are (H, W)
    masks. Computed once per shot by the proxy stage (``GBuffer.fresnel``)."""
    n = np.asarray(normal, np.float64)
    valid = np.asarray(valid, bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    valid = valid & np.all(np.isfinite(n), axis=-1)
    n = np.where(valid[..., None], n, np.array([0.0, 0.0, 1.0]))
    shape = valid.shape
    cos_i = np.einsum("ij,ij->i", n.reshape(-1, 3), np.asarray(view, np.float64).reshape(-1, 3)).reshape(shape)
    flat = lambda a: np.nan_to_num(np.asarray(a, np.float64), nan=0.0)  # noqa: E731
    eta = np.where(flat(ior) > 0, flat(ior), 1.0)
    fe = fresnel_fe(cos_i, eta)
    refr = valid & np.asarray(refraction, bool)
    refl = valid & np.asarray(reflection, bool)
    return np.where(refr, fe, np.where(refl, flat(reflectance), 0.0))
