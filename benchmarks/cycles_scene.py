"""Blender side of ``benchmarks/vs_cycles.py``: build a truth scene from its JSON description in
``bpy`` and render it with Cycles' shadow catcher (run with the bpy venv's Python 3.13).

    python cycles_scene.py SCENE.json OUT.exr SPP [--denoise]

The real scene (ground, box) are shadow catchers; the CG object is an ordinary object; the film
is transparent and the Shadow Catcher pass is written beside Combined in a multilayer EXR, to be
composited as Blender's manual describes: footage × Shadow Catcher, then Combined over it.
"""

from __future__ import annotations

import json
import math
import sys

import bpy
from mathutils import Matrix


def _material(name, color, image=None, uv_scale=1.0):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Roughness"].default_value = 0.0  # Lambert, as Mitsuba's "diffuse"
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    if image is None:
        bsdf.inputs["Color"].default_value = (*color, 1.0)
    else:
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = bpy.data.images.load(image)
        tex.image.colorspace_settings.name = "sRGB"
        tex.interpolation = "Linear"
        tex.extension = "REPEAT"
        coord = nodes.new("ShaderNodeTexCoord")
        mapping = nodes.new("ShaderNodeMapping")
        mapping.inputs["Scale"].default_value = (uv_scale, uv_scale, 1.0)
        links.new(coord.outputs["UV"], mapping.inputs["Vector"])
        links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
        links.new(tex.outputs["Color"], bsdf.inputs["Color"])
    return mat


def _mesh(name, points, faces, material, uvs=None, smooth=False, catcher=False):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(p) for p in points], [], [tuple(f) for f in faces])
    if uvs is not None:
        layer = me.uv_layers.new(name="UV")
        for loop in me.loops:
            layer.data[loop.index].uv = uvs[loop.vertex_index]
    me.materials.append(material)
    for poly in me.polygons:
        poly.use_smooth = smooth
    me.update()
    obj = bpy.data.objects.new(name, me)
    obj.is_shadow_catcher = catcher
    bpy.context.scene.collection.objects.link(obj)
    return obj


def main(argv) -> int:
    desc_path, out_path, spp = argv[0], argv[1], int(argv[2])
    denoise = "--denoise" in argv
    with open(desc_path) as f:
        d = json.load(f)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = spp
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = denoise
    scene.cycles.max_bounces = d["max_bounces"]
    scene.cycles.diffuse_bounces = d["max_bounces"]
    scene.cycles.seed = 11
    scene.render.resolution_x, scene.render.resolution_y = d["width"], d["height"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.threads_mode = "FIXED"
    scene.render.threads = d["threads"]
    layer = scene.view_layers[0]
    if hasattr(layer, "cycles") and hasattr(layer.cycles, "use_pass_shadow_catcher"):
        layer.cycles.use_pass_shadow_catcher = True
    else:
        layer.use_pass_shadow_catcher = True

    world = bpy.data.worlds.new("Sky")
    scene.world = world
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (*d["sky_radiance"], 1.0)
    bg.inputs["Strength"].default_value = 1.0

    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = d["sun_irradiance"]  # W/m² = irradiance on a surface facing it
    sun.color = d["sun_color"]
    sun.angle = math.radians(d["sun_diameter_deg"])
    sun_obj = bpy.data.objects.new("Sun", sun)
    sun_obj.matrix_world = Matrix(d["sun_to_world"])  # local +Z toward the sun
    scene.collection.objects.link(sun_obj)

    g = d["ground"]
    _mesh("Ground", g["points"], [[0, 1, 2, 3]], _material("Paving", None, g["texture"], g["uv_scale"]),
          uvs=g["uvs"], catcher=True)
    b = d["box"]
    _mesh("Box", b["points"], b["faces"], _material("Cardboard", b["albedo"]), catcher=True)
    o = d["object"]
    _mesh("Object", o["points"], o["faces"], _material("Insert", o["albedo"]), smooth=True)

    cam = bpy.data.cameras.new("Camera")
    cam.lens = d["focal_mm"]
    cam.sensor_width = d["aperture_mm"]
    cam.sensor_fit = "HORIZONTAL"
    cam.clip_start, cam.clip_end = d["clip"]
    cam_obj = bpy.data.objects.new("Camera", cam)
    cam_obj.matrix_world = Matrix(d["camera_to_world"])  # looks down local -Z, +Y up
    scene.collection.objects.link(cam_obj)
    scene.camera = cam_obj

    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5: multilayer is a media type of OPEN_EXR
        settings.media_type = "MULTI_LAYER_IMAGE"
        settings.file_format = "OPEN_EXR_MULTILAYER"
    else:
        settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"
    scene.render.filepath = out_path
    bpy.ops.render.render(write_still=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
