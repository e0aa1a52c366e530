"""The token vocabularies and sample limits of qcusd, declared once and free of USD, so that the
renderer and the compositor (which never import pxr) share them with the schema
(:mod:`qcusd.schema` re-exports them; tests check they agree with schema.usda's allowedTokens)."""

#: QcMock3D ``qc:mapType``
MAP_TYPE_DEPTH = "depth"
MAP_TYPE_NORMAL = "normal"
MAP_TYPES = (MAP_TYPE_DEPTH, MAP_TYPE_NORMAL)

#: QcMock3D ``qc:normalPositions`` (where a normal map's points lie)
NORMAL_POSITIONS_PLANE = "plane"
NORMAL_POSITIONS_POISSON = "poisson"
NORMAL_POSITIONS_LIGHT_PATH = "lightPath"
NORMAL_POSITIONS = (NORMAL_POSITIONS_PLANE, NORMAL_POSITIONS_POISSON, NORMAL_POSITIONS_LIGHT_PATH)

#: QcLightAPI ``qc:light:dropoffForm`` (Ch. 12.1)
DROPOFF_FORM_EXACT = "exact"
DROPOFF_FORM_LDR = "ldr"
DROPOFF_FORMS = (DROPOFF_FORM_EXACT, DROPOFF_FORM_LDR)

#: QcPlate ``qc:colorSpace``: an OCIO colour-space name (no allowedTokens), or one of these two
#: aliases of an sRGB-encoded plate — "encoded" (the algebra on its values as sampled) and
#: "linear" (decoded to linear Rec.709 first); :func:`qcusd.colour.plate_spaces` maps them
COLOR_SPACE_ENCODED = "encoded"
COLOR_SPACE_LINEAR = "linear"
COLOR_SPACES = (COLOR_SPACE_ENCODED, COLOR_SPACE_LINEAR)

#: QcProxyAPI ``qc:proxy:receives`` elements
RECEIVES_SHADOW = "shadow"
RECEIVES_AMBIENT = "ambient"
RECEIVES_REFLECTION = "reflection"
RECEIVES_REFRACTION = "refraction"
RECEIVES = (RECEIVES_SHADOW, RECEIVES_AMBIENT, RECEIVES_REFLECTION, RECEIVES_REFRACTION)

#: QcProxyAPI ``qc:proxy:glass`` (how refraction through the proxy is traced; no schema fallback:
#: unset = solid for closed proxies, shell otherwise — :func:`qcusd.proxy.solid.glass_model`)
GLASS_SOLID = "solid"
GLASS_SHELL = "shell"
GLASS_MODELS = (GLASS_SOLID, GLASS_SHELL)

#: QcBarycentricMaterialAPI ``qc:model``
MODEL_DIFFUSE = "diffuse"
MODEL_SHADOW_MODEL = "shadowModel"
MODELS = (MODEL_DIFFUSE, MODEL_SHADOW_MODEL)

#: QcBarycentricMaterialAPI ``qc:illuminationForm``: the book's segment t ∈ [0, 1] of F (Ch. 8.2),
#: or its [0, ∞) ray beyond cos θ1 (Ch. 5 "non-Barycentric form"; a face turned more directly at
#: the light than the sampled receiver comes out brighter than the sample)
ILLUMINATION_FORM_SEGMENT = "segment"
ILLUMINATION_FORM_RAY = "ray"
ILLUMINATION_FORMS = (ILLUMINATION_FORM_SEGMENT, ILLUMINATION_FORM_RAY)

#: the most samples per pixel of any pass (stratum permutations use 32-bit a·k)
MAX_SAMPLES = 65535
