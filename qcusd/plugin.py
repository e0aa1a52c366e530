"""Register the qcusd USD schema plugin (schemas/plugInfo.json) with Plug, once, and tell a host
when USD's schema registry was built before that (the schemas then stay unknown)."""

from __future__ import annotations

import os
from importlib import resources

from pxr import Plug, Usd

from .log import get_logger

_registered = False
#: the prim type names qcusd's reader needs (the API schemas are applied to ordinary prims)
TYPED_SCHEMAS = ("QcPlate", "QcMock3D", "QcShadowModel")
API_SCHEMAS = ("QcProxyAPI", "QcLightAPI", "QcBarycentricMaterialAPI", "QcInsertAPI", "QcRenderSettingsAPI")

log = get_logger("plugin")


def schemas_dir() -> str:
    """The installed folder holding schema.usda, generatedSchema.usda and plugInfo.json.

    Installed (``pip install .`` or ``-e .``) it is the package ``qcusd.schemas``; a source tree
    on ``PYTHONPATH`` has it beside the package, as the repo's top-level ``schemas/``.
    """
    try:
        return os.fspath(resources.files("qcusd.schemas"))
    except ModuleNotFoundError:
        return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "schemas")


def register_schemas() -> None:
    """Register the plugin with ``Plug.Registry()``; safe to call any number of times."""
    global _registered
    if _registered:
        return
    path = schemas_dir()
    if os.path.isfile(os.path.join(path, "plugInfo.json")):
        Plug.Registry().RegisterPlugins(path)
        _registered = True


def missing_schemas() -> list[str]:
    """The qcusd schemas that ``Usd.SchemaRegistry`` does not know (none once registered in
    time). USD builds that registry once, when the first stage is opened or created, and ignores
    plugins registered later — a DCC has always opened a stage before ``import qcusd``."""
    registry = Usd.SchemaRegistry()
    return ([t for t in TYPED_SCHEMAS if registry.FindConcretePrimDefinition(t) is None]
            + [t for t in API_SCHEMAS if registry.FindAppliedAPIPrimDefinition(t) is None])


def registry_problem() -> str | None:
    """One line saying why the qcusd schemas are unknown to USD and how to fix it; None when
    they are known."""
    missing = missing_schemas()
    if not missing:
        return None
    return (f"USD's schema registry does not know qcusd's schemas ({', '.join(missing)}): it was built "
            f"before qcusd registered them (a stage was opened or created before import qcusd). Start the "
            f"host with PXR_PLUGINPATH_NAME={schemas_dir()} (`qcusd env` prints it), or import qcusd before "
            "any stage; qcusd cannot read shots in this process until then")


def warn_if_unregistered() -> str | None:
    """Log :func:`registry_problem` as a warning (logger ``qcusd.plugin``); returns it."""
    problem = registry_problem()
    if problem:
        log.warning(problem)
    return problem
