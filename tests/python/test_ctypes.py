"""The cac shared library driven from Python through ctypes, as a Python host would use it.

Standard library only. The library path comes from the environment variable CAC_LIBRARY
(set by tests/CMakeLists.txt); struct layouts mirror include/cac/cac.h field for field.
"""

import ctypes
import json
import math
import os
import re
import tempfile
import unittest
from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_char_p, c_double, c_float,
                    c_int, c_size_t, c_uint32, c_uint64, c_void_p)

HERE = os.path.dirname(os.path.abspath(__file__))
HEADER = os.path.join(HERE, "..", "..", "include", "cac", "cac.h")

# cac_status values (append-only, from the header).
OK, NULL_ARG, INVALID_ARG, SIZE_MISMATCH, NONFINITE, BAD_STATE = 0, 1, 2, 3, 4, 5
BUFFER_TOO_SMALL = 8  # after CAC_ERR_IO (6) and CAC_ERR_FORMAT (7)
IO, FORMAT, BUFFER_TOO_SMALL, NOMEM, INTERNAL = 6, 7, 8, 9, 10

SMALL = b"actor_hidden=16;critic_hidden=16;batch=8;buffer=100;warmup=0"

# ---- structs -----------------------------------------------------------------------------


class StepInfo(Structure):
    _fields_ = [("r1", c_float), ("r2", c_float), ("barrier", c_float), ("lyapunov", c_float),
                ("terminated", c_int), ("truncated", c_int), ("unsafe", c_int),
                ("collided", c_int), ("goal_reached", c_int)]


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
                ("mean_return_navigation", c_double), ("mean_initial_certificate", c_double)]


class TrainStats(Structure):
    _fields_ = [("env_steps", c_uint64), ("gradient_steps", c_uint64), ("episodes", c_uint64),
                ("recent_safe_rate", c_double), ("recent_return_safety", c_double),
                ("recent_return_navigation", c_double), ("critic_loss_safety", c_double),
                ("critic_loss_navigation", c_double), ("actor_loss", c_double),
                ("alpha", c_double), ("restrict_unconstrained", c_uint64),
                ("restrict_projected", c_uint64), ("restrict_fallback", c_uint64),
                ("refused_steps", c_uint64)]


class Calibration(Structure):
    _fields_ = [("states", c_uint32), ("horizon", c_uint32), ("unsafe", c_uint32),
                ("confidence", c_double), ("threshold", c_double), ("certified", c_uint32),
                ("certified_unsafe", c_uint32), ("risk_bound", c_double), ("auroc", c_double),
                ("epsilon", c_double)]


class ShieldInfo(Structure):
    _fields_ = [("intervened", c_int), ("nominal_certificate", c_float),
                ("applied_certificate", c_float)]


PROGRESS_FN = CFUNCTYPE(c_int, c_void_p, POINTER(TrainStats))
RESET_FN = CFUNCTYPE(c_int, c_void_p, c_uint64, POINTER(c_float), POINTER(c_float),
                     POINTER(c_float))
STEP_FN = CFUNCTYPE(c_int, c_void_p, POINTER(c_float), POINTER(c_float), POINTER(c_float),
                    POINTER(c_float), POINTER(c_int), POINTER(c_int))
DESTROY_FN = CFUNCTYPE(None, c_void_p)


class EnvCallbacks(Structure):
    _fields_ = [("obs_dim", c_size_t), ("act_dim", c_size_t), ("n_barriers", c_size_t),
                ("max_episode_steps", c_uint32), ("reset", RESET_FN), ("step", STEP_FN),
                ("destroy", DESTROY_FN)]


# ---- the library ---------------------------------------------------------------------------


