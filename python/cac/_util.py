"""Small helpers shared by the modules: arrays to pointers, options, callback errors."""

import ctypes
from collections.abc import Mapping

import numpy as np

from . import _lib


F32_P = ctypes.POINTER(ctypes.c_float)
F64_P = ctypes.POINTER(ctypes.c_double)


def f32(values, ndim=None, name="array"):
    """`values` as a C-contiguous float32 array (lists accepted). ndim: 1 or 2 to require."""
    a = np.ascontiguousarray(values, dtype=np.float32)
    if a.ndim == 0:
        a = a.reshape(1)
    if ndim is not None and a.ndim != ndim:
        raise ValueError("%s must be %d-D, got shape %s" % (name, ndim, a.shape))
    return a


def fptr(a):
    """A float* into the float32 array `a` (the caller keeps `a` alive for the call)."""
    return a.ctypes.data_as(F32_P)


def dptr(a):
    return a.ctypes.data_as(F64_P)


def encode_options(options):
    """Options as the library's bytes: None, a "k=v;k=v" text, or a mapping whose values
    may be numbers, strings, booleans or sequences (joined with commas)."""
    if options is None:
        return None
    if isinstance(options, bytes):
        return options
    if isinstance(options, str):
        return options.encode()
    if isinstance(options, Mapping):
        parts = []
        for key, value in options.items():
            if isinstance(value, bool):
                value = int(value)
            if isinstance(value, (list, tuple, np.ndarray)):
                value = ",".join(str(v) for v in value)
            parts.append("%s=%s" % (key, value))
        return ";".join(parts).encode()
    raise TypeError("options must be None, a str or a mapping, not %s" % type(options).__name__)


def text_out(function, handle, raise_status, name):
    """The text a call of cac.h's text-out protocol writes (cac_env_describe): asks for the
    size with a NULL buffer, then fills one; raise_status(status, name) raises on an error."""
    need = ctypes.c_size_t()
    status = function(handle, None, 0, ctypes.byref(need))
    if status != _lib.BUFFER_TOO_SMALL:
        raise_status(status, name)
    buf = ctypes.create_string_buffer(need.value)
    raise_status(function(handle, buf, need.value, ctypes.byref(need)), name)
    return buf.value.decode(errors="replace")


def struct_dict(s):
    """A ctypes Structure as a dict of Python numbers."""
    return {name: getattr(s, name) for name, _ in s._fields_}


class PendingError:
    """Holds an exception raised inside a ctypes callback until the calling method can
    raise it: an exception cannot cross the C frames, so the callback returns nonzero and
    the library fails or stops the call."""

    def __init__(self):
        self.exc = None

    def capture(self, exc):
        if self.exc is None:  # the first one is the cause; later ones are consequences
            self.exc = exc

    def clear(self):
        self.exc = None

    def reraise(self, where, cac_error=None):
        """Raises the captured exception, if any, noting where it came from."""
        exc, self.exc = self.exc, None
        if exc is None:
            return
        note = "raised in a Python callback of %s" % where
        if cac_error is not None:
            note += " (the library reported: %s)" % cac_error
        if hasattr(exc, "add_note"):
            exc.add_note(note)
        raise exc
