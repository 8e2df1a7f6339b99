"""cac.Agent: training, evaluation, safety queries, certification, shield and export."""

import ctypes
import os
from collections import namedtuple

import numpy as np

from . import _lib
from ._util import PendingError, encode_options, f32, fptr, struct_dict, text_out
from .env import Env
from .errors import check, error_for
from .progress import Reporter

Safety = namedtuple("Safety", "value certificate certified")
Safety.__doc__ = """One safety answer: the critic's value, the certificate value / V_max in
[0, 1] and whether it is certified (>= 1 - epsilon, or the calibrated threshold)."""

SafetyBatch = namedtuple("SafetyBatch", "value certificate certified")
SafetyBatch.__doc__ = """Safety answers of a batch: float32 arrays value and certificate, a
bool array certified."""

ShieldInfo = namedtuple("ShieldInfo", "intervened nominal_certificate applied_certificate")
ShieldInfo.__doc__ = """What cac_shield did: intervened (bool: the action is not the
nominal one) and the certificates of the nominal and of the returned action."""

# cac_safety as a numpy record, so batch answers land in one array without copies.
_SAFETY_DTYPE = np.dtype([("value", np.float32), ("certificate", np.float32),
                          ("certified", np.int32)])
assert _SAFETY_DTYPE.itemsize == ctypes.sizeof(_lib.Safety)


# The fields a progress callback may read: a library without the 0.2 call fields passes
# a struct that ends before them.
_PROGRESS_FIELDS = ([name for name, _ in _lib.TrainStats._fields_] if _lib.HAS_CALL_STATS
                    else _lib.STATS_FIELDS_01)
# What Agent.stats() gives: the counters of an agent's life, saved with it; not the fields of
# a running call (elapsed_seconds, call_steps, call_steps_total), which are 0 outside one.
_CALL_FIELDS = ("elapsed_seconds", "call_steps", "call_steps_total")
_AGENT_FIELDS = [name for name in _PROGRESS_FIELDS if name not in _CALL_FIELDS]


def _stats_from(ptr):
    s = ptr.contents
    return {name: getattr(s, name) for name in _PROGRESS_FIELDS}


def _check_env(env):
    if not isinstance(env, Env):
        raise TypeError("env must be a cac.Env, not %s" % type(env).__name__)
    return env.handle


def _gradient_steps_option(options):
    """The gradient_steps a certify options text asks for, if it says (for the bar)."""
    if not options:
        return None
    for part in options.decode().split(";"):
        key, _, value = part.partition("=")
        if key.strip() == "gradient_steps":
            try:
                return int(value) or None
            except ValueError:
                return None
    return None


