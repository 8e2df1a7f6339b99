"""Exceptions: one class per cac_status, all subclasses of CacError."""

from . import _lib


class CacError(Exception):
    """A cac call returned a status other than CAC_OK.

    status: the cac_status value (int); status_name: its enum name, e.g.
    "CAC_ERR_INVALID_ARG"; message: cac_last_error() right after the call; function: the
    C function that failed.
    """

    status = None

    def __init__(self, status, message="", function=""):
        self.status = int(status)
        self.status_name = _lib.STATUS_NAMES.get(self.status, "status %d" % self.status)
        self.message = message
        self.function = function
        text = "%s: %s" % (function, self.status_name) if function else self.status_name
        super().__init__(text + (": " + message if message else ""))


class NullArgument(CacError):
    """CAC_ERR_NULL_ARG: a required pointer was NULL (a bug in this package if seen)."""


class InvalidArgument(CacError, ValueError):
    """CAC_ERR_INVALID_ARG: unknown name or option key, malformed or out-of-range value."""


class SizeMismatch(CacError, ValueError):
    """CAC_ERR_SIZE_MISMATCH: a length differs from the handle's dimension."""


class NonFinite(CacError, ValueError):
    """CAC_ERR_NONFINITE: NaN or Inf in an input."""


class BadState(CacError, RuntimeError):
    """CAC_ERR_BAD_STATE: the call is not valid now (e.g. training an exported agent)."""


class IOFailure(CacError):
    """CAC_ERR_IO: a file could not be read or written."""


class FormatError(CacError):
    """CAC_ERR_FORMAT: a file that is not a valid cac file."""


class BufferTooSmall(CacError):
    """CAC_ERR_BUFFER_TOO_SMALL (the package sizes its buffers, so a bug if seen)."""


class OutOfMemory(CacError, MemoryError):
    """CAC_ERR_NOMEM: out of memory (or more than the process limits allow)."""


class InternalError(CacError, RuntimeError):
    """CAC_ERR_INTERNAL: a bug in cac or a failing host callback."""


BY_STATUS = {
    _lib.NULL_ARG: NullArgument,
    _lib.INVALID_ARG: InvalidArgument,
    _lib.SIZE_MISMATCH: SizeMismatch,
    _lib.NONFINITE: NonFinite,
    _lib.BAD_STATE: BadState,
    _lib.IO: IOFailure,
    _lib.FORMAT: FormatError,
    _lib.BUFFER_TOO_SMALL: BufferTooSmall,
    _lib.NOMEM: OutOfMemory,
    _lib.INTERNAL: InternalError,
}
for _status, _cls in BY_STATUS.items():
    _cls.status = _status


def error_for(status, function=""):
    """The exception for a failed call, with this thread's cac_last_error()."""
    cls = BY_STATUS.get(int(status), CacError)
    return cls(status, _lib.last_error(), function)


def check(status, function):
    """Raises the CacError subclass for `status` unless it is CAC_OK."""
    if status != _lib.OK:
        raise error_for(status, function)


def call(name, *args):
    """Calls the C function `name` and raises on a non-OK status."""
    check(getattr(_lib.LIB, name)(*args), name)
