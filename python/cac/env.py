"""cac.Env: a built-in environment (cart-pole, auv_pool) or one written in Python."""

import ctypes
import json
import math

import numpy as np

from . import _lib
from ._util import PendingError, dptr, encode_options, f32, fptr, text_out
from .errors import check, error_for
from .spaces import box

_MASK64 = (1 << 64) - 1


def _splitmix64(x):
    x = (x + 0x9E3779B97F4A7C15) & _MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


def _fill(ptr, values, n, what):
    """Copies n floats from `values` (scalar or sequence) to the C array `ptr`."""
    a = np.asarray(values, dtype=np.float32).reshape(-1)
    if a.size != n:
        raise ValueError("%s has %d values, expected %d" % (what, a.size, n))
    ctypes.memmove(ptr, a.ctypes.data, 4 * n)


class Env:
    """An environment of the library, with a Gymnasium-like interface.

    Env("cartpole", options="max_steps=200", seed=1) makes a built-in one (options as in
    cac.h, text or mapping); Env.custom(...) wraps Python functions. The seed drives every
    reset: reset() continues that sequence, reset(seed=s) starts the sequence of a fresh
    Env made with seed s (the underlying environment is recreated).

    step() returns (obs, reward, terminated, truncated, info) with reward the navigation
    reward r2 and info {r1, r2, barrier, lyapunov, unsafe, collided, goal_reached}.
    """

    def __init__(self, name, options=None, seed=0):
        self._handle = None
        self._pending = PendingError()
        self._name = name
        self._options = encode_options(options)
        self._seed = int(seed)
        self._custom = None
        self._create()
        self._init_dims()

    # ---- construction ------------------------------------------------------------------

    @classmethod
    def custom(cls, reset_fn, step_fn, obs_dim, act_dim, n_barriers, max_episode_steps,
               get_state_fn=None, set_state_fn=None, state_size=None, seed=0):
        """An environment written in Python.

        reset_fn(seed) -> (obs, barrier, lyapunov); seed is an int drawn by the library
          for this episode (mixed with `seed` when that is not 0).
        step_fn(action) -> (next_obs, barrier, lyapunov, terminated, goal_reached); action
          is a float32 array of act_dim values; goal_reached may be left out (4-tuple).
        barrier is n_barriers values h_i (a scalar when n_barriers is 1), lyapunov l >= 0.
        The library adds the time limit (max_episode_steps), r1, r2 and `unsafe`.

        Optional state, for get_state()/set_state() and branching certification:
        get_state_fn() -> state_size numbers; set_state_fn(state) -> (obs, barrier,
        lyapunov), or None to reject the state (set_state then raises InvalidArgument).

        An exception in any of these functions makes the library call fail; the method
        that made it (step, reset, Agent.train, ...) raises that exception again.
        """
        self = cls.__new__(cls)
        self._handle = None
        self._pending = PendingError()
        self._name = "custom"
        self._options = None
        self._seed = int(seed)
        self._seed_cell = [self._seed]
        if (get_state_fn is None) != (set_state_fn is None):
            raise ValueError("get_state_fn and set_state_fn go together")
        if get_state_fn is not None and not state_size:
            raise ValueError("state_size is needed with get_state_fn")
        self._custom = dict(reset_fn=reset_fn, step_fn=step_fn, obs_dim=int(obs_dim),
                            act_dim=int(act_dim), n_barriers=int(n_barriers),
                            max_episode_steps=int(max_episode_steps),
                            get_state_fn=get_state_fn, set_state_fn=set_state_fn,
                            state_size=int(state_size or 0))
        self._make_callbacks()
        self._create()
        self._init_dims()
        return self

    def _make_callbacks(self):
        c = self._custom
        O, A, B = c["obs_dim"], c["act_dim"], c["n_barriers"]
        reset_fn, step_fn = c["reset_fn"], c["step_fn"]
        # Captured instead of self, so that the callbacks do not keep the Env alive.
        pending, seed_cell = self._pending, self._seed_cell

        # Each trampoline catches everything (KeyboardInterrupt too): an exception must not
        # unwind through the library's C++ frames, and a nonzero return makes the call fail.
        def reset(user, seed, obs, barrier, lyapunov):
            try:
                if seed_cell[0]:
                    seed = _splitmix64(seed ^ _splitmix64(seed_cell[0]))
                o, b, l = reset_fn(int(seed))
                _fill(obs, o, O, "reset_fn's obs")
                _fill(barrier, b, B, "reset_fn's barrier")
                lyapunov[0] = float(l)
                return 0
            except BaseException as e:
                pending.capture(e)
                return 1

        def step(user, action, next_obs, barrier, lyapunov, terminated, goal_reached):
            try:
                out = step_fn(np.array(action[:A], dtype=np.float32))
                if len(out) == 4:
                    o, b, l, t = out
                    g = False
                else:
                    o, b, l, t, g = out
                _fill(next_obs, o, O, "step_fn's next_obs")
                _fill(barrier, b, B, "step_fn's barrier")
                lyapunov[0] = float(l)
                terminated[0] = 1 if t else 0
                goal_reached[0] = 1 if g else 0
                return 0
            except BaseException as e:
                pending.capture(e)
                return 1

        # The CFUNCTYPE objects live as long as this Env: the library keeps the pointers.
        self._cb_objects = [_lib.RESET_FN(reset), _lib.STEP_FN(step), _lib.DESTROY_FN()]
        self._callbacks = _lib.EnvCallbacks(O, A, B, c["max_episode_steps"],
                                            *self._cb_objects)
        self._state_callbacks = None
        if c["get_state_fn"] is not None:
            get_fn, set_fn, S = c["get_state_fn"], c["set_state_fn"], c["state_size"]

            def get_state(user, state):
                try:
                    a = np.asarray(get_fn(), dtype=np.float64).reshape(-1)
                    if a.size != S:
                        raise ValueError("get_state_fn returned %d values, expected %d"
                                         % (a.size, S))
                    ctypes.memmove(state, a.ctypes.data, 8 * S)
                    return 0
                except BaseException as e:
                    pending.capture(e)
                    return 1

            def set_state(user, state, obs, barrier, lyapunov):
                try:
                    out = set_fn(np.array(state[:S], dtype=np.float64))
                    if out is None or out is False:
                        return 1  # rejected: the library reports INVALID_ARG
                    o, b, l = out
                    _fill(obs, o, O, "set_state_fn's obs")
                    _fill(barrier, b, B, "set_state_fn's barrier")
                    lyapunov[0] = float(l)
                    return 0
                except BaseException as e:
                    pending.capture(e)
                    return 1

            self._cb_objects += [_lib.GET_STATE_FN(get_state), _lib.SET_STATE_FN(set_state)]
            self._state_callbacks = _lib.EnvStateCallbacks(S, *self._cb_objects[3:])

    def _create(self):
        handle = ctypes.c_void_p()
        if self._custom is None:
            name = self._name.encode() if isinstance(self._name, str) else self._name
            check(_lib.LIB.cac_env_create(name, self._options, self._seed,
                                          ctypes.byref(handle)), "cac_env_create")
        else:
            check(_lib.LIB.cac_env_create_custom(ctypes.byref(self._callbacks), None,
                                                 ctypes.byref(handle)),
                  "cac_env_create_custom")
            if self._state_callbacks is not None:
                status = _lib.LIB.cac_env_set_state_callbacks(
                    handle, ctypes.byref(self._state_callbacks))
                if status != _lib.OK:
                    err = error_for(status, "cac_env_set_state_callbacks")
                    _lib.LIB.cac_env_destroy(handle)
                    raise err
        self._handle = handle
        # kept for __del__, when module globals may already be gone at shutdown
        self._destroy_fn = _lib.LIB.cac_env_destroy

    def _init_dims(self):
        od, ad = ctypes.c_size_t(), ctypes.c_size_t()
        check(_lib.LIB.cac_env_dims(self._handle, ctypes.byref(od), ctypes.byref(ad)),
              "cac_env_dims")
        self.obs_dim, self.act_dim = od.value, ad.value
        self.observation_space = box(-math.inf, math.inf, self.obs_dim)
        self.action_space = box(-1.0, 1.0, self.act_dim)

    # ---- helpers -----------------------------------------------------------------------

    @property
    def handle(self):
        """The cac_env * (ctypes.c_void_p); ValueError once closed."""
        if self._handle is None:
            raise ValueError("operation on a closed cac.Env")
        return self._handle

    def _raise(self, status, function):
        """After a call: re-raises a callback's exception, else the status' CacError."""
        err = None if status == _lib.OK else error_for(status, function)
        self._pending.reraise(function, err)
        if err is not None:
            raise err

    @property
    def name(self):
        return self._name

    @property
    def seed(self):
        """The seed the current sequence of resets came from."""
        return self._seed

    # ---- Gymnasium-like interface ------------------------------------------------------

    def reset(self, seed=None, options=None):
        """Starts an episode: (obs, info). seed=None continues this Env's sequence of
        episodes; an int recreates the environment with that seed (its state and the
        episode sequence restart). options is accepted for Gymnasium compatibility and
        must be None (environment options are fixed at creation)."""
        if options is not None:
            raise ValueError("environment options are fixed at creation: Env(name, options)")
        h = self.handle
        if seed is not None:
            self._destroy_handle()
            self._seed = int(seed)
            if self._custom is not None:
                self._seed_cell[0] = self._seed
            self._create()
            h = self._handle
        obs = np.empty(self.obs_dim, dtype=np.float32)
        self._raise(_lib.LIB.cac_env_reset(h, fptr(obs), obs.size), "cac_env_reset")
        return obs, {}

    def step(self, action):
        """One step: (obs, reward, terminated, truncated, info), reward = r2."""
        h = self.handle
        a = f32(action, 1, "action")
        obs = np.empty(self.obs_dim, dtype=np.float32)
        info = _lib.StepInfo()
        self._raise(_lib.LIB.cac_env_step(h, fptr(a), a.size, fptr(obs), obs.size,
                                          ctypes.byref(info)), "cac_env_step")
        d = {"r1": info.r1, "r2": info.r2, "barrier": info.barrier, "lyapunov": info.lyapunov,
             "unsafe": bool(info.unsafe), "collided": bool(info.collided),
             "goal_reached": bool(info.goal_reached)}
        return obs, float(info.r2), bool(info.terminated), bool(info.truncated), d

    def describe(self):
        """The environment's layout and current pose (cac_env_describe) as a dict."""
        return json.loads(text_out(_lib.LIB.cac_env_describe, self.handle, self._raise,
                                   "cac_env_describe"))

    @property
    def spec(self):
        """What made the environment (cac_env_spec): "NAME:key=value;..." with every option
        at its effective value, "custom" for a host's; what Agent.trained_env names."""
        return text_out(_lib.LIB.cac_env_spec, self.handle, self._raise, "cac_env_spec")

    def get_state(self):
        """The whole state (cac_env_get_state) as a float64 array, for set_state()."""
        h = self.handle
        need = ctypes.c_size_t()
        status = _lib.LIB.cac_env_get_state(h, None, 0, ctypes.byref(need))
        if status != _lib.BUFFER_TOO_SMALL:
            self._raise(status, "cac_env_get_state")
        state = np.empty(need.value, dtype=np.float64)
        self._raise(_lib.LIB.cac_env_get_state(h, dptr(state), state.size,
                                               ctypes.byref(need)), "cac_env_get_state")
        return state[:need.value]

    def set_state(self, state):
        """Restores a state from get_state() of an Env with the same name and options;
        returns the observation. Stepping from it repeats the original bits."""
        h = self.handle
        s = np.ascontiguousarray(state, dtype=np.float64).reshape(-1)
        obs = np.empty(self.obs_dim, dtype=np.float32)
        self._raise(_lib.LIB.cac_env_set_state(h, dptr(s), s.size, fptr(obs), obs.size),
                    "cac_env_set_state")
        return obs

    # ---- lifetime ----------------------------------------------------------------------

    def _destroy_handle(self):
        if self._handle is not None:
            handle, self._handle = self._handle, None
            self._destroy_fn(handle)

    def close(self):
        """Frees the environment; further calls raise ValueError. Idempotent."""
        self._destroy_handle()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self._destroy_handle()
        except Exception:
            pass

    def __repr__(self):
        state = "closed" if self._handle is None else "obs_dim=%d, act_dim=%d" % (
            self.obs_dim, self.act_dim)
        return "cac.Env(%r, seed=%d, %s)" % (self._name, self._seed, state)
