"""The two kinds of Mitsuba scene the renderer traces, built from plain meshes.

* :class:`ProxyScene` — the real scene's triangles (ProxyMesh), built once per shot.
* :class:`CGScenes` — the CG object, kept across frames: per frame only vertex positions (and
  normals) change and are pushed with ``mi.traverse`` + ``update()`` (which refits/rebuilds the
  BVH); the meshes are rebuilt only when the topology (mesh list, face arrays, normals present,
  casts_shadows) changes. Two scenes: ``all`` (every mesh; primary visibility) and ``casters``
  (meshes with casts_shadows; every shadow/AO/self-shadow test). They hold separate Mesh objects
  so that each Embree scene owns its geometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qcusd.backend import mitsuba
from qcusd.values import CGMesh, ProxyMesh
from qcusd.exceptions import RendererParameterError

from .bounds import EMPTY, Sphere, bounding_sphere

mi = mitsuba()


def _check_mesh(what: str, points, faces, normals=None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, 3))
    f = np.asarray(faces)
    if f.size and (f.ndim != 2 or f.shape[1] != 3):
        raise RendererParameterError(f"{what}.faces must be (F, 3) triangles, got shape {f.shape}")
    f = np.ascontiguousarray(f.reshape(-1, 3).astype(np.uint32))
    if f.size and (int(f.max()) >= len(pts)):
        raise RendererParameterError(f"{what}.faces index vertex {int(f.max())} but there are {len(pts)} points")
    if not np.all(np.isfinite(pts)):
        raise RendererParameterError(f"{what}.points contain NaN or inf")
    n = None
    if normals is not None:
        n = np.ascontiguousarray(np.asarray(normals, dtype=np.float32).reshape(-1, 3))
        if len(n) != len(pts):
            raise RendererParameterError(f"{what}.normals has {len(n)} rows for {len(pts)} points")
    return pts, f, n


def build_mesh(name: str, points: np.ndarray, faces: np.ndarray, normals: np.ndarray | None = None) -> "mi.Mesh":
    """A Mitsuba triangle mesh from float32 (V, 3) points, uint32 (F, 3) faces, optional normals."""
    mesh = mi.Mesh(name, len(points), len(faces), has_vertex_normals=normals is not None)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(points.ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    if normals is not None:
        params["vertex_normals"] = mi.Float(normals.ravel())
    params.update()
    return mesh


def build_scene(meshes: dict[str, "mi.Mesh"]) -> "mi.Scene":
    desc = {"type": "scene"}
    desc.update(meshes)
    return mi.load_dict(desc)


class ProxyScene:
    """The static proxy triangles (None scene when there are none)."""

    def __init__(self, proxy_mesh: ProxyMesh | None):
        self.scene = None
        self.face_count = 0
        if proxy_mesh is not None:
            pts, faces, _ = _check_mesh("ProxyMesh", proxy_mesh.points, proxy_mesh.faces)
            if len(faces):
                self.scene = build_scene({"proxy": build_mesh("proxy", pts, faces)})
                self.face_count = len(faces)


@dataclass
class FrameGeometry:
    """What one frame's passes need to know about the CG object."""

    scene_all: "mi.Scene | None"  # every mesh (primary visibility)
    scene_casters: "mi.Scene | None"  # casts_shadows meshes (all occlusion tests)
    shape_material: np.ndarray  # (S,) int32, material of scene_all.shapes()[s]
    bounds_all: Sphere
    bounds_casters: Sphere
    rebuilt: bool


class CGScenes:
    """The CG object's scenes, updated in place from frame to frame."""

    def __init__(self):
        self._signature = None
        self._faces: list[np.ndarray] = []
        self._all: "mi.Scene | None" = None
        self._casters: "mi.Scene | None" = None
        self._all_params = None
        self._caster_params = None
        self._keys: list[tuple[str, bool, bool]] = []  # (scene key, casts, has normals) per kept mesh
        self._shape_material = np.zeros(0, np.int32)

    @staticmethod
    def _signature_of(meshes: list[tuple[CGMesh, np.ndarray, np.ndarray, np.ndarray | None]]):
        return tuple((len(p), len(f), m.casts_shadows, n is not None) for m, p, f, n in meshes)

    def update(self, meshes: list[CGMesh]) -> FrameGeometry:
        checked = []
        for i, m in enumerate(meshes):
            pts, faces, nrm = _check_mesh(f"CGMesh {m.path!r}", m.points, m.faces, m.normals)
            if len(faces):
                checked.append((m, pts, faces, nrm))
        sig = self._signature_of(checked)
        same = sig == self._signature and all(
            np.array_equal(f, old) for (_, _, f, _), old in zip(checked, self._faces))
        if same:
            self._push_vertices(checked)
        else:
            self._rebuild(checked)
        self._signature = sig
        self._faces = [f for _, _, f, _ in checked]
        return FrameGeometry(
            scene_all=self._all,
            scene_casters=self._casters,
            shape_material=self._shape_material,
            bounds_all=bounding_sphere([p for _, p, _, _ in checked]) if checked else EMPTY,
            bounds_casters=bounding_sphere([p for m, p, _, _ in checked if m.casts_shadows]),
            rebuilt=not same,
        )

    def _rebuild(self, checked) -> None:
        all_meshes, caster_meshes, keys = {}, {}, []
        for i, (m, pts, faces, nrm) in enumerate(checked):
            key = f"cg{i:05d}"
            all_meshes[key] = build_mesh(key, pts, faces, nrm)
            if m.casts_shadows:
                caster_meshes[key] = build_mesh(key, pts, faces, nrm)
            keys.append((key, m.casts_shadows, nrm is not None))
        self._keys = keys
        self._all = build_scene(all_meshes) if all_meshes else None
        self._casters = build_scene(caster_meshes) if caster_meshes else None
        self._all_params = mi.traverse(self._all) if self._all is not None else None
        self._caster_params = mi.traverse(self._casters) if self._casters is not None else None
        material = {k: int(m.material) for (k, _, _), (m, _, _, _) in zip(keys, checked)}
        if self._all is not None:
            order = [s.id() for s in self._all.shapes()]
            self._shape_material = np.array([material[k] for k in order], np.int32)
        else:
            self._shape_material = np.zeros(0, np.int32)

    def _push_vertices(self, checked) -> None:
        if self._all is None:  # no meshes last frame and none now
            return
        for (key, casts, has_n), (m, pts, faces, nrm) in zip(self._keys, checked):
            targets = [self._all_params] + ([self._caster_params] if casts else [])
            for params in targets:
                params[f"{key}.vertex_positions"] = mi.Float(pts.ravel())
                if has_n:
                    params[f"{key}.vertex_normals"] = mi.Float(nrm.ravel())
        # materials may change without topology changing
        material = {k: int(m.material) for (k, _, _), (m, _, _, _) in zip(self._keys, checked)}
        order = [s.id() for s in self._all.shapes()]
        self._shape_material = np.array([material[k] for k in order], np.int32)
        self._all_params.update()
        if self._caster_params is not None:
            self._caster_params.update()
