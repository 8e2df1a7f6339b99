// The hot paths allocate nothing: this program replaces malloc and friends (the executable's
// definitions interpose on the C library's for the whole process, libcac included) and
// counts the calls made while an agent takes gradient steps and answers safety queries.
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cac/cac.h"

extern "C" {
void *__libc_malloc(size_t);
void *__libc_calloc(size_t, size_t);
void *__libc_realloc(void *, size_t);
void *__libc_memalign(size_t, size_t);
void __libc_free(void *);
}

static std::atomic<long> g_calls{0};
static std::atomic<bool> g_counting{false};

static inline void note() {
    if (g_counting.load(std::memory_order_relaxed)) g_calls.fetch_add(1);
}

extern "C" {
void *malloc(size_t n) {
    note();
    return __libc_malloc(n);
}
void *calloc(size_t a, size_t b) {
    note();
    return __libc_calloc(a, b);
}
void *realloc(void *p, size_t n) {
    note();
    return __libc_realloc(p, n);
}
void *memalign(size_t a, size_t n) {
    note();
    return __libc_memalign(a, n);
}
void *aligned_alloc(size_t a, size_t n) {
    note();
    return __libc_memalign(a, n);
}
int posix_memalign(void **out, size_t a, size_t n) {
    note();
    *out = __libc_memalign(a, n);
    return *out ? 0 : 12;
}
void free(void *p) {
    __libc_free(p);
}
}

static int failures = 0, passes = 0;

static void expect_no_alloc(const char *what, long calls) {
    if (calls == 0) {
        ++passes;
    } else {
        ++failures;
        std::printf("FAIL: %s made %ld allocation calls\n", what, calls);
    }
}

template <class F>
static long count(F &&f) {
    g_calls = 0;
    g_counting = true;
    f();
    g_counting = false;
    return g_calls.load();
}

