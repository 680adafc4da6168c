"""The exceptions context-discovery raises.

Every error a user can cause is one of these classes. Each also subclasses
the built-in exception a caller would expect (``ValueError``, ``TypeError``,
``MemoryError``), so ``except ValueError`` keeps working. The Rust core
raises the same classes (``rust/bindings/mod.rs`` maps its error enum onto them),
so no message is ever rewritten or matched by substring.

=========================  =====================  ==========================================
class                      also a                 raised for
=========================  =====================  ==========================================
``ContextDiscoveryError``  ``Exception``          (the base of all of them)
``InvalidParameterError``  ``ValueError``         a parameter's value is out of range or unknown
``InvalidTypeError``       ``TypeError``          an argument of the wrong type or dtype
``SequenceError``          ``ValueError``         a symbol sequence, mask or pair table that is
                                                  malformed (negative or too large symbols,
                                                  unsorted tables, mismatched lengths)
``WorldError``             ``ValueError``         a map or room specification that cannot be
                                                  walked (open border, no free cell, start on
                                                  a wall, objects that do not fit)
``FitError``               ``ValueError``         data that cannot support the model's schedule
``FileFormatError``        ``ValueError``         a file that is not a trajectory or model
                                                  file of this version, or is corrupt; a
                                                  tracker state of another layout or corrupt
``CapacityError``          ``MemoryError``        a request larger than the memory available
``InternalError``          ``RuntimeError``       a bug (a panic caught in the Rust core)
=========================  =====================  ==========================================
"""

from __future__ import annotations

__all__ = [
    "ContextDiscoveryError",
    "InvalidParameterError",
    "InvalidTypeError",
    "SequenceError",
    "WorldError",
    "FitError",
    "FileFormatError",
    "CapacityError",
    "InternalError",
]


class ContextDiscoveryError(Exception):
    """Base class of every exception raised by context-discovery."""


class InvalidParameterError(ContextDiscoveryError, ValueError):
    """A parameter's value is out of range, unknown or inconsistent."""


class InvalidTypeError(ContextDiscoveryError, TypeError):
    """An argument has the wrong type or dtype."""


class SequenceError(InvalidParameterError):
    """A symbol sequence, episode mask or pair table is malformed."""


class WorldError(InvalidParameterError):
    """A map or room specification cannot be walked."""


class FitError(InvalidParameterError):
    """The data cannot support the requested model (too short, too few levels)."""


class FileFormatError(InvalidParameterError):
    """A file (or a tracker state) is not of this version of context-discovery,
    or is corrupt."""


class CapacityError(ContextDiscoveryError, MemoryError):
    """A request needs more memory than can be had; the message names it."""


class InternalError(ContextDiscoveryError, RuntimeError):
    """A bug in context-discovery (a panic caught in the Rust core); please report it."""