class Agent:
    """A Certificated Actor-Critic agent (cac_agent).

    Agent(obs_dim, act_dim, options, seed) makes a new one (options as in cac.h: a
    "key=value;..." text or a mapping); Agent.load(path) reads a checkpoint or an exported
    certificate file. Arrays go in as anything numpy converts (lists too) and come out as
    float32 numpy arrays.
    """

    def __init__(self, obs_dim, act_dim, options=None, seed=0):
        handle = ctypes.c_void_p()
        check(_lib.LIB.cac_agent_create(int(obs_dim), int(act_dim), encode_options(options),
                                        int(seed), ctypes.byref(handle)), "cac_agent_create")
        self._adopt(handle)

    def _adopt(self, handle):
        self._handle = handle
        self._destroy_fn = _lib.LIB.cac_agent_destroy  # for __del__ at interpreter shutdown
        self._pending = PendingError()
        od, ad = ctypes.c_size_t(), ctypes.c_size_t()
        check(_lib.LIB.cac_agent_dims(handle, ctypes.byref(od), ctypes.byref(ad)),
              "cac_agent_dims")
        self.obs_dim, self.act_dim = od.value, ad.value

    @classmethod
    def load(cls, path):
        """Reads a checkpoint (save) or an exported certificate file (export)."""
        handle = ctypes.c_void_p()
        check(_lib.LIB.cac_agent_load(os.fsencode(path), ctypes.byref(handle)),
              "cac_agent_load")
        self = cls.__new__(cls)
        try:
            self._adopt(handle)
        except BaseException:
            _lib.LIB.cac_agent_destroy(handle)
            raise
        return self

    @property
    def handle(self):
        """The cac_agent * (ctypes.c_void_p); ValueError once closed."""
        if self._handle is None:
            raise ValueError("operation on a closed cac.Agent")
        return self._handle

    def _finish(self, status, function, *envs):
        """Re-raises an exception of a Python callback (the agent's or an env's) if one
        happened during the call, else raises the status' CacError, if any."""
        err = None if status == _lib.OK else error_for(status, function)
        self._pending.reraise(function, err)
        for env in envs:
            env._pending.reraise(function, err)
        if err is not None:
            raise err

    # ---- files -------------------------------------------------------------------------

    def save(self, path):
        """Writes a checkpoint (weights, optimizer states, stage, options, calibration,
        trained_env)."""
        check(_lib.LIB.cac_agent_save(self.handle, os.fsencode(path)), "cac_agent_save")

    def export(self, path):
        """Writes the serving file: policy, safety critic, calibration and trained_env only."""
        check(_lib.LIB.cac_agent_export(self.handle, os.fsencode(path)), "cac_agent_export")

    @property
    def trained_env(self):
        """Env.spec of the environment of the last train() or certify() (cac_agent_trained_env),
        "" if none or a file of a library before 0.3; kept in checkpoints and exports."""
        return text_out(_lib.LIB.cac_agent_trained_env, self.handle, check,
                        "cac_agent_trained_env")

    @property
    def exported(self):
        """True if this agent was loaded from an exported file (serving only)."""
        flag = ctypes.c_int()
        check(_lib.LIB.cac_agent_is_exported(self.handle, ctypes.byref(flag)),
              "cac_agent_is_exported")
        return bool(flag.value)

    # ---- configuration -----------------------------------------------------------------

    @property
    def stage(self):
        """Training stage, 1 or 2 (setting 2 -> 1 raises BadState)."""
        stage = ctypes.c_int()
        check(_lib.LIB.cac_agent_get_stage(self.handle, ctypes.byref(stage)),
              "cac_agent_get_stage")
        return stage.value

    @stage.setter
    def stage(self, stage):
        check(_lib.LIB.cac_agent_set_stage(self.handle, int(stage)), "cac_agent_set_stage")

    def set_options(self, options):
        """Changes the options cac.h allows on a live agent (all or nothing)."""
        check(_lib.LIB.cac_agent_set_options(self.handle, encode_options(options)),
              "cac_agent_set_options")

    def stats(self):
        """Training counters and the latest losses as a dict: cac_train_stats without the
        fields of a running call (env_steps .. refused_steps, and from 0.3 the step check's
        and the stage-2 gate's counters, check_backtracks .. gate_rejections)."""
        out = _lib.TrainStats()
        if _lib.HAS_CALL_STATS:
            check(_lib.LIB.cac_agent_stats_sized(self.handle, ctypes.byref(out),
                                                 ctypes.sizeof(out)), "cac_agent_stats_sized")
        else:  # writes at most the struct of its own version, no longer than this one
            check(_lib.LIB.cac_agent_stats(self.handle, ctypes.byref(out)), "cac_agent_stats")
        return {name: getattr(out, name) for name in _AGENT_FIELDS}

    # ---- acting and queries ------------------------------------------------------------

    def act(self, obs, deterministic=True):
        """The policy's action at obs (act_dim float32); rows of a 2-D obs one by one."""
        h = self.handle
        o = f32(obs, name="obs")
        if o.ndim == 2:
            return np.stack([self.act(row, deterministic) for row in o]) if len(o) else \
                np.empty((0, self.act_dim), np.float32)
        action = np.empty(self.act_dim, dtype=np.float32)
        check(_lib.LIB.cac_agent_act(h, fptr(o), o.size, 1 if deterministic else 0,
                                     fptr(action), action.size), "cac_agent_act")
        return action

    def query_safety(self, obs, action=None):
        """V1(s) (action None) or Q1(s, a).

        obs 1-D: a Safety(value, certificate, certified) of Python numbers.
        obs 2-D (n x obs_dim, action None or n x act_dim): a SafetyBatch of arrays, through
        cac_query_safety_batch in chunks of CAC_MAX_QUERY_ROWS rows.
        """
        h = self.handle
        o = f32(obs, name="obs")
        a = None if action is None else f32(action, name="action")
        if o.ndim == 1:
            if a is not None and a.ndim != 1:
                raise ValueError("a 1-D obs takes a 1-D action, got shape %s" % (a.shape,))
            out = _lib.Safety()
            check(_lib.LIB.cac_query_safety(h, fptr(o), o.size,
                                            None if a is None else fptr(a),
                                            0 if a is None else a.size, ctypes.byref(out)),
                  "cac_query_safety")
            return Safety(float(out.value), float(out.certificate), bool(out.certified))
        if o.ndim != 2:
            raise ValueError("obs must be 1-D or 2-D, got shape %s" % (o.shape,))
        n, obs_len = o.shape
        if a is not None and (a.ndim != 2 or a.shape[0] != n):
            raise ValueError("a batch of %d observations takes an action array of %d rows, "
                             "got shape %s" % (n, n, a.shape))
        act_len = 0 if a is None else a.shape[1]
        out = np.zeros(n, dtype=_SAFETY_DTYPE)
        step = _lib.MAX_QUERY_ROWS
        for i in range(0, n, step):
            m = min(step, n - i)
            rows = o[i:i + m]
            acts = None if a is None else a[i:i + m]
            check(_lib.LIB.cac_query_safety_batch(
                h, m, fptr(rows), obs_len, None if acts is None else fptr(acts), act_len,
                ctypes.cast(out[i:].ctypes.data, ctypes.POINTER(_lib.Safety))),
                "cac_query_safety_batch")
        return SafetyBatch(out["value"].copy(), out["certificate"].copy(),
                           out["certified"] != 0)

    def shield(self, obs, nominal):
        """The action to apply at obs given the host's nominal action: (action, ShieldInfo).
        The nominal action itself when it is certified (clipped to [-1, 1])."""
        h = self.handle
        o = f32(obs, 1, "obs")
        n = f32(nominal, 1, "nominal")
        action = np.empty(self.act_dim, dtype=np.float32)
        info = _lib.ShieldInfo()
        check(_lib.LIB.cac_shield(h, fptr(o), o.size, fptr(n), n.size, fptr(action),
                                  ctypes.byref(info)), "cac_shield")
        return action, ShieldInfo(bool(info.intervened), float(info.nominal_certificate),
                                  float(info.applied_certificate))

    # ---- training ----------------------------------------------------------------------

    def _progress_fn(self, on_stats):
        """A PROGRESS_FN calling on_stats(dict); an exception (KeyboardInterrupt too)
        stops the call and is raised again by _finish."""
        pending = self._pending

        def trampoline(user, stats):
            try:
                return 1 if on_stats(_stats_from(stats)) else 0
            except BaseException as e:
                pending.capture(e)
                return 1

        return _lib.PROGRESS_FN(trampoline)

    def train(self, env, stage, steps, progress=True, callback=None, metrics=None):
        """Runs `stage` (1 or 2) for `steps` environment steps on env (cac_train).

        metrics: a path; each progress call appends a CSV row (stage and the stats fields,
        the columns of examples/train_cartpole --metrics), with a header when the file is new;
        a file with other columns (an older version's) raises ValueError before training.

        progress: True shows a tqdm bar (plain lines on stderr without tqdm), "plain"
        forces the lines, False is silent. callback(stats) is called every progress_every
        environment steps (an agent option, default 1000) and at the end with the stats
        dict (env_steps counts over the agent's life); a true return stops training after
        that step. Returns the last of those dicts: stats() with the recent_* figures of the
        last 100 episodes of this run.
        """
        h, e = self.handle, _check_env(env)
        start = self.stats()["env_steps"]
        sink = MetricsCsv(metrics, stage) if metrics else None  # may refuse the file
        bar = Reporter("train stage %d" % stage, int(steps), progress)
        last = {}

        def on_stats(s):
            last.clear()
            last.update(s)
            if sink:
                sink.write(s)
            bar.update(s.get("call_steps", s["env_steps"] - start), episodes=s["episodes"],
                       safe=s["recent_safe_rate"], R1=s["recent_return_safety"],
                       R2=s["recent_return_navigation"])
            return callback is not None and bool(callback(s))

        fn = self._progress_fn(on_stats)
        try:
            status = _lib.LIB.cac_train(h, e, int(stage), int(steps), fn, None)
        finally:
            bar.close()
            if sink:
                sink.close()
        self._finish(status, "cac_train", env)
        return last or self.stats()

    def evaluate(self, env, episodes):
        """Deterministic episodes on env: the cac_eval_result as a dict."""
        h, e = self.handle, _check_env(env)
        out = _lib.EvalResult()
        status = _lib.LIB.cac_evaluate(h, e, int(episodes), ctypes.byref(out))
        self._finish(status, "cac_evaluate", env)
        return struct_dict(out)

    def observe(self, obs, action, next_obs, barrier, next_barrier, lyapunov, next_lyapunov,
                terminated, truncated=False):
        """Stores one host transition (barriers: n_barriers values, fixed by the first)."""
        h = self.handle
        o, a, no = f32(obs, 1, "obs"), f32(action, 1, "action"), f32(next_obs, 1, "next_obs")
        b, nb = f32(barrier, 1, "barrier"), f32(next_barrier, 1, "next_barrier")
        if b.size != nb.size:
            raise ValueError("barrier and next_barrier differ in length (%d, %d)"
                             % (b.size, nb.size))
        t = _lib.Transition(fptr(o), fptr(a), fptr(no), fptr(b), fptr(nb), b.size,
                            float(lyapunov), float(next_lyapunov), 1 if terminated else 0,
                            1 if truncated else 0)
        check(_lib.LIB.cac_agent_observe(h, ctypes.byref(t)), "cac_agent_observe")

    def update(self, gradient_steps=1):
        """Gradient steps on the replay buffer (BadState while it holds fewer than batch)."""
        check(_lib.LIB.cac_agent_update(self.handle, int(gradient_steps)), "cac_agent_update")

    # ---- the safety runtime ------------------------------------------------------------

    def certify(self, env, steps, options=None, progress=True, callback=None):
        """Fits the safety critic to the deterministic policy (cac_certify) with `steps`
        environment steps of rollouts, then regression. Returns the last progress stats
        (env_steps, episodes = rollouts, gradient_steps, critic_loss_safety)."""
        h, e = self.handle, _check_env(env)
        opts = encode_options(options)
        bar = Reporter("certify: rollouts", int(steps), progress)
        last = {}

        def on_stats(s):
            if s["gradient_steps"] and bar.desc == "certify: rollouts":
                # the regression's first 1000 steps ran since that last rollout report
                bar.phase("certify: regression", _gradient_steps_option(opts),
                          continued=True)
            if s["gradient_steps"]:
                bar.update(s["gradient_steps"], loss=s["critic_loss_safety"])
            else:
                bar.update(s.get("call_steps", s["env_steps"]), rollouts=s["episodes"])
            last.clear()
            last.update(s)
            return callback is not None and bool(callback(s))

        fn = self._progress_fn(on_stats)
        try:
            status = _lib.LIB.cac_certify(h, e, int(steps), opts, fn, None)
        finally:
            bar.close()
        self._finish(status, "cac_certify", env)
        return {k: last[k] for k in ("env_steps", "episodes", "gradient_steps",
                                     "critic_loss_safety") if k in last}

    def calibrate(self, env, states, horizon, confidence=0.95):
        """Sets the certification threshold from Monte Carlo rollouts (cac_calibrate);
        returns the cac_calibration as a dict."""
        h, e = self.handle, _check_env(env)
        out = _lib.Calibration()
        status = _lib.LIB.cac_calibrate(h, e, int(states), int(horizon), float(confidence),
                                        ctypes.byref(out))
        self._finish(status, "cac_calibrate", env)
        return struct_dict(out)

    @property
    def calibration(self):
        """The last calibration as a dict, or None if the agent has none."""
        out = _lib.Calibration()
        status = _lib.LIB.cac_agent_calibration(self.handle, ctypes.byref(out))
        if status == _lib.BAD_STATE:
            return None
        check(status, "cac_agent_calibration")
        return struct_dict(out)

    # ---- lifetime ----------------------------------------------------------------------

    def close(self):
        """Frees the agent; further calls raise ValueError. Idempotent."""
        handle, self._handle = getattr(self, "_handle", None), None
        if handle is not None:
            self._destroy_fn(handle)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self):
        if self._handle is None:
            return "cac.Agent(closed)"
        return "cac.Agent(obs_dim=%d, act_dim=%d)" % (self.obs_dim, self.act_dim)



