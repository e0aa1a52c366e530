"""qcusd: composite CG objects into photographs with global illumination, from USD shots.

Importing qcusd is light: it registers the qcusd USD schemas with Plug and nothing else.
Mitsuba is imported only when rendering is asked for (:mod:`qcusd.backend`).

``qcusd.renderer`` and ``qcusd.schemas`` live in the repository's top-level ``renderer/`` and
``schemas/`` folders; the build maps them into the package (pyproject.toml's package-dir), so
qcusd runs as installed — ``pip install .``, or ``pip install -e .`` for development.
"""

from .exceptions import QcusdError  # noqa: F401
from .plugin import register_schemas

__version__ = "0.1.0"


register_schemas()