def load_library():
    lib = ctypes.CDLL(os.environ["CAC_LIBRARY"])
    E, A = c_void_p, c_void_p  # opaque handles
    st = c_int
    sig = {
        "cac_version": (c_int, []),
        "cac_version_string": (c_char_p, []),
        "cac_status_string": (c_char_p, [c_int]),
        "cac_last_error": (c_char_p, []),
        "cac_env_create": (st, [c_char_p, c_char_p, c_uint64, POINTER(E)]),
        "cac_env_create_custom": (st, [POINTER(EnvCallbacks), c_void_p, POINTER(E)]),
        "cac_env_dims": (st, [E, POINTER(c_size_t), POINTER(c_size_t)]),
        "cac_env_reset": (st, [E, POINTER(c_float), c_size_t]),
        "cac_env_step": (st, [E, POINTER(c_float), c_size_t, POINTER(c_float), c_size_t,
                              POINTER(StepInfo)]),
        "cac_env_describe": (st, [E, ctypes.c_char_p, c_size_t, POINTER(c_size_t)]),
        "cac_env_destroy": (None, [E]),
        "cac_agent_create": (st, [c_size_t, c_size_t, c_char_p, c_uint64, POINTER(A)]),
        "cac_agent_set_stage": (st, [A, c_int]),
        "cac_agent_set_options": (st, [A, c_char_p]),
        "cac_agent_get_stage": (st, [A, POINTER(c_int)]),
        "cac_agent_act": (st, [A, POINTER(c_float), c_size_t, c_int, POINTER(c_float),
                               c_size_t]),
        "cac_agent_observe": (st, [A, POINTER(Transition)]),
        "cac_agent_update": (st, [A, c_uint32]),
        "cac_train": (st, [A, E, c_int, c_uint64, PROGRESS_FN, c_void_p]),
        "cac_agent_stats": (st, [A, POINTER(TrainStats)]),
        "cac_evaluate": (st, [A, E, c_uint32, POINTER(EvalResult)]),
        "cac_agent_save": (st, [A, c_char_p]),
        "cac_agent_load": (st, [c_char_p, POINTER(A)]),
        "cac_agent_dims": (st, [A, POINTER(c_size_t), POINTER(c_size_t)]),
        "cac_agent_destroy": (None, [A]),
        "cac_query_safety": (st, [A, POINTER(c_float), c_size_t, POINTER(c_float), c_size_t,
                                  POINTER(Safety)]),
        "cac_query_safety_batch": (st, [A, c_size_t, POINTER(c_float), c_size_t,
                                        POINTER(c_float), c_size_t, POINTER(Safety)]),
        "cac_env_get_state": (st, [E, POINTER(c_double), c_size_t, POINTER(c_size_t)]),
        "cac_env_set_state": (st, [E, POINTER(c_double), c_size_t, POINTER(c_float), c_size_t]),
        "cac_certify": (st, [A, E, c_uint64, c_char_p, PROGRESS_FN, c_void_p]),
        "cac_calibrate": (st, [A, E, c_uint32, c_uint32, c_double, POINTER(Calibration)]),
        "cac_agent_calibration": (st, [A, POINTER(Calibration)]),
        "cac_shield": (st, [A, POINTER(c_float), c_size_t, POINTER(c_float), c_size_t,
                            POINTER(c_float), POINTER(ShieldInfo)]),
        "cac_agent_export": (st, [A, c_char_p]),
        "cac_agent_is_exported": (st, [A, POINTER(c_int)]),
    }
    for name, (restype, argtypes) in sig.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return lib


LIB = load_library()


def floats(values):
    return (c_float * len(values))(*values)


def last_error():
    return LIB.cac_last_error().decode()


def make_agent(obs_dim, act_dim, options=SMALL, seed=1):
    a = c_void_p()
    rc = LIB.cac_agent_create(obs_dim, act_dim, options, seed, byref(a))
    if rc != OK:
        raise AssertionError("cac_agent_create(%r) = %d: %s" % (options, rc, last_error()))
    return a


class Lcg:
    """Deterministic numbers in [-1, 1) without the random module's version drift."""

    def __init__(self, seed):
        self.s = seed & 0xFFFFFFFFFFFFFFFF

    def __call__(self):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) & 0xFFFFFFFFFFFFFFFF
        return (self.s >> 11) / float(1 << 53) * 2.0 - 1.0


class PointEnv:
    """A 1-D point that must stay in [-1, 1]: barrier h = 1 - x^2, Lyapunov l = x^2."""

    def __init__(self, fail_step=False):
        self.x = 0.0
        self.resets = self.steps = self.destroyed = 0
        self.fail_step = fail_step
        # The CFUNCTYPE objects must outlive the environment.
        self._reset = RESET_FN(self.reset)
        self._step = STEP_FN(self.step)
        self._destroy = DESTROY_FN(self.destroy)

    def callbacks(self, max_steps=100):
        return EnvCallbacks(1, 1, 1, max_steps, self._reset, self._step, self._destroy)

    def reset(self, user, seed, obs, barrier, lyapunov):
        self.resets += 1
        self.x = (seed % 1000) / 1000.0 - 0.5
        obs[0] = self.x
        barrier[0] = 1.0 - self.x * self.x
        lyapunov[0] = self.x * self.x
        return 0

    def step(self, user, action, next_obs, barrier, lyapunov, terminated, goal_reached):
        self.steps += 1
        if self.fail_step:
            return 1
        a = max(-1.0, min(1.0, action[0]))
        self.x += 0.1 * a
        next_obs[0] = self.x
        barrier[0] = 1.0 - self.x * self.x
        lyapunov[0] = self.x * self.x
        terminated[0] = 1 if abs(self.x) > 1.0 else 0
        goal_reached[0] = 1 if abs(self.x) < 0.05 else 0
        return 0

    def destroy(self, user):
        self.destroyed += 1