class MetricsCsv:
    """Appends one CSV row per progress call, the columns of train_cartpole --metrics
    (examples/example_util.h). Appending to a file with other columns is refused."""

    COLUMNS = ("env_steps", "gradient_steps", "episodes", "recent_safe_rate",
               "recent_return_safety", "recent_return_navigation", "critic_loss_safety",
               "critic_loss_navigation", "actor_loss", "alpha", "restrict_unconstrained",
               "restrict_projected", "restrict_fallback", "refused_steps", "elapsed_seconds",
               "check_backtracks", "check_rejected", "gate_tests", "gate_rejections")
    HEADER = "stage," + ",".join(COLUMNS)

    def __init__(self, path, stage):
        import os
        new = not os.path.exists(path) or os.path.getsize(path) == 0
        if not new:
            with open(path, encoding="ascii", errors="replace") as f:
                first = f.readline(len(self.HEADER) + 2)
            if first != self.HEADER + "\n":
                raise ValueError("metrics: %r has other columns than this version writes "
                                 "(an older one's?); move it away to start a new one" % path)
        self.stage = int(stage)
        self.file = open(path, "a", encoding="ascii")
        if new:
            self.file.write(self.HEADER + "\n")

    def write(self, stats):
        row = [str(self.stage)] + ["%.6g" % stats.get(c, 0) if isinstance(stats.get(c, 0), float)
                                   else str(stats.get(c, 0)) for c in self.COLUMNS]
        self.file.write(",".join(row) + "\n")
        self.file.flush()

    def close(self):
        self.file.close()
