"""The Python package `cac` (python/cac), used as a Python host would use it.

Run: CAC_LIBRARY=build/libcac.so PYTHONPATH=python python3 -m pytest -q tests/python/test_package.py
Needs numpy and pytest (Debian: python3-numpy, python3-pytest); a C compiler for the two
tests that build small programs against cac.h (skipped without one).
"""

import ctypes
import gc
import importlib.util
import math
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import cac
from c_sources import metrics_header
from cac import _lib

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
HEADER = os.path.join(REPO, "include", "cac", "cac.h")
CC = shutil.which("cc") or shutil.which("gcc")

CARTPOLE_OPTIONS = "actor_hidden=64,64;critic_hidden=64,64;obs_scale=1,1,10,1"
POINT_OPTIONS = ("actor_hidden=32,32;critic_hidden=32,32;batch=64;buffer=10000;warmup=500;"
                 "progress_every=500")
SMALL = "actor_hidden=16;critic_hidden=16;batch=8;buffer=100;warmup=0"


def header_text():
    with open(HEADER) as f:
        return f.read()


def strip_comments(text):
    return re.sub(r"//[^\n]*", "", re.sub(r"/\*.*?\*/", "", text, flags=re.S))


# ---- a host environment written in Python -------------------------------------------------


class Point:
    """A 1-D point that must stay in [-1, 1] (h = 1 - x^2) and reach 0 (l = x^2; the goal
    is |x| < 0.1)."""

    def __init__(self, fail_at=None, exc=ZeroDivisionError):
        self.x = 0.0
        self.steps = 0
        self.seeds = []
        self.fail_at = fail_at
        self.exc = exc

    def reset(self, seed):
        self.seeds.append(seed)
        self.x = (seed % 1000) / 1000.0 - 0.5
        return [self.x], 1.0 - self.x * self.x, self.x * self.x

    def step(self, action):
        self.steps += 1
        if self.fail_at is not None and self.steps >= self.fail_at:
            raise self.exc("the point's step failed on purpose")
        self.x += 0.1 * float(np.clip(action[0], -1.0, 1.0))
        return ([self.x], 1.0 - self.x * self.x, self.x * self.x, abs(self.x) > 1.0,
                abs(self.x) < 0.1)

    def get_state(self):
        return [self.x]

    def set_state(self, state):
        if abs(state[0]) > 1.0:
            return None  # outside the world: rejected
        self.x = float(state[0])
        return [self.x], 1.0 - self.x * self.x, self.x * self.x

    def env(self, with_state=False, max_steps=100, seed=0):
        if with_state:
            return cac.Env.custom(self.reset, self.step, 1, 1, 1, max_steps,
                                  get_state_fn=self.get_state, set_state_fn=self.set_state,
                                  state_size=1, seed=seed)
        return cac.Env.custom(self.reset, self.step, 1, 1, 1, max_steps, seed=seed)


# ---- shared trained agents (module scope: trained once) -----------------------------------


@pytest.fixture(scope="module")
def cartpole():
    """Stage 1 on cart-pole, seed 1, 20000 steps: (agent, final train stats)."""
    env = cac.Env("cartpole", seed=1)
    agent = cac.Agent(4, 1, CARTPOLE_OPTIONS, seed=1)
    stats = agent.train(env, 1, 20000, progress=False)
    env.close()
    yield agent, stats
    agent.close()


@pytest.fixture(scope="module")
def calibrated(cartpole, tmp_path_factory):
    """A copy of the cart-pole agent, certified and calibrated: (agent, calibration)."""
    path = str(tmp_path_factory.mktemp("cal") / "agent.cac")
    cartpole[0].save(path)
    agent = cac.Agent.load(path)
    assert agent.calibration is None
    with cac.Env("cartpole", "reset_scale=1", seed=3) as env:
        fit = agent.certify(env, 20000, "gradient_steps=2000", progress=False)
        cal = agent.calibrate(env, 500, 100, confidence=0.95)
    assert fit["gradient_steps"] == 2000 and math.isfinite(fit["critic_loss_safety"])
    yield agent, cal
    agent.close()


def cartpole_states(n, seed):
    """n states of the cart-pole track, inside the safe set."""
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1, 1, (n, 4)) * [2.0, 1.0, 0.15, 1.0]).astype(np.float32)


# ---- library, version, declarations -------------------------------------------------------


