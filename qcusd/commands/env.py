"""``qcusd env``: what a host application (usdview, Houdini, Nuke, a farm's wrapper) needs to
find qcusd and its USD schemas, as shell lines to ``eval`` or as JSON.

- ``PXR_PLUGINPATH_NAME``: the schema plugin's folder. USD reads it when its plugin registry
  starts, so the schemas are known even when the host opens a stage before ``import qcusd``.
- ``PYTHONPATH``: the site-packages folder holding qcusd and its dependencies. A host that runs
  Python at start-up can instead call ``site.addsitedir(<site_packages>)``, which also
  processes the folder's ``.pth`` files (an editable install needs them).
"""

from __future__ import annotations

import glob
import json
import os
import shlex
import sys
import sysconfig

from .. import __file__ as _package_file
from .. import __version__
from ..plugin import schemas_dir


def register(sub) -> None:
    p = sub.add_parser("env", help="print the environment a host needs for qcusd (eval \"$(qcusd env)\")")
    p.add_argument("--json", action="store_true", help="print JSON instead of shell lines")
    p.set_defaults(func=run)


def site_packages() -> str:
    """The folder a host must put on its Python path: where qcusd is installed, or for an
    editable install the interpreter's site-packages that holds its import hook (.pth)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(_package_file)))
    if glob.glob(os.path.join(glob.escape(root), "qcusd-*.dist-info")):
        return root
    return sysconfig.get_paths()["purelib"]


def host_environment() -> dict:
    """The variables (and facts) a host needs, as plain values."""
    return {
        "PXR_PLUGINPATH_NAME": schemas_dir(),
        "PYTHONPATH": site_packages(),
        "site_packages": site_packages(),
        "python": sys.executable,
        "python_version": f"{sys.version_info.major}.{sys.version_info.minor}",
        "qcusd": __version__,
    }


def shell_lines(env: dict) -> list[str]:
    """POSIX shell lines that prepend qcusd's folders to the variables (keeping what is set)."""
    lines = [f"# qcusd {env['qcusd']} (Python {env['python_version']}, {env['python']}): eval \"$(qcusd env)\""]
    for var in ("PXR_PLUGINPATH_NAME", "PYTHONPATH"):
        lines.append(f"export {var}={shlex.quote(env[var])}\"${{{var}:+{os.pathsep}${var}}}\"")
    return lines


def run(args) -> int:
    env = host_environment()
    if args.json:
        print(json.dumps(env, indent=1))
    else:
        print("\n".join(shell_lines(env)))
    return 0
