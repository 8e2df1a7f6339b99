"""ctypes declarations of include/cac/cac.h and the loading of the shared library.

Every struct mirrors its C definition field for field, in order; every exported function
gets its argtypes and restype here, so a wrong argument is a Python TypeError instead of
a corrupted call.
"""

import ctypes
import ctypes.util
import glob
import os
import re
from ctypes import (CFUNCTYPE, POINTER, Structure, c_char_p, c_double, c_float, c_int,
                    c_size_t, c_uint32, c_uint64, c_void_p)

# The header this module mirrors (include/cac/cac.h).
HEADER_VERSION_MAJOR = 0
HEADER_VERSION_MINOR = 3
MAX_OBS_DIM = 4000
MAX_ACT_DIM = 64
MAX_HIDDEN_WIDTH = 4096
MAX_QUERY_ROWS = 4096
MAX_ENV_STATE = 1000000
MAX_CALIBRATION_STATES = 1000000
SHIELD_BISECTIONS = 10

# cac_status, append-only in the header.
STATUS_NAMES = {
    0: "CAC_OK",
    1: "CAC_ERR_NULL_ARG",
    2: "CAC_ERR_INVALID_ARG",
    3: "CAC_ERR_SIZE_MISMATCH",
    4: "CAC_ERR_NONFINITE",
    5: "CAC_ERR_BAD_STATE",
    6: "CAC_ERR_IO",
    7: "CAC_ERR_FORMAT",
    8: "CAC_ERR_BUFFER_TOO_SMALL",
    9: "CAC_ERR_NOMEM",
    10: "CAC_ERR_INTERNAL",
}
OK, NULL_ARG, INVALID_ARG, SIZE_MISMATCH, NONFINITE, BAD_STATE = 0, 1, 2, 3, 4, 5
IO, FORMAT, BUFFER_TOO_SMALL, NOMEM, INTERNAL = 6, 7, 8, 9, 10


# ---- structs ------------------------------------------------------------------------------

class StepInfo(Structure):
    _fields_ = [("r1", c_float), ("r2", c_float), ("barrier", c_float),
                ("lyapunov", c_float), ("terminated", c_int), ("truncated", c_int),
                ("unsafe", c_int), ("collided", c_int), ("goal_reached", c_int)]


class Transition(Structure):
    _fields_ = [("obs", POINTER(c_float)), ("action", POINTER(c_float)),
                ("next_obs", POINTER(c_float)), ("barrier", POINTER(c_float)),
                ("next_barrier", POINTER(c_float)), ("n_barriers", c_size_t),
                ("lyapunov", c_float), ("next_lyapunov", c_float),
                ("terminated", c_int), ("truncated", c_int)]


class Safety(Structure):
    _fields_ = [("value", c_float), ("certificate", c_float), ("certified", c_int)]


class EvalResult(Structure):
    _fields_ = [("episodes", c_uint32), ("safe_rate", c_double), ("goal_rate", c_double),
                ("collision_rate", c_double), ("mean_length", c_double),
                ("mean_success_length", c_double), ("mean_return_safety", c_double),
                ("mean_return_navigation", c_double),
                ("mean_initial_certificate", c_double)]


class TrainStats(Structure):
    _fields_ = [("env_steps", c_uint64), ("gradient_steps", c_uint64),
                ("episodes", c_uint64), ("recent_safe_rate", c_double),
                ("recent_return_safety", c_double), ("recent_return_navigation", c_double),
                ("critic_loss_safety", c_double), ("critic_loss_navigation", c_double),
                ("actor_loss", c_double), ("alpha", c_double),
                ("restrict_unconstrained", c_uint64), ("restrict_projected", c_uint64),
                ("restrict_fallback", c_uint64), ("refused_steps", c_uint64),
                # added in 0.2: only a library with cac_agent_stats_sized writes them
                ("elapsed_seconds", c_double), ("call_steps", c_uint64),
                ("call_steps_total", c_uint64),
                # added in 0.3
                ("check_backtracks", c_uint64), ("check_rejected", c_uint64),
                ("gate_tests", c_uint64), ("gate_rejections", c_uint64)]


# The struct grows at its end; these fields are those of 0.1, all a library writes when it
# predates the call fields.
STATS_FIELDS_01 = [name for name, _ in TrainStats._fields_][:14]


class Calibration(Structure):
    _fields_ = [("states", c_uint32), ("horizon", c_uint32), ("unsafe", c_uint32),
                ("confidence", c_double), ("threshold", c_double), ("certified", c_uint32),
                ("certified_unsafe", c_uint32), ("risk_bound", c_double),
                ("auroc", c_double), ("epsilon", c_double)]