def test_version_matches_header_and_check():
    text = header_text()
    macro = {k: int(re.search(r"#define\s+CAC_VERSION_%s\s+(\d+)" % k, text).group(1))
             for k in ("MAJOR", "MINOR", "PATCH")}
    assert (_lib.HEADER_VERSION_MAJOR, _lib.HEADER_VERSION_MINOR) == (macro["MAJOR"],
                                                                      macro["MINOR"])
    assert cac.version_info == (macro["MAJOR"], macro["MINOR"], macro["PATCH"])
    assert cac.library_version == "%d.%d.%d" % cac.version_info
    assert cac.version_number == macro["MAJOR"] * 10000 + macro["MINOR"] * 100 + macro["PATCH"]
    cac.check_version(300)   # 0.3.0
    cac.check_version(399)   # 0.3.99: a later minor is compatible
    for bad, shown in ((100, "0.1.0"), (10200, "1.2.0")):
        with pytest.raises(cac.VersionMismatch, match=re.escape(shown)):
            cac.check_version(bad)
    assert issubclass(cac.VersionMismatch, ImportError)


def run_import(library):
    env = dict(os.environ, CAC_LIBRARY=library,
               PYTHONPATH=os.pathsep.join([os.path.join(REPO, "python"),
                                           os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-c", "import cac"], env=env, capture_output=True,
                          text=True, timeout=60)


def test_import_fails_clearly_without_a_library(tmp_path):
    missing = str(tmp_path / "libcac.so")
    r = run_import(missing)
    assert r.returncode != 0
    assert "LibraryNotFound" in r.stderr and missing in r.stderr


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_import_refuses_an_old_library(tmp_path):
    src = tmp_path / "old.c"
    src.write_text("int cac_version(void) { return 105; }\n")  # 0.1.5
    lib = tmp_path / "libcac.so"
    subprocess.run([CC, "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    r = run_import(str(lib))
    assert r.returncode != 0
    assert "VersionMismatch" in r.stderr and "0.1.5" in r.stderr and "x >= 3" in r.stderr


def test_library_search_order(monkeypatch):
    monkeypatch.setenv("CAC_LIBRARY", "/somewhere/libcac.so")
    assert _lib.candidate_paths() == ["/somewhere/libcac.so"]
    monkeypatch.delenv("CAC_LIBRARY")
    paths = _lib.candidate_paths()
    build = os.path.join(REPO, "build")
    from_repo = os.path.dirname(os.path.abspath(cac.__file__)) == os.path.join(REPO, "python",
                                                                                 "cac")
    if from_repo and os.path.exists(os.path.join(build, "libcac.so")):
        assert paths[0] == os.path.join(build, "libcac.so")
    # never an older numbered file before a newer one
    numbered = [p for p in paths if re.search(r"libcac\.so\.\d+\.\d+\.\d+$", p)]
    versions = [tuple(int(x) for x in p.rsplit(".so.", 1)[1].split(".")) for p in numbered]
    assert versions == sorted(versions, reverse=True)


def header_structs():
    """{name: [(field, base type, is pointer, is function pointer)]} from cac.h."""
    text = strip_comments(header_text())
    out = {}
    for name, body, end in re.findall(r"typedef struct (cac_\w+) \{(.*?)\} (\w+);", text, re.S):
        assert name == end
        fields = []
        for decl in (d.strip() for d in body.split(";")):
            if not decl:
                continue
            fn = re.search(r"\(\*\s*(\w+)\)", decl)
            if fn:
                fields.append((fn.group(1), None, False, True))
                continue
            m = re.match(r"(?:const\s+)?(\w+)\s+(.*)", decl, re.S)
            for d in m.group(2).split(","):
                fields.append((d.replace("*", "").strip(), m.group(1), "*" in d, False))
        out[name] = fields
    return out


C_TYPES = {"float": ctypes.c_float, "double": ctypes.c_double, "int": ctypes.c_int,
           "uint32_t": ctypes.c_uint32, "uint64_t": ctypes.c_uint64, "size_t": ctypes.c_size_t}


def test_struct_fields_mirror_header():
    structs = header_structs()
    assert set(structs) == set(_lib.STRUCTS)
    for name, fields in structs.items():
        mirror = _lib.STRUCTS[name]._fields_
        assert [f[0] for f in fields] == [m[0] for m in mirror], name
        for (field, base, pointer, fnptr), (_, ctype) in zip(fields, mirror):
            where = "%s.%s" % (name, field)
            if fnptr:
                assert issubclass(ctype, ctypes._CFuncPtr), where
            elif pointer:
                assert issubclass(ctype, ctypes._Pointer), where
                assert ctype._type_ is C_TYPES[base], where
            else:
                assert ctype is C_TYPES[base], where


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_struct_offsets_match_the_compiler(tmp_path):
    lines = []
    for name, cls in _lib.STRUCTS.items():
        lines.append('printf("%s sizeof %%zu\\n", sizeof(%s));' % (name, name))
        for field, _ in cls._fields_:
            lines.append('printf("%s %s %%zu\\n", offsetof(%s, %s));'
                         % (name, field, name, field))
    src = tmp_path / "layout.c"
    src.write_text("#include <stddef.h>\n#include <stdio.h>\n#include <cac/cac.h>\n"
                   "int main(void) {\n%s\nreturn 0;\n}\n" % "\n".join(lines))
    exe = tmp_path / "layout"
    subprocess.run([CC, "-std=c99", "-I", os.path.join(REPO, "include"), "-o", str(exe),
                    str(src)], check=True)
    want = {}
    for line in subprocess.run([str(exe)], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        struct, field, value = line.split()
        want[(struct, field)] = int(value)
    for name, cls in _lib.STRUCTS.items():
        assert ctypes.sizeof(cls) == want[(name, "sizeof")], name
        for field, _ in cls._fields_:
            assert getattr(cls, field).offset == want[(name, field)], (name, field)


def test_every_exported_function_is_declared():
    text = strip_comments(header_text())
    decls = re.findall(r"CAC_API\s+([^;(]*?)\s*\b(cac_\w+)\s*\(([^)]*)\)\s*;", text)
    assert len(decls) >= 30
    names = {name for _, name, _ in decls}
    assert names == set(_lib.SIGNATURES)
    for ret, name, params in decls:
        restype, argtypes = _lib.SIGNATURES[name]
        fn = getattr(_lib.LIB, name, None)
        if fn is None:  # a 0.2 library built before the function was added
            assert name in _lib.OPTIONAL, name
        else:
            assert fn.restype is restype and fn.argtypes == argtypes, name
        n = 0 if params.strip() == "void" else len(params.split(","))
        assert len(argtypes) == n, name
        ret = ret.strip()
        if ret == "void":
            assert restype is None, name
        elif ret.endswith("*"):
            assert restype is ctypes.c_char_p, name
        else:
            assert restype is ctypes.c_int, name  # int and cac_status


# ---- errors -------------------------------------------------------------------------------


def test_bad_option_key_is_invalid_argument_naming_it():
    with pytest.raises(cac.InvalidArgument) as e:
        cac.Agent(4, 1, "actor_hidden=16;bogus_key=1")
    err = e.value
    assert isinstance(err, cac.CacError) and isinstance(err, ValueError)
    assert err.status == 2 and err.status_name == "CAC_ERR_INVALID_ARG"
    assert "bogus_key" in str(err) and "bogus_key" in err.message
    assert err.function == "cac_agent_create"
    with pytest.raises(cac.InvalidArgument, match="force_mag"):
        cac.Env("cartpole", "force_mag=-1")
    with pytest.raises(cac.InvalidArgument):
        cac.Env("no_such_env")
    with pytest.raises(cac.InvalidArgument, match="gamma"):
        cac.Agent(4, 1, {"gamma": 1.5})


def test_wrong_length_and_nonfinite_inputs():
    with cac.Agent(4, 1, SMALL, seed=1) as agent:
        with pytest.raises(cac.SizeMismatch) as e:
            agent.act([0.0, 0.0, 0.0])
        assert e.value.status == 3 and e.value.status_name == "CAC_ERR_SIZE_MISMATCH"
        with pytest.raises(cac.SizeMismatch):
            agent.query_safety(np.zeros((5, 3)))
        with pytest.raises(cac.NonFinite) as e:
            agent.query_safety([0.0, float("nan"), 0.0, 0.0])
        assert e.value.status == 4 and "obs" in str(e.value)
        with pytest.raises(cac.NonFinite):
            agent.act([0.0, 0.0, math.inf, 0.0])
        with pytest.raises(cac.BadState):
            agent.update(1)  # an empty replay buffer
    with cac.Env("cartpole", seed=1) as env:
        with pytest.raises(cac.BadState, match="reset"):
            env.step([0.0])
        env.reset()
        with pytest.raises(cac.SizeMismatch):
            env.step([0.0, 0.0])
        with pytest.raises(cac.NonFinite):
            env.step([float("nan")])


def test_files_and_closed_handles(tmp_path):
    with pytest.raises(cac.IOFailure) as e:
        cac.Agent.load(tmp_path / "missing.cac")
    assert e.value.status == 6
    junk = tmp_path / "junk.cac"
    junk.write_bytes(b"not a cac file at all" * 10)
    with pytest.raises(cac.FormatError):
        cac.Agent.load(junk)
    agent = cac.Agent(4, 1, SMALL)
    agent.close()
    agent.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        agent.act([0, 0, 0, 0])
    env = cac.Env("cartpole")
    env.close()
    with pytest.raises(ValueError, match="closed"):
        env.reset()


# ---- environments -------------------------------------------------------------------------


def test_cartpole_reset_step_and_spaces():
    env = cac.Env("cartpole", seed=5)
    assert (env.obs_dim, env.act_dim) == (4, 1)
    assert env.observation_space.shape == (4,) and env.action_space.shape == (1,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    a = env.action_space.sample()
    assert a.shape == (1,) and a.dtype == np.float32 and -1 <= a[0] <= 1
    obs, info = env.reset()
    assert obs.shape == (4,) and obs.dtype == np.float32 and info == {}
    assert abs(obs[0]) <= 2.4
    out = env.step([0.0])
    assert len(out) == 5
    nxt, reward, terminated, truncated, info = out
    assert nxt.shape == (4,) and nxt.dtype == np.float32
    assert isinstance(reward, float) and reward == info["r2"]
    assert terminated is False and truncated is False
    assert set(info) == {"r1", "r2", "barrier", "lyapunov", "unsafe", "collided",
                         "goal_reached"}
    assert 0 < info["r1"] <= 1 and 0 < info["barrier"] <= 1 and info["lyapunov"] >= 0
    assert info["unsafe"] is False and info["collided"] is False
    # run an episode out: it ends by termination or by the 500-step limit
    steps = 1
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step([1.0])
        steps += 1
    assert steps <= 500 and (info["unsafe"] or truncated or info["goal_reached"])
    env.close()


def test_reset_seeds():
    env = cac.Env("cartpole", seed=7)
    first, _ = env.reset()
    second, _ = env.reset()
    assert not np.array_equal(first, second)  # the sequence goes on
    again, _ = env.reset(seed=7)  # starts the sequence of a fresh Env(seed=7)
    assert np.array_equal(again, first)
    assert env.seed == 7
    other, _ = cac.Env("cartpole", seed=8).reset()
    assert np.array_equal(env.reset(seed=8)[0], other)
    env.close()


def test_state_replay_and_describe():
    env = cac.Env("cartpole", "reset_scale=1", seed=3)
    obs, _ = env.reset()
    d = env.describe()
    assert d["env"] == "cartpole"
    assert d["state"]["x"] == pytest.approx(float(obs[0]), abs=1e-6)
    assert d["x_threshold"] == 2.4
    state = env.get_state()
    assert state.dtype == np.float64 and state.shape == (16,) and state[0] == 1  # kind tag
    first = [env.step([0.3])[0] for _ in range(10)]
    back = env.set_state(state)
    assert np.array_equal(back, obs)
    again = [env.step([0.3])[0] for _ in range(10)]
    assert all(np.array_equal(a, b) for a, b in zip(first, again))  # bit for bit
    bad = state.copy()
    bad[12] = float("nan")
    with pytest.raises(cac.NonFinite):
        env.set_state(bad)
    with pytest.raises(cac.SizeMismatch):
        env.set_state(state[:-1])
    env.close()


def test_auv_pool_describe():
    with cac.Env("auv_pool", {"start_corner": 2}, seed=5) as env:
        assert (env.obs_dim, env.act_dim) == (17, 1)
        obs, _ = env.reset()
        d = env.describe()
        assert d["env"] == "auv_pool" and len(d["obstacles"]) == 9
        assert obs[12] == pytest.approx(d["vehicle"]["x"] / 5, abs=1e-6)


def test_env_spec_and_the_agents_trained_env(tmp_path):
    """Env.spec names every option at its effective value; training records it in the agent,
    checkpoints and exports keep it."""
    with cac.Env("auv_pool", {"action_repeat": 4}, seed=5) as env, \
            cac.Env("auv_pool", "max_steps=500;action_repeat=4", seed=6) as same, \
            cac.Agent(17, 1, "actor_hidden=8;critic_hidden=8;warmup=20;batch=8", seed=1) as a:
        assert env.spec == same.spec and env.spec.startswith("auv_pool:")
        assert ";action_repeat=4;max_steps=500;" in env.spec
        assert a.trained_env == ""
        a.train(env, stage=1, steps=30, progress=False)
        assert a.trained_env == env.spec
        spec = same.spec
        a.save(str(tmp_path / "a.cac"))
        a.export(str(tmp_path / "e.cac"))
    for name in ("a.cac", "e.cac"):
        with cac.Agent.load(str(tmp_path / name)) as b:
            assert b.trained_env == spec
    assert cac.Env("cartpole", seed=1).spec.startswith("cartpole:max_steps=500;")


def test_custom_env_steps_seeds_and_state():
    p = Point()
    env = p.env(with_state=True)
    assert env.spec == "custom"
    assert env.describe() == {"env": "custom", "obs_dim": 1, "act_dim": 1, "n_barriers": 1,
                              "max_episode_steps": 100}
    obs, _ = env.reset()
    assert obs[0] == np.float32(p.x)
    obs2, reward, terminated, truncated, info = env.step([0.5])
    assert obs2[0] == pytest.approx(obs[0] + 0.05, abs=1e-6)
    assert info["barrier"] == pytest.approx(1 - p.x ** 2, abs=1e-6)
    assert info["lyapunov"] == pytest.approx(p.x ** 2, abs=1e-6)
    assert not terminated and not truncated and reward == info["r2"]
    # state round trip through the Python callbacks
    state = env.get_state()
    assert state.shape == (13,) and state[0] == 3  # 12 common values (kind 3: host), then x
    assert state[12] == p.x
    first = [env.step([0.2])[0] for _ in range(5)]
    assert env.set_state(state)[0] == np.float32(state[12])
    assert [env.step([0.2])[0] for _ in range(5)] == first
    with pytest.raises(cac.InvalidArgument):
        env.set_state(np.concatenate([state[:12], [3.0]]))  # set_state_fn returned None
    # a seeded reset repeats the episode seeds of a fresh environment with that seed
    env.reset(seed=11)
    env.reset()
    seeds = p.seeds[-2:]
    env.reset(seed=11)
    env.reset()
    assert p.seeds[-2:] == seeds
    q = Point()
    fresh = q.env(seed=11)
    fresh.reset()
    fresh.reset()
    assert q.seeds == seeds
    env.close()
    fresh.close()
    # no state callbacks: the library says BAD_STATE
    with Point().env() as plain:
        plain.reset()
        with pytest.raises(cac.BadState):
            plain.get_state()


def test_custom_env_callback_errors_are_raised_again():
    p = Point(fail_at=3)
    env = p.env()
    env.reset()
    env.step([0.1])
    env.step([0.1])
    with pytest.raises(ZeroDivisionError, match="on purpose") as e:
        env.step([0.1])
    assert any("cac_env_step" in n for n in getattr(e.value, "__notes__", ["cac_env_step"]))
    p.fail_at = None
    env.reset()  # still usable afterwards
    env.step([0.1])

    def bad_reset(seed):
        return [0.0, 1.0], 1.0, 0.0  # two values for a 1-D observation
    bad = cac.Env.custom(bad_reset, p.step, 1, 1, 1, 100)
    with pytest.raises(ValueError, match="reset_fn's obs has 2 values, expected 1"):
        bad.reset()
    bad.close()
    env.close()


def test_env_lifetime():
    # Dropping an Env or an Agent without close() frees it; callbacks stay valid until then.
    for _ in range(3):
        env = Point().env()
        env.reset()
        del env
        gc.collect()
    env = Point().env()
    with env:
        env.reset()
    env.__del__()  # after close: nothing happens
    assert "closed" in repr(env)


# ---- training a Python environment ---------------------------------------------------------


def test_train_point_env_with_callbacks():
    p = Point()
    env = p.env()
    agent = cac.Agent(1, 1, POINT_OPTIONS, seed=1)
    seen, calls = [], []

    def record(s):
        seen.append(s["env_steps"])
        calls.append((s.get("call_steps"), s.get("call_steps_total")))

    stats = agent.train(env, 1, 3000, progress=False, callback=record)
    assert seen == [500, 1000, 1500, 2000, 2500, 3000]
    if _lib.HAS_CALL_STATS:  # this call's own count, against what it was asked for
        assert calls == [(n, 3000) for n in seen]
    counters = ["check_backtracks", "check_rejected", "gate_tests", "gate_rejections"]
    assert list(agent.stats()) == _lib.STATS_FIELDS_01 + (counters if _lib.HAS_CALL_STATS else [])
    assert stats["env_steps"] == 3000 and stats["gradient_steps"] > 0
    assert stats["episodes"] > 0 and 0 <= stats["recent_safe_rate"] <= 1
    assert stats["refused_steps"] == 0 and p.steps == 3000
    with Point().env(seed=99) as evaluation:
        stage1 = agent.evaluate(evaluation, 10)
    assert stage1["episodes"] == 10 and stage1["safe_rate"] == 1.0
    agent.train(env, 2, 3000, progress=False)
    assert agent.stage == 2
    with Point().env(seed=99) as evaluation:
        result = agent.evaluate(evaluation, 10)
    assert result["safe_rate"] == 1.0 and result["goal_rate"] >= 0.8
    assert result["mean_return_navigation"] > stage1["mean_return_navigation"] / 2
    # the policy drives the point toward 0 from either side
    assert agent.act([-0.5])[0] > 0.1 and agent.act([0.5])[0] < -0.1
    assert agent.act(np.array([[-0.5], [0.5]])).shape == (2, 1)

    # a callback that returns True stops training after the step it saw
    start = agent.stats()["env_steps"]
    seen.clear()

    def stop_at_1500(s):
        seen.append(s["env_steps"] - start)
        return s["env_steps"] - start >= 1500

    agent.train(env, 2, 100000, progress=False, callback=stop_at_1500)
    assert seen == [500, 1000, 1500]
    assert agent.stats()["env_steps"] == start + 1500
    env.close()
    agent.close()


def test_training_is_deterministic():
    def run():
        with Point().env() as env, cac.Agent(1, 1, POINT_OPTIONS, seed=4) as agent:
            stats = agent.train(env, 1, 1500, progress=False)
            stats.pop("elapsed_seconds", None)  # wall time: the one figure that differs
            return stats, agent.act([0.3]).tolist(), agent.query_safety([0.3])
    assert run() == run()


def test_exceptions_in_callbacks_during_training():
    agent = cac.Agent(1, 1, POINT_OPTIONS, seed=2)
    # in the environment's step: the library fails, train raises the original exception
    p = Point(fail_at=700)
    env = p.env()
    with pytest.raises(ZeroDivisionError, match="on purpose"):
        agent.train(env, 1, 3000, progress=False)
    assert p.steps == 700
    env.close()
    # in the progress callback: training stops there and the exception is raised
    env = Point().env()
    start = agent.stats()["env_steps"]

    def boom(s):
        if s["env_steps"] - start >= 1000:
            raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        agent.train(env, 1, 5000, progress=False, callback=boom)
    assert agent.stats()["env_steps"] == start + 1000
    # Ctrl-C in a callback stops training cleanly too
    with pytest.raises(KeyboardInterrupt):
        agent.train(env, 1, 5000, progress=False,
                    callback=lambda s: (_ for _ in ()).throw(KeyboardInterrupt()))
    # and the agent trains on afterwards
    stats = agent.train(env, 1, 600, progress=False)
    assert stats["env_steps"] == start + 1000 + 500 + 600
    env.close()
    agent.close()


def test_wrong_env_dims_and_types():
    with cac.Agent(4, 1, SMALL) as agent, Point().env() as env:
        with pytest.raises(cac.SizeMismatch):
            agent.train(env, 1, 10, progress=False)
        with pytest.raises(TypeError):
            agent.evaluate("cartpole", 1)


def test_progress_output(capsys):
    with Point().env() as env, cac.Agent(1, 1, POINT_OPTIONS, seed=1) as agent:
        agent.train(env, 1, 1000, progress="plain")
        err = capsys.readouterr().err.strip().splitlines()
        assert err, "no progress lines"
        last = err[-1]
        assert last.startswith("train stage 1: 1000/1000 steps (100%)")
        for part in ("steps/s", "elapsed", "safe", "R1", "R2", "episodes"):
            assert part in last
        agent.train(env, 1, 500, progress=False)
        assert capsys.readouterr().err == ""
        if importlib.util.find_spec("tqdm") is None:
            return
        agent.train(env, 1, 500, progress=True)
        assert "train stage 1" in capsys.readouterr().err


def test_push_loop_observe_update():
    rng = np.random.default_rng(17)
    with cac.Agent(4, 1, SMALL, seed=3) as agent:
        def push():
            obs = rng.uniform(-1, 1, 4).astype(np.float32)
            nxt = obs + 0.05 * rng.uniform(-1, 1, 4)
            agent.observe(obs, rng.uniform(-1, 1, 1), nxt, 1 - obs[:2] ** 2, 1 - nxt[:2] ** 2,
                          obs[0] ** 2, nxt[0] ** 2, False)
        for _ in range(7):
            push()
        with pytest.raises(cac.BadState):
            agent.update(1)  # 7 < batch 8
        with pytest.raises(cac.NonFinite, match="lyapunov"):
            agent.observe([0.0] * 4, [0.0], [0.0] * 4, [1.0, 1.0], [1.0, 1.0], math.inf, 0.0,
                          False, truncated=True)
        push()
        agent.update(4)
        s = agent.stats()
        assert (s["gradient_steps"], s["env_steps"]) == (4, 0)
        assert abs(agent.act(rng.uniform(-1, 1, 4))[0]) <= 1


def test_stage_and_options():
    with cac.Agent(4, 1, SMALL) as agent:
        assert agent.stage == 1 and agent.exported is False
        agent.stage = 2
        assert agent.stage == 2
        with pytest.raises(cac.BadState):
            agent.stage = 1
        agent.set_options({"restrict": "none", "epsilon": 0.1})
        with pytest.raises(cac.InvalidArgument, match="critic_hidden"):
            agent.set_options("critic_hidden=8")
    with cac.Agent(4, 1, {"actor_hidden": (16, 16), "critic_hidden": [16],
                          "obs_scale": np.array([1, 1, 10, 1]), "stage2_fixed_alpha": True},
                   seed=1) as agent:
        assert agent.obs_dim == 4


# ---- cart-pole: training, queries and the safety runtime -----------------------------------


def test_cartpole_stage1_reaches_a_safe_rate(cartpole):
    agent, stats = cartpole
    assert stats["env_steps"] == 20000 and stats["refused_steps"] == 0
    with cac.Env("cartpole", seed=1001) as evaluation:
        result = agent.evaluate(evaluation, 20)
    assert result["episodes"] == 20
    # an untrained agent keeps none of these episodes safe
    assert result["safe_rate"] >= 0.6
    assert 0 <= result["mean_initial_certificate"] <= 1


def test_query_single_and_batch_agree(cartpole):
    agent = cartpole[0]
    obs = cartpole_states(300, 1)
    acts = np.random.default_rng(2).uniform(-1, 1, (300, 1)).astype(np.float32)
    for action in (None, acts):
        batch = agent.query_safety(obs, action)
        assert isinstance(batch, cac.SafetyBatch)
        assert batch.value.shape == (300,) and batch.certified.dtype == bool
        for i in range(len(obs)):
            single = agent.query_safety(obs[i], None if action is None else action[i])
            assert abs(single.value - batch.value[i]) <= 1e-4
            assert abs(single.certificate - batch.certificate[i]) <= 1e-6
            assert single.certified == batch.certified[i]
        assert np.all((batch.certificate >= 0) & (batch.certificate <= 1))
    # more rows than one library call takes: chunked, same answers as row blocks
    big = cartpole_states(cac.MAX_QUERY_ROWS + 37, 3)
    whole = agent.query_safety(big)
    tail = agent.query_safety(big[-37:])
    assert whole.value.shape == (len(big),)
    assert np.allclose(whole.value[-37:], tail.value, atol=1e-4)
    assert agent.query_safety(np.empty((0, 4))).value.shape == (0,)
    single = agent.query_safety(list(map(float, obs[0])))
    assert isinstance(single, cac.Safety) and isinstance(single.certified, bool)


def test_certify_and_calibrate(calibrated):
    agent, cal = calibrated
    assert (cal["states"], cal["horizon"], cal["confidence"]) == (500, 100, 0.95)
    assert cal["epsilon"] == pytest.approx(0.05)
    assert cal["threshold"] >= 1 - cal["epsilon"]
    assert cal["certified_unsafe"] <= cal["certified"] <= cal["states"]
    assert cal["unsafe"] <= cal["states"] and 0 <= cal["auroc"] <= 1
    assert agent.calibration == cal
    # certified now means certificate >= the calibrated threshold
    with cac.Env("cartpole", "reset_scale=1", seed=4) as env:
        rows = [env.reset()[0] for _ in range(200)]
    batch = agent.query_safety(np.array(rows))
    assert np.array_equal(batch.certified,
                          batch.certificate.astype(np.float64) >= cal["threshold"])
    assert batch.certified.any()


def test_shield(calibrated):
    agent = calibrated[0]
    rng = np.random.default_rng(5)
    intervened = 0
    for obs in cartpole_states(100, 6):
        for nominal in (-1.0, 1.0, float(rng.uniform(-1, 1)), 4.0):
            action, info = agent.shield(obs, [nominal])
            assert isinstance(info, cac.ShieldInfo)
            assert action.shape == (1,) and -1.0 <= action[0] <= 1.0
            assert 0 <= info.applied_certificate <= 1
            if not info.intervened:
                assert action[0] == np.float32(np.clip(nominal, -1, 1))
                assert info.applied_certificate == info.nominal_certificate
            intervened += info.intervened
    assert 0 < intervened < 400  # it both lets actions through and changes some


def test_export_load_answers_equal(calibrated, tmp_path):
    agent = calibrated[0]
    path = tmp_path / "cert.cac"
    agent.export(path)
    served = cac.Agent.load(str(path))
    assert served.exported is True and agent.exported is False
    assert (served.obs_dim, served.act_dim) == (4, 1)
    assert served.calibration == agent.calibration
    obs = cartpole_states(64, 7)
    acts = np.random.default_rng(8).uniform(-1, 1, (64, 1))
    for action in (None, acts):
        a, b = agent.query_safety(obs, action), served.query_safety(obs, action)
        assert all(np.array_equal(x, y) for x, y in zip(a, b))
    for row in obs[:16]:
        assert np.array_equal(agent.act(row), served.act(row))
        assert agent.query_safety(row) == served.query_safety(row)
        x, y = agent.shield(row, [0.9]), served.shield(row, [0.9])
        assert np.array_equal(x[0], y[0]) and x[1] == y[1]
    # serving only: every training call is BAD_STATE
    with cac.Env("cartpole", seed=1) as env:
        with pytest.raises(cac.BadState) as e:
            served.train(env, 1, 10, progress=False)
        assert e.value.status == 5 and e.value.status_name == "CAC_ERR_BAD_STATE"
        with pytest.raises(cac.BadState):
            served.certify(env, 100, progress=False)
    with pytest.raises(cac.BadState):
        served.save(tmp_path / "again.cac")
    served.close()


def test_checkpoint_round_trip(cartpole, tmp_path):
    agent = cartpole[0]
    path = tmp_path / "agent.cac"
    agent.save(path)
    assert os.listdir(tmp_path) == ["agent.cac"]
    with cac.Agent.load(path) as loaded:
        assert loaded.exported is False and loaded.stage == 1
        obs = cartpole_states(32, 9)
        assert all(np.array_equal(x, y) for x, y in zip(agent.query_safety(obs),
                                                        loaded.query_safety(obs)))
        assert np.array_equal(agent.act(obs), loaded.act(obs))


def test_queries_from_threads(cartpole):
    # The queries release the GIL and are reentrant: threads get the same answers.
    from concurrent.futures import ThreadPoolExecutor
    agent = cartpole[0]
    obs = cartpole_states(2000, 10)
    want = agent.query_safety(obs)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: agent.query_safety(obs), range(8)))
    for g in got:
        assert all(np.array_equal(x, y) for x, y in zip(g, want))


def test_train_writes_a_metrics_csv(tmp_path):
    """One row per progress call under the header train_cartpole --metrics writes."""
    path = tmp_path / "metrics.csv"
    with cac.Env("cartpole", seed=3) as env, \
            cac.Agent(4, 1, "actor_hidden=8;critic_hidden=8;warmup=100;batch=32", seed=3) as a:
        a.train(env, stage=1, steps=2000, progress=False, metrics=str(path))
        a.train(env, stage=1, steps=1000, progress=False, metrics=str(path))
    lines = path.read_text().splitlines()
    assert lines[0] == metrics_header()
    assert len(lines) == 1 + 3  # progress_every 1000: 2 rows, then 1 appended, one header
    assert [int(l.split(",")[1]) for l in lines[1:]] == [1000, 2000, 3000]
    assert all(len(l.split(",")) == len(lines[0].split(",")) for l in lines[1:])


def test_stats_count_the_gate_tests_and_keep_them_in_the_file(tmp_path):
    """agent.stats() reads the stage-2 gate's counters as the progress calls saw them, and a
    loaded agent has them."""
    if not _lib.HAS_CALL_STATS:
        pytest.skip("a library before 0.2 has no cac_agent_stats_sized")
    seen = []
    options = ("actor_hidden=8;critic_hidden=8;warmup=100;batch=32;stage2_gate=5;"
               "stage2_gate_every=500;progress_every=500")
    with cac.Env("cartpole", seed=4) as env, cac.Agent(4, 1, options, seed=4) as a:
        a.train(env, stage=1, steps=500, progress=False)
        a.train(env, stage=2, steps=1500, progress=False, callback=seen.append)
        got = a.stats()
        assert got["gate_tests"] == 3 == seen[-1]["gate_tests"]
        assert got["gate_rejections"] == seen[-1]["gate_rejections"] <= 3
        a.save(str(tmp_path / "a.cac"))
    with cac.Agent.load(str(tmp_path / "a.cac")) as b:  # the counters are saved, not losses
        kept = ("env_steps", "gradient_steps", "episodes", "gate_tests", "gate_rejections")
        assert {k: b.stats()[k] for k in kept} == {k: got[k] for k in kept}


def test_train_refuses_a_metrics_csv_of_other_columns(tmp_path):
    """Rows under an older version's header would be misread: refused, nothing trained."""
    path = tmp_path / "metrics.csv"
    # An older header, and this one without its newline (a row would be glued onto it).
    for old in ("stage,env_steps,gradient_steps\n1,1000,900\n", metrics_header()):
        path.write_text(old)
        with cac.Env("cartpole", seed=3) as env, \
                cac.Agent(4, 1, "actor_hidden=8;critic_hidden=8;warmup=100;batch=32", seed=3) as a:
            with pytest.raises(ValueError, match="other columns"):
                a.train(env, stage=1, steps=1000, progress=False, metrics=str(path))
            assert a.stats()["env_steps"] == 0
        assert path.read_text() == old