def make_point_env(py_env, max_steps=100):
    cb = py_env.callbacks(max_steps)
    env = c_void_p()
    rc = LIB.cac_env_create_custom(byref(cb), None, byref(env))
    if rc != OK:
        raise AssertionError("cac_env_create_custom = %d: %s" % (rc, last_error()))
    return env


def safety_tuple(s):
    return (s.value, s.certificate, s.certified)


# ---- tests -------------------------------------------------------------------------------


class VersionTest(unittest.TestCase):
    def test_version_matches_header(self):
        with open(HEADER) as f:
            text = f.read()
        macro = {}
        for part in ("MAJOR", "MINOR", "PATCH"):
            m = re.search(r"#define\s+CAC_VERSION_%s\s+(\d+)" % part, text)
            self.assertIsNotNone(m, part)
            macro[part] = int(m.group(1))
        want = macro["MAJOR"] * 10000 + macro["MINOR"] * 100 + macro["PATCH"]
        self.assertEqual(LIB.cac_version(), want)
        self.assertEqual(LIB.cac_version_string().decode(),
                         "%d.%d.%d" % (macro["MAJOR"], macro["MINOR"], macro["PATCH"]))

    def test_status_strings(self):
        names = set()
        for code in range(OK, INTERNAL + 1):
            s = LIB.cac_status_string(code)
            self.assertTrue(s)
            names.add(s)
        self.assertEqual(len(names), INTERNAL + 1)
        self.assertTrue(LIB.cac_status_string(999))


class CartPoleTest(unittest.TestCase):
    def setUp(self):
        self.env = c_void_p()
        self.assertEqual(LIB.cac_env_create(b"cartpole", None, 5, byref(self.env)), OK)

    def tearDown(self):
        LIB.cac_env_destroy(self.env)

    def test_dims_reset_step(self):
        od, ad = c_size_t(), c_size_t()
        self.assertEqual(LIB.cac_env_dims(self.env, byref(od), byref(ad)), OK)
        self.assertEqual((od.value, ad.value), (4, 1))
        obs, nxt, info = (c_float * 4)(), (c_float * 4)(), StepInfo()
        act = floats([0.0])
        self.assertEqual(LIB.cac_env_step(self.env, act, 1, nxt, 4, byref(info)), BAD_STATE)
        self.assertIn("reset", last_error())
        self.assertEqual(LIB.cac_env_reset(self.env, obs, 4), OK)
        self.assertTrue(all(math.isfinite(v) for v in obs))
        self.assertLessEqual(abs(obs[0]), 2.4)
        for _ in range(5):
            self.assertEqual(LIB.cac_env_step(self.env, act, 1, nxt, 4, byref(info)), OK)
            self.assertGreater(info.r1, 0.0)
            self.assertLessEqual(info.r1, 1.0)
            self.assertTrue(math.isfinite(info.r2))
            self.assertGreater(info.barrier, 0.0)
            self.assertLessEqual(info.barrier, 1.0)
            self.assertGreaterEqual(info.lyapunov, 0.0)
            self.assertEqual((info.terminated, info.truncated, info.unsafe, info.collided),
                             (0, 0, 0, 0))
        # wrong lengths and non-finite actions
        self.assertEqual(LIB.cac_env_reset(self.env, obs, 3), SIZE_MISMATCH)
        self.assertIn("obs_len", last_error())
        self.assertEqual(LIB.cac_env_step(self.env, floats([float("nan")]), 1, nxt, 4,
                                          byref(info)), NONFINITE)
        self.assertEqual(LIB.cac_env_step(self.env, act, 2, nxt, 4, byref(info)), SIZE_MISMATCH)

    def test_describe(self):
        obs = (c_float * 4)()
        self.assertEqual(LIB.cac_env_reset(self.env, obs, 4), OK)
        needed = c_size_t()
        self.assertEqual(LIB.cac_env_describe(self.env, None, 0, byref(needed)),
                         BUFFER_TOO_SMALL)
        buf = ctypes.create_string_buffer(needed.value)
        written = c_size_t()
        self.assertEqual(LIB.cac_env_describe(self.env, buf, needed.value, byref(written)), OK)
        self.assertEqual(written.value, needed.value - 1)
        doc = json.loads(buf.value.decode())
        self.assertEqual(doc.get("env"), "cartpole")
        self.assertAlmostEqual(doc["state"]["x"], obs[0], places=5)

    def test_bad_env_options(self):
        for options, key in [(b"force_mag=-1", "force_mag"), (b"bogus=1", "bogus"),
                             (b"max_steps=abc", "max_steps")]:
            env = c_void_p(1234)
            self.assertEqual(LIB.cac_env_create(b"cartpole", options, 1, byref(env)),
                             INVALID_ARG, options)
            self.assertIn(key, last_error())
            self.assertEqual(env.value, 1234)
        env = c_void_p(1234)
        self.assertEqual(LIB.cac_env_create(b"no_such_env", None, 1, byref(env)), INVALID_ARG)
        self.assertEqual(env.value, 1234)
        self.assertEqual(LIB.cac_env_create(None, None, 1, byref(env)), NULL_ARG)
        self.assertIn("name", last_error())