class ShieldInfo(Structure):
    _fields_ = [("intervened", c_int), ("nominal_certificate", c_float),
                ("applied_certificate", c_float)]


PROGRESS_FN = CFUNCTYPE(c_int, c_void_p, POINTER(TrainStats))
RESET_FN = CFUNCTYPE(c_int, c_void_p, c_uint64, POINTER(c_float), POINTER(c_float),
                     POINTER(c_float))
STEP_FN = CFUNCTYPE(c_int, c_void_p, POINTER(c_float), POINTER(c_float), POINTER(c_float),
                    POINTER(c_float), POINTER(c_int), POINTER(c_int))
DESTROY_FN = CFUNCTYPE(None, c_void_p)
GET_STATE_FN = CFUNCTYPE(c_int, c_void_p, POINTER(c_double))
SET_STATE_FN = CFUNCTYPE(c_int, c_void_p, POINTER(c_double), POINTER(c_float),
                         POINTER(c_float), POINTER(c_float))


class EnvCallbacks(Structure):
    _fields_ = [("obs_dim", c_size_t), ("act_dim", c_size_t), ("n_barriers", c_size_t),
                ("max_episode_steps", c_uint32), ("reset", RESET_FN), ("step", STEP_FN),
                ("destroy", DESTROY_FN)]


class EnvStateCallbacks(Structure):
    _fields_ = [("state_size", c_size_t), ("get_state", GET_STATE_FN),
                ("set_state", SET_STATE_FN)]


STRUCTS = {
    "cac_step_info": StepInfo,
    "cac_transition": Transition,
    "cac_safety": Safety,
    "cac_eval_result": EvalResult,
    "cac_train_stats": TrainStats,
    "cac_env_callbacks": EnvCallbacks,
    "cac_env_state_callbacks": EnvStateCallbacks,
    "cac_calibration": Calibration,
    "cac_shield_info": ShieldInfo,
}

# ---- functions ----------------------------------------------------------------------------

_E = c_void_p  # cac_env *, opaque
_A = c_void_p  # cac_agent *, opaque
_S = c_int     # cac_status (an enum: int-sized, checked by the library)
_F = POINTER(c_float)
_D = POINTER(c_double)
_Z = POINTER(c_size_t)

SIGNATURES = {
    "cac_version": (c_int, []),
    "cac_version_string": (c_char_p, []),
    "cac_status_string": (c_char_p, [c_int]),
    "cac_last_error": (c_char_p, []),
    "cac_env_create": (_S, [c_char_p, c_char_p, c_uint64, POINTER(_E)]),
    "cac_env_create_custom": (_S, [POINTER(EnvCallbacks), c_void_p, POINTER(_E)]),
    "cac_env_dims": (_S, [_E, _Z, _Z]),
    "cac_env_reset": (_S, [_E, _F, c_size_t]),
    "cac_env_step": (_S, [_E, _F, c_size_t, _F, c_size_t, POINTER(StepInfo)]),
    "cac_env_describe": (_S, [_E, c_char_p, c_size_t, _Z]),
    "cac_env_spec": (_S, [_E, c_char_p, c_size_t, _Z]),
    "cac_env_destroy": (None, [_E]),
    "cac_env_get_state": (_S, [_E, _D, c_size_t, _Z]),
    "cac_env_set_state": (_S, [_E, _D, c_size_t, _F, c_size_t]),
    "cac_env_set_state_callbacks": (_S, [_E, POINTER(EnvStateCallbacks)]),
    "cac_agent_create": (_S, [c_size_t, c_size_t, c_char_p, c_uint64, POINTER(_A)]),
    "cac_agent_set_stage": (_S, [_A, c_int]),
    "cac_agent_set_options": (_S, [_A, c_char_p]),
    "cac_agent_get_stage": (_S, [_A, POINTER(c_int)]),
    "cac_agent_act": (_S, [_A, _F, c_size_t, c_int, _F, c_size_t]),
    "cac_agent_observe": (_S, [_A, POINTER(Transition)]),
    "cac_agent_update": (_S, [_A, c_uint32]),
    "cac_train": (_S, [_A, _E, c_int, c_uint64, PROGRESS_FN, c_void_p]),
    "cac_agent_stats": (_S, [_A, POINTER(TrainStats)]),
    "cac_agent_stats_sized": (_S, [_A, POINTER(TrainStats), c_size_t]),
    "cac_evaluate": (_S, [_A, _E, c_uint32, POINTER(EvalResult)]),
    "cac_agent_trained_env": (_S, [_A, c_char_p, c_size_t, _Z]),
    "cac_agent_save": (_S, [_A, c_char_p]),
    "cac_agent_load": (_S, [c_char_p, POINTER(_A)]),
    "cac_agent_dims": (_S, [_A, _Z, _Z]),
    "cac_agent_destroy": (None, [_A]),
    "cac_query_safety": (_S, [_A, _F, c_size_t, _F, c_size_t, POINTER(Safety)]),
    "cac_query_safety_batch": (_S, [_A, c_size_t, _F, c_size_t, _F, c_size_t,
                                    POINTER(Safety)]),
    "cac_certify": (_S, [_A, _E, c_uint64, c_char_p, PROGRESS_FN, c_void_p]),
    "cac_calibrate": (_S, [_A, _E, c_uint32, c_uint32, c_double, POINTER(Calibration)]),
    "cac_agent_calibration": (_S, [_A, POINTER(Calibration)]),
    "cac_shield": (_S, [_A, _F, c_size_t, _F, c_size_t, _F, POINTER(ShieldInfo)]),
    "cac_agent_export": (_S, [_A, c_char_p]),
    "cac_agent_is_exported": (_S, [_A, POINTER(c_int)]),
}


