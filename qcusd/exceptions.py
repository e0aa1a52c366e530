"""The errors qcusd raises for bad input; one base class, one subclass per kind.

Every message is one line that names the file, prim or attribute and says what was expected,
so that the console tools can print it as ``qcusd: error: <message>`` and exit 2.
"""


class QcusdError(Exception):
    """Base class of every error qcusd raises on purpose."""


class LLVMNotFoundError(QcusdError):
    """No usable libLLVM (>= 17) for Dr.Jit's LLVM backend."""


class ShotError(QcusdError):
    """A shot (USD stage) cannot be read or is inconsistent."""


class SchemaError(ShotError):
    """An attribute or relationship has the wrong type, value or target."""


class ImageError(QcusdError):
    """An image file is missing, unreadable or of the wrong size/content."""


class RenderError(QcusdError):
    """A frame could not be rendered."""


class RendererParameterError(RenderError, ValueError):
    """The renderer was handed a bad parameter (its message names it: ``qc_aov: parameter
    'spp'…``, ``LightSpec.radius…``); a ValueError too, for callers of the numpy-style API."""


class ColourSpaceError(QcusdError, ValueError):
    """A colour space, display or view that the OCIO config does not have, or the wrong kind of
    space (a data space as a plate, an encoded one as the EXR's working space); a ValueError too,
    for callers of the numpy-style conversions."""


class AuthoringError(QcusdError):
    """An authoring command (``qcusd camera``, ``proxy plane``, ``place``) was given input it
    cannot use: a calibration file, pixel, region or prim (the message names which)."""


class SchemaRegistryError(ShotError):
    """USD's schema registry does not know qcusd's schemas in this process (it was built before
    ``import qcusd`` registered them); the message says how to start the host instead."""


class SettingsError(QcusdError, ValueError):
    """A render or output setting of the Python API or the console tool is unknown or out of its
    range (its message names it and what is accepted); a ValueError too."""


class StudioError(QcusdError):
    """Bad input to ``qcusd studio`` or to one of its tools (a request that names a file outside
    the shot's folder, unknown tool parameters): the message names what was expected."""