class AgentOptionsTest(unittest.TestCase):
    def test_bad_options_name_the_key(self):
        cases = [(b"bogus=1", "bogus"), (b"gamma=abc", "gamma"), (b"gamma=1.5", "gamma"),
                 (b"batch=0", "batch"), (b"restrict=cos:2", "restrict"),
                 (b"reward=tradeoff:7", "reward"), (b"critic_hidden=64,,64", "critic_hidden"),
                 (b"tau=0;tau=0", "tau"), (b"epsilon=-1", "epsilon")]
        for options, key in cases:
            a = c_void_p(4321)
            rc = LIB.cac_agent_create(4, 1, options, 1, byref(a))
            self.assertEqual(rc, INVALID_ARG, options)
            self.assertIn(key, last_error(), options)
            self.assertEqual(a.value, 4321, options)

    def test_null_out_and_dims(self):
        self.assertEqual(LIB.cac_agent_create(4, 1, SMALL, 1, None), NULL_ARG)
        self.assertIn("out", last_error())
        a = c_void_p(4321)
        self.assertEqual(LIB.cac_agent_create(0, 1, SMALL, 1, byref(a)), INVALID_ARG)
        self.assertIn("obs_dim", last_error())
        self.assertEqual(a.value, 4321)

    def test_stages(self):
        a = make_agent(4, 1)
        try:
            stage = c_int()
            self.assertEqual(LIB.cac_agent_get_stage(a, byref(stage)), OK)
            self.assertEqual(stage.value, 1)
            self.assertEqual(LIB.cac_agent_set_stage(a, 2), OK)
            self.assertEqual(LIB.cac_agent_set_stage(a, 1), BAD_STATE)
            self.assertEqual(LIB.cac_agent_set_stage(a, 3), INVALID_ARG)
            self.assertEqual(LIB.cac_agent_get_stage(a, byref(stage)), OK)
            self.assertEqual(stage.value, 2)
        finally:
            LIB.cac_agent_destroy(a)
        t = make_agent(4, 1, SMALL + b";reward=tradeoff:0.5")
        try:
            self.assertEqual(LIB.cac_agent_set_stage(t, 2), BAD_STATE)
        finally:
            LIB.cac_agent_destroy(t)

    def test_set_options_between_stages(self):
        a = make_agent(4, 1)
        try:
            self.assertEqual(LIB.cac_agent_set_stage(a, 2), OK)
            self.assertEqual(LIB.cac_agent_set_options(a, b"restrict=none;epsilon=0.1"), OK)
            self.assertEqual(LIB.cac_agent_set_options(a, b"critic_hidden=8"), INVALID_ARG)
            self.assertIn(b"critic_hidden", LIB.cac_last_error())
            self.assertEqual(LIB.cac_agent_set_options(a, b"restrict=maybe"), INVALID_ARG)
            self.assertIn(b"restrict", LIB.cac_last_error())
        finally:
            LIB.cac_agent_destroy(a)

    def test_auv_pool_describe(self):
        env = c_void_p()
        self.assertEqual(LIB.cac_env_create(b"auv_pool", b"start_corner=2", 5, byref(env)), OK)
        try:
            od, ad = c_size_t(), c_size_t()
            self.assertEqual(LIB.cac_env_dims(env, byref(od), byref(ad)), OK)
            self.assertEqual((od.value, ad.value), (17, 1))
            obs = (c_float * 17)()
            self.assertEqual(LIB.cac_env_reset(env, obs, 17), OK)
            need = c_size_t()
            self.assertEqual(LIB.cac_env_describe(env, None, 0, byref(need)), BUFFER_TOO_SMALL)
            buf = ctypes.create_string_buffer(need.value)
            self.assertEqual(LIB.cac_env_describe(env, buf, need.value, byref(need)), OK)
            d = json.loads(buf.value.decode())
            self.assertEqual(d["env"], "auv_pool")
            self.assertEqual(len(d["obstacles"]), 9)
            self.assertEqual((d["start"]["x"], d["start"]["y"]), (4, 4))  # corner 2 is (+,+)
            self.assertLess(d["goal"]["x"] + d["goal"]["y"], 0)  # the opposite diagonal half
            self.assertAlmostEqual(obs[12], d["vehicle"]["x"] / 5, places=6)
            self.assertAlmostEqual(obs[4], d["beams"][4]["range"] / 10, places=6)
        finally:
            LIB.cac_env_destroy(env)


