"""The exceptions head_recon raises to its callers (operators, pipeline scripts).

Every error is a HeadReconError, so a caller can catch one type; the subclasses
also derive from the matching built-in (ValueError, RuntimeError, ImportError)
so code that does not know head_recon still handles them sensibly.
"""


class HeadReconError(Exception):
    """Base class of every error head_recon raises on purpose."""


class NativeModuleMissing(HeadReconError, ImportError):
    """The compiled native core could not be imported; the message says why and how to build it."""


class InputError(HeadReconError, ValueError):
    """The input cannot be processed (empty mesh, NaN coordinates, bad indices, wrong selection).

    Wraps the native core's InvalidInput, which is available as __cause__.
    """


class SolverFailed(HeadReconError, RuntimeError):
    """A numerical stage failed on valid input. Wraps the native core's SolverError."""
