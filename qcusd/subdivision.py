"""Catmull–Clark refinement of polygon meshes, in numpy.

A UsdGeom.Mesh whose ``subdivisionScheme`` is ``catmullClark`` (USD's fallback) describes the
limit surface of its control cage, not the cage itself; rendering the cage would facet the
object and misplace its silhouette and shadow. qcusd refines such meshes a few levels before
triangulating. Boundary edges follow the usual crease rules (edge point = midpoint, boundary
vertex = ¾·P + ⅛·(its two boundary neighbours)); corners and non-manifold vertices stay put.
USD's creases, corners and holes are not interpreted (documented limitation).
"""

from __future__ import annotations

import numpy as np


def catmull_clark(points: np.ndarray, counts: np.ndarray, indices: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Catmull–Clark step: (points, faceVertexCounts, faceVertexIndices) of the quad mesh.

    Faces with fewer than 3 vertices are dropped. Output faces keep the input's winding.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    counts = np.asarray(counts, dtype=np.int64)
    idx = np.asarray(indices, dtype=np.int64)
    keep = counts >= 3
    if not np.all(keep):
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        idx = np.concatenate([idx[s:s + c] for s, c in zip(starts[keep], counts[keep])]) if keep.any() \
            else np.zeros(0, np.int64)
        counts = counts[keep]
    n_v, n_f = len(p), len(counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    face = np.repeat(np.arange(n_f), counts)  # face of each half-edge
    pos = np.arange(len(idx)) - np.repeat(starts, counts)
    nxt = np.repeat(starts, counts) + (pos + 1) % np.repeat(counts, counts)
    prv = np.repeat(starts, counts) + (pos - 1) % np.repeat(counts, counts)

    # face points: the centroid of each face
    fp = np.zeros((n_f, 3))
    np.add.at(fp, face, p[idx])
    fp /= counts[:, None]

    # undirected edges, one id per half-edge
    a, b = idx, idx[nxt]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keys, eid = np.unique(lo * n_v + hi, return_inverse=True)
    ea, eb = keys // n_v, keys % n_v
    n_e = len(keys)
    e_faces = np.bincount(eid, minlength=n_e)
    e_fsum = np.zeros((n_e, 3))
    np.add.at(e_fsum, eid, fp[face])
    interior = e_faces == 2
    mid = 0.5 * (p[ea] + p[eb])
    ep = np.where(interior[:, None], (p[ea] + p[eb] + e_fsum) / 4.0, mid)

    # vertex points
    valence = np.bincount(np.concatenate([ea, eb]), minlength=n_v).astype(np.float64)
    r_sum = np.zeros((n_v, 3))
    np.add.at(r_sum, ea, mid)
    np.add.at(r_sum, eb, mid)
    q_sum = np.zeros((n_v, 3))
    np.add.at(q_sum, idx, fp[face])
    n_faces_v = np.bincount(idx, minlength=n_v).astype(np.float64)
    boundary = ~interior
    b_count = np.bincount(np.concatenate([ea[boundary], eb[boundary]]), minlength=n_v)
    b_nsum = np.zeros((n_v, 3))
    np.add.at(b_nsum, ea[boundary], p[eb[boundary]])
    np.add.at(b_nsum, eb[boundary], p[ea[boundary]])

    vp = p.copy()
    inner = (b_count == 0) & (valence >= 3) & (n_faces_v > 0)
    n = valence[inner][:, None]
    vp[inner] = (q_sum[inner] / n_faces_v[inner][:, None] + 2.0 * r_sum[inner] / n
                 + (n - 3.0) * p[inner]) / n
    crease = b_count == 2
    vp[crease] = 0.75 * p[crease] + 0.125 * b_nsum[crease]

    # one quad per half-edge: (vertex, its outgoing edge, the face, its incoming edge)
    e_base, f_base = n_v, n_v + n_e
    quads = np.stack([idx, e_base + eid, f_base + face, e_base + eid[prv]], axis=1)
    new_points = np.concatenate([vp, ep, fp])
    return new_points, np.full(len(quads), 4, np.int64), quads.reshape(-1)


def child_faces(counts) -> np.ndarray:
    """The input face of each quad one :func:`catmull_clark` step makes: one quad per corner of
    each face with ≥ 3 corners, in the input's face order."""
    counts = np.asarray(counts, dtype=np.int64)
    keep = counts >= 3
    return np.repeat(np.nonzero(keep)[0], counts[keep])


def refine(points, counts, indices, levels: int, max_faces: int = 400_000, *, with_faces: bool = False):
    """``levels`` Catmull–Clark steps, stopping early rather than exceeding ``max_faces``.
    ``with_faces`` also returns, for each output face, the input face it refines (so per-face
    data such as a GeomSubset's material follows the refinement)."""
    faces = np.arange(len(counts), dtype=np.int64)
    for _ in range(max(0, int(levels))):
        faces_next = int(np.sum(np.asarray(counts)[np.asarray(counts) >= 3]))  # one quad per corner
        if faces_next > max_faces:
            break
        faces = faces[child_faces(counts)]
        points, counts, indices = catmull_clark(points, counts, indices)
    return (points, counts, indices, faces) if with_faces else (points, counts, indices)
