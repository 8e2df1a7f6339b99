"""cac: Certificated Actor-Critic safe RL, the C library (libcac.so) bound through ctypes.

    import cac
    with cac.Env("cartpole", seed=1) as env, cac.Agent(4, 1, "obs_scale=1,1,10,1") as agent:
        agent.train(env, stage=1, steps=20000)
        print(agent.evaluate(env, 20)["safe_rate"])
        value, certificate, certified = agent.query_safety(env.reset()[0])

Pure Python (ctypes and numpy); the package does not ship the shared library. It loads,
in this order: the file named by the environment variable CAC_LIBRARY; the newest
libcac.so* in the build/ folder of the repository this package sits in (python/../build);
ctypes.util.find_library("cac"). Importing fails with cac.LibraryNotFound or
cac.VersionMismatch (both ImportError) unless the library's major version is 0 and its
minor at least 2.

Install offline, without build-time downloads: --no-build-isolation makes pip build with
the interpreter's own setuptools and wheel instead of downloading them, and
--system-site-packages lets the venv see numpy. With Debian's interpreter and its
python3-venv, python3-setuptools, python3-wheel and python3-numpy:

    /usr/bin/python3 -m venv --system-site-packages /tmp/v
    /tmp/v/bin/pip install --no-build-isolation ./python

(Another python3 first on PATH, e.g. pyenv's, sees none of Debian's packages.)

Errors: every failing library call raises a subclass of cac.CacError (InvalidArgument,
SizeMismatch, NonFinite, BadState, ...) with .status, .status_name and the library's
message (cac_last_error) in str(e). An exception raised in Python code the library calls
back (a custom environment, a training callback) stops that call and is raised again by
the method that made it.
"""

from . import _lib
from ._lib import (LIBRARY_PATH, MAX_QUERY_ROWS, LibraryNotFound, VersionMismatch,
                   check_version)
from .agent import Agent, Safety, SafetyBatch, ShieldInfo
from .env import Env
from .errors import (BadState, BufferTooSmall, CacError, FormatError, InternalError,
                     InvalidArgument, IOFailure, NonFinite, NullArgument, OutOfMemory,
                     SizeMismatch)
from .progress import Reporter
from .spaces import Box

#: cac_version() of the loaded library: MAJOR*10000 + MINOR*100 + PATCH.
version_number = _lib.LIB.cac_version()
#: (major, minor, patch) of the loaded library.
version_info = (version_number // 10000, version_number // 100 % 100, version_number % 100)
#: cac_version_string() of the loaded library, e.g. "0.2.0".
library_version = _lib.LIB.cac_version_string().decode()

__version__ = "0.3.0"

__all__ = [
    "Agent", "Env", "Box", "Safety", "SafetyBatch", "ShieldInfo", "Reporter",
    "CacError", "NullArgument", "InvalidArgument", "SizeMismatch", "NonFinite", "BadState",
    "IOFailure", "FormatError", "BufferTooSmall", "OutOfMemory", "InternalError",
    "LibraryNotFound", "VersionMismatch", "check_version", "LIBRARY_PATH", "MAX_QUERY_ROWS",
    "version_number", "version_info", "library_version", "status_string",
]


def status_string(status):
    """cac_status_string(status), e.g. "CAC_ERR_BAD_STATE: the call is not valid now"."""
    return _lib.status_string(status)
