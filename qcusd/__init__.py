"""qcusd: composite CG objects into photographs with global illumination, from USD shots.

``import qcusd`` registers the qcusd USD schemas with Plug and exposes the Python API
(:mod:`qcusd.api`): :func:`open_shot`, :func:`render_frame`, :func:`write_frame` and
:func:`render_batch`, on a shot file or on a ``Usd.Stage`` a host has open (saved or not).
Mitsuba is imported only when a frame is rendered (:mod:`qcusd.backend`).

USD builds its schema registry once, when the first stage is opened or created, and ignores
plugins registered later. When that happened before ``import qcusd`` (every DCC opens a stage
at start-up) the schemas stay unknown in this process: the import then logs a warning (logger
``qcusd.plugin``) saying to start the host with ``PXR_PLUGINPATH_NAME`` set (``qcusd env``),
and the API raises :class:`~qcusd.exceptions.SchemaRegistryError` with the same words.

``qcusd.renderer`` and ``qcusd.schemas`` live in the repository's top-level ``renderer/`` and
``schemas/`` folders; the build maps them into the package (pyproject.toml's package-dir), so
qcusd runs as installed — ``pip install .``, or ``pip install -e .`` for development.
"""

try:
    import pxr  # noqa: F401
except ImportError as _exc:  # usd-core is the "usd" extra: a host (hython, mayapy) brings its own pxr
    raise ImportError("qcusd needs OpenUSD's Python bindings (pxr): pip install 'qcusd[usd]', or run it in a "
                      "host that has them (hython, mayapy; see `qcusd env`)") from _exc

from .exceptions import QcusdError, SchemaRegistryError, SettingsError, ShotError  # noqa: F401
from .plugin import register_schemas, schemas_dir, warn_if_unregistered  # noqa: F401

__version__ = "0.1.0"

API = ("FrameOutput", "open_shot", "render_frame", "write_frame", "render_batch")

register_schemas()
_registry_problem = warn_if_unregistered()
if _registry_problem is None:  # the reader needs the schemas: importing it would fail without them
    from .api import FrameOutput, open_shot, render_batch, render_frame, write_frame  # noqa: F401


def __getattr__(name: str):
    # only reached for the API names when the schemas are unknown (see the module docstring)
    if name in API and _registry_problem is not None:
        raise SchemaRegistryError(_registry_problem)
    raise AttributeError(f"module 'qcusd' has no attribute {name!r}")


__all__ = ["QcusdError", "ShotError", "SchemaRegistryError", "SettingsError", "register_schemas", "schemas_dir",
           *API, "__version__"]