# ---- loading ------------------------------------------------------------------------------

# Functions a 0.2 library may lack (built before they were added): declared when present.
OPTIONAL = {"cac_agent_stats_sized"}


class LibraryNotFound(ImportError):
    """The shared library could not be found or loaded."""


class VersionMismatch(ImportError):
    """The shared library's version is not one this package was written for."""


def _version_key(path):
    # libcac.so first (the build's own symlink), then the highest numbered file, so a
    # stale libcac.so.0.1.0 left in build/ never wins over libcac.so.0.2.0.
    tail = os.path.basename(path)[len("libcac.so"):]
    numbers = [int(n) for n in re.findall(r"\d+", tail)]
    return (tail == "", numbers)


def candidate_paths():
    """Where the library is looked for, in order: CAC_LIBRARY, the repository's build/,
    then the system's search path (ctypes.util.find_library)."""
    env = os.environ.get("CAC_LIBRARY")
    if env:
        return [env]
    here = os.path.dirname(os.path.abspath(__file__))
    build = os.path.join(here, "..", "..", "build")
    found = sorted(glob.glob(os.path.join(build, "libcac.so*")), key=_version_key,
                   reverse=True)
    paths = [os.path.normpath(p) for p in found]
    system = ctypes.util.find_library("cac")
    if system:
        paths.append(system)
    return paths


def check_version(number):
    """Raises VersionMismatch unless cac_version() `number` has the header's major and at
    least its minor (MAJOR*10000 + MINOR*100 + PATCH)."""
    major, minor = number // 10000, number // 100 % 100
    if major != HEADER_VERSION_MAJOR or minor < HEADER_VERSION_MINOR:
        raise VersionMismatch(
            "libcac version %d.%d.%d is not compatible with this package, which needs "
            "%d.x with x >= %d (set CAC_LIBRARY to a matching libcac.so)"
            % (major, minor, number % 100, HEADER_VERSION_MAJOR, HEADER_VERSION_MINOR))


def declare(lib):
    """Sets argtypes and restype of every function in SIGNATURES on `lib`."""
    for name, (restype, argtypes) in SIGNATURES.items():
        try:
            fn = getattr(lib, name)
        except AttributeError:
            if name in OPTIONAL:
                continue
            raise VersionMismatch("libcac at %s has no %s: it is older than this package"
                                  % (lib._name, name)) from None
        fn.restype = restype
        fn.argtypes = argtypes
    return lib


def load():
    """Loads, declares and version-checks the library; returns (CDLL, path)."""
    paths = candidate_paths()
    if not paths:
        raise LibraryNotFound(
            "libcac not found: set CAC_LIBRARY to the path of libcac.so, build it in the "
            "repository's build/ folder (cmake --build build), or install it where the "
            "dynamic loader finds it")
    errors = []
    for path in paths:
        try:
            # CDLL (not PyDLL) releases the GIL during every call, so queries from several
            # Python threads run in parallel as the header allows.
            lib = ctypes.CDLL(path)
        except OSError as e:
            errors.append("%s: %s" % (path, e))
            continue
        lib.cac_version.restype = c_int
        lib.cac_version.argtypes = []
        check_version(lib.cac_version())
        return declare(lib), path
    raise LibraryNotFound("libcac could not be loaded (" + "; ".join(errors) + ")")


LIB, LIBRARY_PATH = load()
# Whether the library fills cac_train_stats' 0.2 fields (the call's time and steps).
HAS_CALL_STATS = hasattr(LIB, "cac_agent_stats_sized")


def last_error():
    """cac_last_error() of this thread, as str."""
    msg = LIB.cac_last_error()
    return msg.decode("utf-8", "replace") if msg else ""


def status_string(status):
    s = LIB.cac_status_string(int(status))
    return s.decode("utf-8", "replace") if s else ""