class HostEnvTrainingTest(unittest.TestCase):
    def test_train_with_progress_and_early_stop(self):
        py_env = PointEnv()
        env = make_point_env(py_env)
        a = make_agent(1, 1, b"actor_hidden=32;critic_hidden=32;batch=32;buffer=10000;"
                             b"warmup=200;progress_every=500")
        try:
            calls = []

            def count(user, stats):
                calls.append(stats.contents.env_steps)
                return 0

            counter = PROGRESS_FN(count)
            self.assertEqual(LIB.cac_train(a, env, 1, 3000, counter, None), OK)
            self.assertEqual(calls, [500, 1000, 1500, 2000, 2500, 3000])
            self.assertGreater(py_env.steps, 0)
            self.assertGreater(py_env.resets, 0)
            stats = TrainStats()
            self.assertEqual(LIB.cac_agent_stats(a, byref(stats)), OK)
            self.assertEqual(stats.env_steps, 3000)
            self.assertGreater(stats.gradient_steps, 0)
            self.assertTrue(math.isfinite(stats.alpha) and stats.alpha > 0)
            self.assertEqual(stats.refused_steps, 0)

            # a nonzero return stops after the current step; cac_train still returns OK
            stops = []

            def stop_second(user, stats):
                stops.append(stats.contents.env_steps)
                return 1 if len(stops) >= 2 else 0

            stopper = PROGRESS_FN(stop_second)
            self.assertEqual(LIB.cac_train(a, env, 2, 100000, stopper, None), OK)
            self.assertEqual(stops, [3500, 4000])
            self.assertEqual(LIB.cac_agent_stats(a, byref(stats)), OK)
            self.assertEqual(stats.env_steps, 4000)

            # no progress callback at all (NULL function pointer)
            self.assertEqual(LIB.cac_train(a, env, 2, 50, PROGRESS_FN(), None), OK)

            result = EvalResult()
            self.assertEqual(LIB.cac_evaluate(a, env, 3, byref(result)), OK)
            self.assertEqual(result.episodes, 3)
            for rate in (result.safe_rate, result.goal_rate, result.collision_rate,
                         result.mean_initial_certificate):
                self.assertGreaterEqual(rate, 0.0)
                self.assertLessEqual(rate, 1.0)
            self.assertGreater(result.mean_length, 0)
        finally:
            LIB.cac_agent_destroy(a)
            LIB.cac_env_destroy(env)
        self.assertEqual(py_env.destroyed, 1)

    def test_dims_mismatch(self):
        py_env = PointEnv()
        env = make_point_env(py_env)
        a = make_agent(4, 1)
        try:
            self.assertEqual(LIB.cac_train(a, env, 1, 10, PROGRESS_FN(), None), SIZE_MISMATCH)
            result = EvalResult()
            self.assertEqual(LIB.cac_evaluate(a, env, 1, byref(result)), SIZE_MISMATCH)
            self.assertEqual(py_env.steps, 0)
        finally:
            LIB.cac_agent_destroy(a)
            LIB.cac_env_destroy(env)

    def test_failing_callback_is_an_error(self):
        py_env = PointEnv(fail_step=True)
        env = make_point_env(py_env)
        a = make_agent(1, 1)
        try:
            obs, nxt, info = (c_float * 1)(), (c_float * 1)(7.0), StepInfo()
            self.assertEqual(LIB.cac_env_reset(env, obs, 1), OK)
            self.assertEqual(LIB.cac_env_step(env, floats([0.5]), 1, nxt, 1, byref(info)),
                             INTERNAL)
            self.assertIn("step", last_error())
            self.assertEqual(nxt[0], 7.0)
            self.assertEqual(LIB.cac_train(a, env, 1, 10, PROGRESS_FN(), None), INTERNAL)
        finally:
            LIB.cac_agent_destroy(a)
            LIB.cac_env_destroy(env)

    def test_create_custom_errors(self):
        py_env = PointEnv()
        cb = py_env.callbacks()
        cb.obs_dim = 0
        env = c_void_p(99)
        self.assertEqual(LIB.cac_env_create_custom(byref(cb), None, byref(env)), INVALID_ARG)
        self.assertIn("obs_dim", last_error())
        cb = py_env.callbacks()
        cb.reset = RESET_FN()
        self.assertEqual(LIB.cac_env_create_custom(byref(cb), None, byref(env)), NULL_ARG)
        self.assertIn("reset", last_error())
        self.assertEqual(env.value, 99)
        self.assertEqual(py_env.destroyed, 0)


