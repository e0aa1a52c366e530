"""Writing reconstructed lights and materials into a shot (used by ``qcusd lights`` and
``qcusd material``): atomic stage edits and UsdLux/QcLightAPI authoring.

A stage is edited in memory and written to a temporary file next to the shot, then renamed
over it, so a failed command leaves the shot as it was (bad input: nothing written).
"""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, Vt

from qcusd import schema as qc
from qcusd.exceptions import QcusdError

__all__ = [
    "add_light_to_model",
    "author_distant_light",
    "author_ground_normal",
    "light_prim",
    "lights_parent",
    "next_light_index",
    "open_stage",
    "save_and_resample",
    "save_stage",
    "set_light_angle",
    "set_light_direction",
]


def open_stage(path: str) -> Usd.Stage:
    """The shot's stage, for editing in memory (see :func:`save_stage`)."""
    from qcusd.shot import open_stage as open_shot_stage

    return open_shot_stage(path)


def save_stage(stage: Usd.Stage, path: str) -> None:
    """Write the stage's root layer to a temporary file beside ``path`` and rename it over ``path``
    (qcusd.imageio.atomic_path, the one atomic writer: it keeps the shot's own permissions)."""
    from ..imageio import atomic_path

    layer = stage.GetRootLayer()
    with atomic_path(path) as tmp:
        if not layer.Export(tmp):
            raise QcusdError(f"{path}: cannot write the edited stage")


def _lights(stage):
    return [p for p in stage.Traverse() if p.HasAPI(UsdLux.LightAPI) or p.IsA(UsdLux.DistantLight)
            or p.IsA(UsdLux.DomeLight) or p.IsA(UsdLux.SphereLight)]


def lights_parent(stage) -> Sdf.Path:
    """Where new lights go: beside the shot's first light, else ``/<defaultPrim>/Lights``."""
    existing = _lights(stage)
    if existing:
        return existing[0].GetPath().GetParentPath()
    root = stage.GetDefaultPrim()
    base = root.GetPath() if root else Sdf.Path.absoluteRootPath
    path = base.AppendChild("Lights")
    if not stage.GetPrimAtPath(path):
        UsdGeom.Scope.Define(stage, path)
    return path


def light_prim(stage, name: str) -> Sdf.Path:
    """The path for ``name``: itself if absolute, an existing light of that name, or a new
    child of :func:`lights_parent`."""
    if name.startswith("/"):
        if not Sdf.Path.IsValidPathString(name):
            raise QcusdError(f"--light {name}: not a valid prim path")
        return Sdf.Path(name)
    if not Sdf.Path.IsValidIdentifier(name):
        raise QcusdError(f"--light {name!r}: expected a prim name or an absolute prim path")
    for p in _lights(stage):
        if p.GetName() == name:
            return p.GetPath()
    return lights_parent(stage).AppendChild(name)


def next_light_index(stage, exclude: Sdf.Path | None = None) -> int:
    used = []
    for p in stage.Traverse():
        api = qc.LightAPI(p)
        if api and not p.IsA(UsdLux.DomeLight) and p.GetPath() != exclude:
            attr = api.GetIndexAttr()
            if attr and attr.HasAuthoredValue():
                used.append(int(attr.Get()))
    return max(used) + 1 if used else 0


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    z = z / np.linalg.norm(z)
    helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], 1)


