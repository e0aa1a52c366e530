"""qcusd.proxy: the real scene's proxies as plate-aligned images (Ch. 6, 7, 11, 15).

Masked-3D gprims (UsdGeom Plane/Cube/Sphere/Cylinder/Cone/Mesh under a mask) and mock-3D maps
(depth and normal maps) become one G-buffer — per pixel the winning proxy's world position,
normal, view depth, coverage, thickness and material scalars — and, from it, a proxy mesh of
world-space triangles. Pure functions on numpy arrays; nothing here knows USD.
"""

from .depthmap import (book_height_normal, decode_depth, encode_perspective_depth,
                       normals_from_positions, unproject_depth)
from .discontinuity import DEFAULT_MAX_SLOPE, continuous_edges, continuous_pair
from .gbuffer import build_gbuffer
from .gprims import intersect_gprim
from .mask import polygon_area, rasterize_polygon
from .normalmap import (camera_to_world_normals, decode_normal_map, encode_normal_map,
                        inflate_mask, normal_map_positions, poisson_height, vector_field)
from ..algebra.optics import cos_transmitted, fresnel_fe, reflect, refract, refracted_point  # noqa: F401
from .proxymesh import build_proxy_mesh
from .solid import glass_model, glass_solids, is_closed, is_closed_mesh, solid_intersector
from .rays import PlateRays, look_at, pixel_centres, plate_rays, view_depth
from .surface import ProxySurface, proxy_surface
from .trimesh import intersect_triangles

__all__ = [
    "DEFAULT_MAX_SLOPE", "PlateRays", "ProxySurface",
    "book_height_normal", "build_gbuffer", "build_proxy_mesh", "camera_to_world_normals",
    "continuous_edges", "continuous_pair", "decode_depth", "decode_normal_map",
    "encode_normal_map", "encode_perspective_depth", "intersect_gprim", "intersect_triangles",
    "look_at",
    "normal_map_positions", "normals_from_positions", "pixel_centres", "plate_rays",
    "polygon_area", "proxy_surface", "rasterize_polygon", "unproject_depth", "view_depth",
    "poisson_height", "vector_field", "inflate_mask", "cos_transmitted", "fresnel_fe", "reflect", "refract",
    "refracted_point", "glass_model", "glass_solids", "is_closed", "is_closed_mesh", "solid_intersector",
]