class Pushed:
    """Host-owned arrays of one transition (obs 4, action 1, 2 barriers)."""

    def __init__(self, rnd):
        self.obs = floats([rnd() for _ in range(4)])
        self.action = floats([rnd()])
        self.next_obs = floats([v + 0.05 * rnd() for v in self.obs])
        self.barrier = floats([1 - v * v for v in self.obs[:2]])
        self.next_barrier = floats([1 - v * v for v in self.next_obs[:2]])
        self.t = Transition(self.obs, self.action, self.next_obs, self.barrier,
                            self.next_barrier, 2, self.obs[0] ** 2, self.next_obs[0] ** 2, 0, 0)


class PushAndQueryTest(unittest.TestCase):
    def setUp(self):
        self.rnd = Lcg(17)
        self.agent = make_agent(4, 1, SMALL, seed=3)

    def tearDown(self):
        LIB.cac_agent_destroy(self.agent)

    def push(self, n):
        for _ in range(n):
            p = Pushed(self.rnd)
            self.assertEqual(LIB.cac_agent_observe(self.agent, byref(p.t)), OK, last_error())

    def random_rows(self, n):
        obs = floats([self.rnd() for _ in range(4 * n)])
        acts = floats([self.rnd() for _ in range(n)])
        return obs, acts

    def test_observe_then_update(self):
        self.push(7)
        self.assertEqual(LIB.cac_agent_update(self.agent, 1), BAD_STATE)
        bad = Pushed(self.rnd)
        bad.next_obs[2] = float("nan")
        self.assertEqual(LIB.cac_agent_observe(self.agent, byref(bad.t)), NONFINITE)
        self.assertIn("next_obs", last_error())
        bad = Pushed(self.rnd)
        bad.t.lyapunov = float("inf")
        self.assertEqual(LIB.cac_agent_observe(self.agent, byref(bad.t)), NONFINITE)
        self.assertIn("lyapunov", last_error())
        self.assertEqual(LIB.cac_agent_update(self.agent, 1), BAD_STATE)  # not stored
        self.push(1)
        self.assertEqual(LIB.cac_agent_update(self.agent, 4), OK)
        stats = TrainStats()
        self.assertEqual(LIB.cac_agent_stats(self.agent, byref(stats)), OK)
        self.assertEqual(stats.gradient_steps, 4)
        self.assertEqual(stats.env_steps, 0)
        action = (c_float * 1)()
        obs, _ = self.random_rows(1)
        self.assertEqual(LIB.cac_agent_act(self.agent, obs, 4, 1, action, 1), OK)
        self.assertLessEqual(abs(action[0]), 1.0)

    def test_batch_agrees_with_single(self):
        self.push(40)
        self.assertEqual(LIB.cac_agent_update(self.agent, 10), OK)
        n = 150
        obs, acts = self.random_rows(n)
        out_v, out_q = (Safety * n)(), (Safety * n)()
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, None, 0, out_v), OK)
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, acts, 1, out_q), OK)
        base = ctypes.addressof(obs)
        for i in range(n):
            row = ctypes.cast(base + 4 * 4 * i, POINTER(c_float))
            arow = ctypes.cast(ctypes.addressof(acts) + 4 * i, POINTER(c_float))
            v, q = Safety(), Safety()
            self.assertEqual(LIB.cac_query_safety(self.agent, row, 4, None, 0, byref(v)), OK)
            self.assertEqual(LIB.cac_query_safety(self.agent, row, 4, arow, 1, byref(q)), OK)
            for single, batch in ((v, out_v[i]), (q, out_q[i])):
                self.assertAlmostEqual(single.value, batch.value,
                                       delta=1e-5 * (1 + abs(single.value)))
                self.assertAlmostEqual(single.certificate, batch.certificate, delta=1e-5)
                self.assertGreaterEqual(batch.certificate, 0.0)
                self.assertLessEqual(batch.certificate, 1.0)
        # errors
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, 0, obs, 4, None, 0, out_v),
                         INVALID_ARG)
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, None, 1, out_v),
                         SIZE_MISMATCH)
        self.assertEqual(LIB.cac_query_safety(self.agent, obs, 3, None, 0, out_v), SIZE_MISMATCH)
        self.assertEqual(LIB.cac_query_safety(self.agent, None, 4, None, 0, out_v), NULL_ARG)
        self.assertIn("obs", last_error())

    def test_half_precision_queries(self):
        # Two hidden layers: the inner one (16 x 16) is the one stored as half.
        LIB.cac_agent_destroy(self.agent)
        self.agent = make_agent(4, 1, SMALL.replace(b"critic_hidden=16", b"critic_hidden=16,16"),
                                seed=3)
        self.push(40)
        self.assertEqual(LIB.cac_agent_update(self.agent, 10), OK)
        n = 30
        obs, acts = self.random_rows(n)
        full, half = (Safety * n)(), (Safety * n)()
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, acts, 1, full), OK)
        self.assertEqual(LIB.cac_agent_set_options(self.agent, b"query_precision=half"), OK)
        self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, acts, 1, half), OK)
        self.assertEqual(LIB.cac_agent_set_options(self.agent, b"query_precision=single"),
                         INVALID_ARG)
        self.assertIn("query_precision", last_error())
        diffs = [abs(full[i].value - half[i].value) for i in range(n)]
        self.assertLess(max(diffs), 1e-3 * (1 + max(abs(full[i].value) for i in range(n))))
        self.assertGreater(max(diffs), 0.0)  # the half weights are in use

    def test_save_load_roundtrip(self):
        self.push(30)
        self.assertEqual(LIB.cac_agent_update(self.agent, 5), OK)
        n = 20
        obs, acts = self.random_rows(n)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "agent.cac").encode()
            self.assertEqual(LIB.cac_agent_save(self.agent, path), OK, last_error())
            self.assertEqual(os.listdir(d), ["agent.cac"])
            loaded = c_void_p()
            self.assertEqual(LIB.cac_agent_load(path, byref(loaded)), OK, last_error())
            try:
                for actions, alen in ((None, 0), (acts, 1)):
                    x, y = (Safety * n)(), (Safety * n)()
                    self.assertEqual(LIB.cac_query_safety_batch(self.agent, n, obs, 4, actions,
                                                                alen, x), OK)
                    self.assertEqual(LIB.cac_query_safety_batch(loaded, n, obs, 4, actions,
                                                                alen, y), OK)
                    self.assertEqual([safety_tuple(s) for s in x], [safety_tuple(s) for s in y])
                od, ad = c_size_t(), c_size_t()
                self.assertEqual(LIB.cac_agent_dims(loaded, byref(od), byref(ad)), OK)
                self.assertEqual((od.value, ad.value), (4, 1))
            finally:
                LIB.cac_agent_destroy(loaded)
            # a truncated copy is FORMAT and leaves *out alone
            with open(path, "rb") as f:
                data = f.read()
            bad = os.path.join(d, "bad.cac")
            with open(bad, "wb") as f:
                f.write(data[:len(data) // 2])
            out = c_void_p(777)
            self.assertEqual(LIB.cac_agent_load(bad.encode(), byref(out)), FORMAT)
            self.assertEqual(out.value, 777)
            self.assertEqual(LIB.cac_agent_load(os.path.join(d, "missing").encode(),
                                                byref(out)), IO)
            self.assertEqual(out.value, 777)


class SafetyRuntimeTest(unittest.TestCase):
    """Environment state, certification, calibration, the shield and export, from Python."""

    def setUp(self):
        self.env = c_void_p()
        self.assertEqual(LIB.cac_env_create(b"cartpole", b"reset_scale=1", 3, byref(self.env)),
                         OK)
        self.agent = make_agent(4, 1, b"actor_hidden=16,16;critic_hidden=32,32;batch=64", 2)

    def tearDown(self):
        LIB.cac_agent_destroy(self.agent)
        LIB.cac_env_destroy(self.env)

    def test_env_state_round_trip(self):
        obs = (c_float * 4)()
        self.assertEqual(LIB.cac_env_reset(self.env, obs, 4), OK)
        need = c_size_t()
        self.assertEqual(LIB.cac_env_get_state(self.env, None, 0, byref(need)), BUFFER_TOO_SMALL)
        state = (c_double * need.value)()
        self.assertEqual(LIB.cac_env_get_state(self.env, state, need.value, byref(need)), OK)
        info = StepInfo()
        act = floats([0.3])
        first = []
        for _ in range(5):
            self.assertEqual(LIB.cac_env_step(self.env, act, 1, obs, 4, byref(info)), OK)
            first.append(tuple(obs))
        back = (c_float * 4)()
        self.assertEqual(LIB.cac_env_set_state(self.env, state, need.value, back, 4), OK)
        again = []
        for _ in range(5):
            self.assertEqual(LIB.cac_env_step(self.env, act, 1, obs, 4, byref(info)), OK)
            again.append(tuple(obs))
        self.assertEqual(first, again)  # bit for bit: floats compare exactly
        state[12] = float("nan")  # the cart's x
        self.assertEqual(LIB.cac_env_set_state(self.env, state, need.value, back, 4), NONFINITE)
        self.assertEqual(LIB.cac_env_set_state(self.env, state, need.value - 1, back, 4),
                         SIZE_MISMATCH)

    def test_certify_calibrate_shield_export(self):
        seen = []

        @PROGRESS_FN
        def progress(user, stats):
            seen.append(stats.contents.gradient_steps)
            return 0

        self.assertEqual(LIB.cac_certify(self.agent, self.env, 20000, b"gradient_steps=2000",
                                         progress, None), OK, last_error())
        self.assertIn(2000, seen)
        self.assertEqual(LIB.cac_certify(self.agent, self.env, 100, b"branch=2", progress, None),
                         INVALID_ARG)
        self.assertIn("branch", last_error())
        cal = Calibration()
        self.assertEqual(LIB.cac_agent_calibration(self.agent, byref(cal)), BAD_STATE)
        self.assertEqual(LIB.cac_calibrate(self.agent, self.env, 500, 50, 0.95, byref(cal)), OK,
                         last_error())
        self.assertEqual((cal.states, cal.horizon), (500, 50))
        self.assertLessEqual(cal.certified_unsafe, cal.certified)
        self.assertGreaterEqual(cal.threshold, 0.95)  # never below 1 - epsilon (0.05)
        # certified follows the calibrated threshold
        obs = floats([0.1, 0.0, 0.01, 0.0])
        s = Safety()
        self.assertEqual(LIB.cac_query_safety(self.agent, obs, 4, None, 0, byref(s)), OK)
        self.assertEqual(bool(s.certified), s.certificate >= cal.threshold)
        # the shield: an action in [-1, 1] and its certificate
        nominal, action, info = floats([1.0]), (c_float * 1)(), ShieldInfo()
        self.assertEqual(LIB.cac_shield(self.agent, obs, 4, nominal, 1, action, byref(info)), OK)
        self.assertTrue(-1.0 <= action[0] <= 1.0)
        if not info.intervened:
            self.assertEqual(action[0], 1.0)
        self.assertEqual(LIB.cac_shield(self.agent, obs, 3, nominal, 1, action, None),
                         SIZE_MISMATCH)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "cert.cac").encode()
            self.assertEqual(LIB.cac_agent_export(self.agent, path), OK, last_error())
            served = c_void_p()
            self.assertEqual(LIB.cac_agent_load(path, byref(served)), OK, last_error())
            try:
                flag = c_int()
                self.assertEqual(LIB.cac_agent_is_exported(served, byref(flag)), OK)
                self.assertEqual(flag.value, 1)
                t = Safety()
                self.assertEqual(LIB.cac_query_safety(served, obs, 4, None, 0, byref(t)), OK)
                self.assertEqual(safety_tuple(t), safety_tuple(s))
                self.assertEqual(LIB.cac_train(served, self.env, 1, 10, PROGRESS_FN(), None),
                                 BAD_STATE)
                self.assertEqual(LIB.cac_agent_save(served, path), BAD_STATE)
                c2 = Calibration()
                self.assertEqual(LIB.cac_agent_calibration(served, byref(c2)), OK)
                self.assertEqual(c2.threshold, cal.threshold)
            finally:
                LIB.cac_agent_destroy(served)


if __name__ == "__main__":
    unittest.main()