def set_light_direction(prim: Usd.Prim, direction_world: np.ndarray) -> None:
    """Replace the prim's transform so that its +Z (UsdLux: toward the light) is ``direction``."""
    xf = UsdGeom.Xformable(prim)
    for op in xf.GetOrderedXformOps():
        prim.RemoveProperty(op.GetName())
    xf.ClearXformOpOrder()
    parent = prim.GetParent()
    pw = np.eye(4)
    if parent and parent.IsA(UsdGeom.Xformable):
        pw = np.array(UsdGeom.Xformable(parent).ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    world = np.eye(4)
    world[:3, :3] = _frame_with_z(np.asarray(direction_world, np.float64))
    local = np.linalg.inv(pw) @ world
    local[:3, 3] = 0.0  # a distant light has no position
    xf.AddTransformOp().Set(Gf.Matrix4d(local.T.tolist()))


def author_distant_light(stage, name: str, direction_world, *, correspondences=None, focal=None) -> dict:
    """Author or replace a DistantLight with QcLightAPI pointing to ``direction_world``."""
    path = light_prim(stage, name)
    prim = stage.GetPrimAtPath(path)
    if prim and prim.GetTypeName() and not prim.IsA(UsdLux.DistantLight):
        raise QcusdError(f"<{path}> is a {prim.GetTypeName()} (expected a DistantLight to replace, or a new name)")
    created = not prim
    light = UsdLux.DistantLight.Define(stage, path)
    prim = light.GetPrim()
    api = qc.LightAPI.Apply(prim)
    index_attr = api.GetIndexAttr()
    if not (index_attr and index_attr.HasAuthoredValue()):
        api.CreateIndexAttr(next_light_index(stage, exclude=path))
    index = int(api.GetIndexAttr().Get())
    set_light_direction(prim, np.asarray(direction_world, np.float64))
    if correspondences is not None:
        flat = [Gf.Vec2f(float(x), float(y)) for x, y in np.asarray(correspondences, np.float64).reshape(-1, 2)]
        api.CreateCorrespondencesAttr(Vt.Vec2fArray(flat))
    if focal is not None:
        api.CreateFocalAttr(float(focal))
    return {"light": str(path), "created": created, "index": index}


def author_ground_normal(stage, normal_world, dome_name: str | None = None) -> dict:
    """qc:light:groundNormal on the shot's DomeLight with QcLightAPI (created if there is none)."""
    domes = [p for p in stage.Traverse() if p.IsA(UsdLux.DomeLight) and qc.LightAPI(p)]
    if domes and dome_name is None:
        prim = domes[0]
        created = False
    else:
        path = light_prim(stage, dome_name or "Sky")
        existing = stage.GetPrimAtPath(path)
        if existing and existing.GetTypeName() and not existing.IsA(UsdLux.DomeLight):
            raise QcusdError(f"<{path}> is a {existing.GetTypeName()} (expected a DomeLight)")
        created = not existing
        prim = UsdLux.DomeLight.Define(stage, path).GetPrim()
    api = qc.LightAPI.Apply(prim)
    n = np.asarray(normal_world, np.float64)
    api.CreateGroundNormalAttr(Gf.Vec3f(*[float(v) for v in n]))
    return {"dome": str(prim.GetPath()), "created": created}


def set_light_angle(stage, light_path: str, angle_deg: float) -> None:
    """The DistantLight's angular diameter (UsdLux ``angle``, degrees): its softness."""
    if not (np.isfinite(angle_deg) and 0.0 <= angle_deg < 90.0):
        raise QcusdError(f"<{light_path}>.angle = {angle_deg:g} (expected an angular diameter in [0, 90) degrees)")
    UsdLux.DistantLight(stage.GetPrimAtPath(light_path)).CreateAngleAttr(float(angle_deg))


def add_light_to_model(stage, model_path: str, light_path: str, shadow_mask: str | None = None) -> dict:
    """Append the light to the shadow model's ``qc:lights`` (its 2^n colours then need sampling
    again: :func:`save_and_resample`); ``shadow_mask`` (an asset path as written, 1 = lit) becomes
    the light's ``qc:light:shadowMask``. Every light of the model needs a shadow mask, so that the
    new combinations can be found in the plate automatically."""
    prim = stage.GetPrimAtPath(model_path) if model_path.startswith("/") else None
    if not prim or not qc.ShadowModel(prim):
        raise QcusdError(f"--add-to {model_path}: not a QcShadowModel prim (expected the shadow model whose "
                         "qc:lights gets the light)")
    light = stage.GetPrimAtPath(light_path)
    if shadow_mask is not None:
        qc.LightAPI(light).CreateShadowMaskAttr(Sdf.AssetPath(shadow_mask))
    rel = qc.ShadowModel(prim).GetLightsRel()
    targets = list(rel.GetTargets()) if rel else []
    added = Sdf.Path(light_path) not in targets
    if added:
        targets.append(Sdf.Path(light_path))
        qc.ShadowModel(prim).CreateLightsRel().SetTargets(targets)
    unmasked = []
    for t in targets:
        p = stage.GetPrimAtPath(t)
        attr = qc.LightAPI(p).GetShadowMaskAttr() if p and qc.LightAPI(p) else None
        if not (attr and attr.HasAuthoredValue()):
            unmasked.append(str(t))
    if unmasked:
        raise QcusdError(f"--add-to {model_path}: <{unmasked[0]}> has no qc:light:shadowMask (expected one on every "
                         "light of the model, to sample the new combinations from the plate: give --shadow-mask "
                         "FILE, e.g. from 'qcusd shadows', or sample them with 'qcusd sample --combo')")
    return {"model": model_path, "added": added, "lights": [str(t) for t in targets]}


def save_and_resample(stage, path: str, model_path: str) -> dict:
    """Write the stage with the model's 2^n colours sampled again automatically (qcusd.sample,
    ``--auto`` from the lights' shadow masks): the stage goes to a temporary file beside ``path``,
    is sampled there and renamed over ``path`` only when sampling succeeded (nothing written
    otherwise)."""
    from ..imageio import atomic_path
    from ..sample import ModelRequest, sample_shot

    with atomic_path(path) as tmp:
        if not stage.GetRootLayer().Export(tmp):
            raise QcusdError(f"{path}: cannot write the edited stage")
        results = sample_shot(tmp, [ModelRequest(model=model_path)], auto=True)
    r = results[0]
    if not r.written:
        raise QcusdError(f"--add-to {model_path}: the {1 << r.n} combinations could not all be sampled from the "
                         f"lights' shadow masks ({'; '.join(r.report) or 'some are missing'}); nothing written")
    return {"model": r.model, "combinations": 1 << r.n,
            "colors": {str(k): [float(c) for c in v] for k, v in sorted(r.colors.items())},
            "notes": list(r.report)}