int main() {
    struct Shape {
        const char *name;
        size_t obs;
        const char *options;
    } shapes[] = {
        {"auv 3x256", 17,
         "critic_hidden=256,256,256;actor_hidden=256,256;batch=64;buffer=512;warmup=0"},
        {"auv 3x256 float", 17,
         "critic_hidden=256,256,256;actor_hidden=256,256;batch=64;buffer=512;warmup=0;"
         "query_precision=float"},
        {"cartpole 2x64", 4,
         "critic_hidden=64,64;actor_hidden=64,64;batch=32;buffer=512;warmup=0;obs_scale=1,1,10,1"},
        {"two threads", 5,
         "critic_hidden=32;actor_hidden=32;batch=16;buffer=512;warmup=0;threads=2"},
    };
    for (const Shape &s : shapes) {
        cac_agent *agent = nullptr;
        if (cac_agent_create(s.obs, 1, s.options, 1, &agent) != CAC_OK) {
            std::printf("FAIL: create %s: %s\n", s.name, cac_last_error());
            return 1;
        }
        std::vector<float> obs(s.obs), next(s.obs);
        float act = 0.3f, h[2] = {0.5f, 0.4f}, h2[2] = {0.45f, -0.1f};
        for (int i = 0; i < 200; ++i) {
            for (size_t k = 0; k < s.obs; ++k) obs[k] = float((i * 7 + k) % 11) / 11.0f - 0.5f;
            next = obs;
            next[0] += 0.01f;
            cac_transition t = {obs.data(), &act, next.data(), h,           h2,
                                2,          1.0f, 0.9f,        i % 17 == 0, 0};
            cac_agent_observe(agent, &t);
        }
        cac_agent_update(agent, 2);  // first steps may touch lazily mapped memory only
        for (int stage = 1; stage <= 2; ++stage) {
            cac_agent_set_stage(agent, stage);
            cac_agent_update(agent, 1);
            char what[96];
            std::snprintf(what, sizeof what, "%s: stage-%d gradient steps", s.name, stage);
            expect_no_alloc(what, count([&] { cac_agent_update(agent, 5); }));
        }
        cac_safety out[64];
        std::vector<float> rows(64 * s.obs, 0.1f), acts(64, 0.2f);
        char what[96];
        std::snprintf(what, sizeof what, "%s: single queries", s.name);
        expect_no_alloc(what, count([&] {
                            cac_query_safety(agent, obs.data(), s.obs, nullptr, 0, &out[0]);
                            cac_query_safety(agent, obs.data(), s.obs, &act, 1, &out[0]);
                        }));
        std::snprintf(what, sizeof what, "%s: batched queries", s.name);
        expect_no_alloc(what, count([&] {
                            cac_query_safety_batch(agent, 64, rows.data(), s.obs, acts.data(), 1,
                                                   out);
                            cac_query_safety_batch(agent, 64, rows.data(), s.obs, nullptr, 0, out);
                        }));
        std::snprintf(what, sizeof what, "%s: acting", s.name);
        float a;
        expect_no_alloc(what, count([&] { cac_agent_act(agent, obs.data(), s.obs, 0, &a, 1); }));
        cac_agent_destroy(agent);
    }
    // cac_train's loop between two progress reports: environment steps, transitions stored,
    // gradient steps and one test of the stage-2 gate (up to 50 cart-pole episodes of the policy,
    // the training episode saved and restored around them). The replay storage grows as it
    // fills, so the buffer is full before the window opens. Every way of putting an actor back:
    // with the temperature as training left it, with it put back too, and with new starts
    // drawn after the test and the stage-1 actor measured on them. That comparison runs when
    // the accepted actor is not stage 1's and fails some of the 50 episodes, as it does on this
    // seed: the window is held to exactly two tests, so that it is known to be measured. The
    // halvings of stage2_gate_backtracks, on shorter episodes that the accepted actor keeps
    // safe and a fast stage-2 actor: one that passes at half the step (two tests), and one
    // whose four halvings all fail (five).
    struct GateMode {
        const char *options;
        uint64_t window_tests;
        const char *env_options;
        int window_rejections;  // -1: not held
    };
    const GateMode gate_modes[] = {
        {"stage2_gate_temperature=keep", 1, nullptr, -1},
        {"stage2_gate_temperature=restore", 1, nullptr, -1},
        {"stage2_gate_floor=stage1;stage2_gate_redraw=1", 2, nullptr, -1},
        {"stage2_gate_backtracks=4;lr_actor_stage2=0.01", 2, "max_steps=50;reset_scale=0.05", 1},
        {"stage2_gate_backtracks=4;lr_actor_stage2=0.05", 5, "max_steps=50;reset_scale=0.05", 5}};
    for (const GateMode &gate_mode : gate_modes) {
        const char *mode = gate_mode.options;
        const uint64_t window_tests = gate_mode.window_tests;
        cac_agent *agent = nullptr;
        cac_env *env = nullptr;
        const std::string options =
            std::string(
                "critic_hidden=32;actor_hidden=32;batch=16;buffer=256;warmup=100;"
                "stage2_gate=50;stage2_gate_every=1000;progress_every=1000;") +
            mode;
        if (cac_agent_create(4, 1, options.c_str(), 1, &agent) != CAC_OK ||
            cac_env_create("cartpole", gate_mode.env_options, 3, &env) != CAC_OK) {
            std::printf("FAIL: create the training run: %s\n", cac_last_error());
            return 1;
        }
        struct Window {
            int reports = 0;
            long calls = -1;
            uint64_t tests[2] = {0, 0}, rejections[2] = {0, 0};
        } w;
        auto on_progress = [](void *user, const cac_train_stats *st) {
            Window &p = *static_cast<Window *>(user);
            if (++p.reports == 1) {
                p.tests[0] = st->gate_tests;
                p.rejections[0] = st->gate_rejections;
                g_calls = 0;
                g_counting = true;
            } else if (p.reports == 2) {
                g_counting = false;
                p.calls = g_calls.load();
                p.tests[1] = st->gate_tests;
                p.rejections[1] = st->gate_rejections;
            }
            return 0;
        };
        cac_train(agent, env, 1, 500, nullptr, nullptr);
        if (cac_train(agent, env, 2, 3000, on_progress, &w) != CAC_OK || w.calls < 0) {
            std::printf("FAIL: the training run: %s\n", cac_last_error());
            ++failures;
        } else {
            const std::string what =
                std::string("cartpole: 1000 training steps and a stage-2 gate test, ") + mode;
            expect_no_alloc(what.c_str(), w.calls);
            const uint64_t held = w.tests[1] - w.tests[0];
            if (held != window_tests) {
                ++failures;
                std::printf("FAIL: the window held %llu gate tests, not %llu\n",
                            (unsigned long long)held, (unsigned long long)window_tests);
            }
            const uint64_t failed = w.rejections[1] - w.rejections[0];
            if (gate_mode.window_rejections >= 0 &&
                failed != uint64_t(gate_mode.window_rejections)) {
                ++failures;
                std::printf("FAIL: the window held %llu gate rejections, not %d\n",
                            (unsigned long long)failed, gate_mode.window_rejections);
            }
        }
        cac_env_destroy(env);
        cac_agent_destroy(agent);
    }

    // Environment steps: cart-pole, and auv_pool's PD step, FCL contact test and 9-beam scan.
    // FCL's box-box test builds a std::vector of contact points whenever two boxes touch,
    // whatever the request asks for; contact ends the episode, so that is once per episode,
    // and the test holds it to that one step and to a handful of calls.
    for (const char *name : {"cartpole", "auv_pool"}) {
        cac_env *env = nullptr;
        if (cac_env_create(name, nullptr, 3, &env) != CAC_OK) {
            std::printf("FAIL: create %s: %s\n", name, cac_last_error());
            return 1;
        }
        size_t od = 0, ad = 0;
        cac_env_dims(env, &od, &ad);
        std::vector<float> obs(od);
        float a = 0.4f;
        cac_step_info info{};
        long free_steps = 0, free_calls = 0, contact_steps = 0, contact_calls = 0;
        for (int e = 0; e < 4; ++e) {
            cac_env_reset(env, obs.data(), od);
            do {
                const long calls = count([&] { cac_env_step(env, &a, 1, obs.data(), od, &info); });
                if (info.collided) {
                    ++contact_steps;
                    contact_calls = std::max(contact_calls, calls);
                } else {
                    ++free_steps;
                    free_calls += calls;
                }
            } while (!info.terminated && !info.truncated);
        }
        char what[128];
        std::snprintf(what, sizeof what, "%s: %ld environment steps without contact", name,
                      free_steps);
        expect_no_alloc(what, free_calls);
        if (contact_calls > 4) {
            ++failures;
            std::printf("FAIL: %s: a contact step made %ld allocation calls\n", name,
                        contact_calls);
        } else {
            ++passes;
        }
        if (std::string(name) == "auv_pool" && contact_steps == 0) {
            ++failures;
            std::printf("FAIL: auv_pool: no episode ended in contact; the test saw none\n");
        }
        cac_env_destroy(env);
    }

    // The counter itself must see allocations, or the test proves nothing.
    const long seen = count([] {
        void *p = std::malloc(100);
        std::free(p);
    });
    if (seen == 1)
        ++passes;
    else {
        ++failures;
        std::printf("FAIL: the counter saw %ld calls for one malloc\n", seen);
    }
    std::printf("%d passed, %d failed\n", passes, failures);
    return failures ? 1 : 0;
}
