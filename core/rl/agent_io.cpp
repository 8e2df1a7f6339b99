// Serialization of the whole agent: options, stage, RNG, every network with its target and
// Adam moments, the temperature, counters and the filled part of the replay buffer, so a
// loaded agent answers queries exactly as the saved one and resumes training bit-exactly.
#include <cmath>
#include <cstring>

#include "core/common/error.h"
#include "core/common/finite.h"
#include "core/common/serialize.h"
#include "core/rl/agent.h"
#include "core/rl/agent_options.h"

namespace cac {
namespace {

void write_adam(ByteWriter &w, const Adam &a) {
    w.u64(a.steps());
    w.vec(a.m());
    w.vec(a.v());
}

// FORMAT naming `what` unless the n values read are all finite: a file's numbers must be ones
// an agent could have made (a NaN weight answers a NaN certificate, which a host's
// `cert < threshold` lets through).
void require_finite_read(const float *x, size_t n, const char *what) {
    if (!all_finite(x, n))
        fail(CAC_ERR_FORMAT, std::string("checkpoint: ") + what + " holds NaN or Inf");
}

template <class V>
void require_finite_read(const V &v, const char *what) {
    require_finite_read(v.data(), v.size(), what);
}

void read_adam(ByteReader &r, Adam &a, const char *what) {
    a.set_steps(r.u64());
    r.vec_into(a.m(), a.size(), what);
    r.vec_into(a.v(), a.size(), what);
    // NaN moments would make every later step, and so the certificate, NaN.
    require_finite_read(a.m(), what);
    require_finite_read(a.v(), what);
}

void write_calibration(ByteWriter &w, const Calibration &c) {
    w.pod(uint8_t(c.present ? 1 : 0));
    for (uint32_t v : {c.states, c.horizon, c.unsafe, c.certified, c.certified_unsafe}) w.pod(v);
    for (double v : {c.confidence, c.threshold, c.risk_bound, c.auroc, c.epsilon}) w.pod(v);
}

Calibration read_calibration(ByteReader &r) {
    Calibration c;
    const uint8_t present = r.pod<uint8_t>();
    if (present > 1) fail(CAC_ERR_FORMAT, "checkpoint: bad calibration flag");
    c.present = present == 1;
    for (uint32_t *v : {&c.states, &c.horizon, &c.unsafe, &c.certified, &c.certified_unsafe})
        *v = r.pod<uint32_t>();
    for (double *v : {&c.confidence, &c.threshold, &c.risk_bound, &c.auroc, &c.epsilon})
        *v = r.pod<double>();
    // A threshold decides what `certified` means: it must be a number a certificate can be
    // compared with, never NaN (which would certify nothing while looking calibrated).
    const bool sane = std::isfinite(c.threshold) && c.threshold >= 0.0 && c.threshold <= 2.0 &&
                      std::isfinite(c.confidence) && std::isfinite(c.risk_bound) &&
                      std::isfinite(c.auroc) && std::isfinite(c.epsilon) &&
                      c.certified <= c.states && c.certified_unsafe <= c.certified &&
                      c.unsafe <= c.states;
    if (c.present && !sane) fail(CAC_ERR_FORMAT, "checkpoint: bad calibration values");
    return c;
}

// Reads stored options into a config, as the file's options (FORMAT if they do not parse).
// The options a file of format `version` stores, with the keys younger than the file set to
// what they meant when it was written (the option table's `before`): a run resumes as it ran.
AgentConfig stored_config(const std::string &options, uint64_t obs_dim, uint64_t act_dim,
                          uint32_t version) {
    // A NUL would end the text early for the parser, which would then load defaults silently.
    if (options.find('\0') != std::string::npos)
        fail(CAC_ERR_FORMAT, "checkpoint: the stored options hold a NUL byte");
    try {
        return parse_agent_config(migrate_agent_options(options, version).c_str(), int(obs_dim),
                                  int(act_dim));
    } catch (const Error &e) {
        fail(CAC_ERR_FORMAT, std::string("checkpoint: stored options are invalid: ") + e.what());
    }
}

// An all-zero xoshiro state never leaves zero: the normal draws would loop forever.
void require_rng_state(const uint64_t s[4]) {
    if ((s[0] | s[1] | s[2] | s[3]) == 0)
        fail(CAC_ERR_FORMAT, "checkpoint: the random generator's state is all zero");
}

// The environment spec of a version-5 file: text without NUL bytes (Episode::spec).
std::string read_env_spec(ByteReader &r) {
    std::string spec = r.str(kMaxOptionsBytes);
    if (spec.find('\0') != std::string::npos)
        fail(CAC_ERR_FORMAT, "checkpoint: the stored environment holds a NUL byte");
    return spec;
}

void check_dims_read(uint64_t obs_dim, uint64_t act_dim) {
    if (obs_dim == 0 || obs_dim > CAC_MAX_OBS_DIM || act_dim == 0 || act_dim > CAC_MAX_ACT_DIM)
        fail(CAC_ERR_FORMAT, "checkpoint: bad dimensions");
}

}  // namespace

// Both kinds of file start alike: dimensions, options, then what read_policy reads.
void Agent::write_head(ByteWriter &w) const {
    w.u64(uint64_t(obs_dim_));
    w.u64(uint64_t(act_dim_));
    w.str(config_.canonical);
    w.u64(uint64_t(stage_));
    w.raw(rng_.state(), 4 * sizeof(uint64_t));
    w.vec(actor_params_);
}

void Agent::read_policy(ByteReader &r) {
    const uint64_t stage = r.u64();
    if (stage != 1 && stage != 2) fail(CAC_ERR_FORMAT, "checkpoint: bad stage");
    stage_ = int(stage);
    uint64_t s[4];
    r.raw(s, sizeof s);
    require_rng_state(s);
    rng_.set_state(s);
    r.vec_into(actor_params_, actor_params_.size(), "actor");
    require_finite_read(actor_params_, "the actor");
}

void Agent::save(std::vector<uint8_t> &out) const {
    if (serving_)
        fail(CAC_ERR_BAD_STATE,
             "agent: loaded from an exported certificate file, it has no "
             "training state to save (cac_agent_export writes it again)");
    std::vector<uint8_t> payload;
    ByteWriter w(payload);
    write_head(w);
    write_adam(w, actor_adam_);
    write_adam(w, actor_adam2_);
    w.u64(stage2_steps_);
    w.pod(log_alpha_);
    write_adam(w, alpha_adam_);
    const int families = config_.tradeoff ? 1 : 2;
    for (int f = 0; f < families; ++f)
        for (int k = 0; k < 2; ++k) {
            w.vec(critic_[f].params[k]);
            w.vec(critic_[f].target[k]);
            write_adam(w, critic_[f].adam[k]);
        }
    w.pod(counters_);
    const size_t n = buffer_.size();
    w.u64(n);
    w.u64(buffer_.next_slot());
    w.u64(uint64_t(buffer_.n_barriers()));
    ReplayBuffer &b = const_cast<ReplayBuffer &>(buffer_);  // for_each_array only reads here
    const size_t rows[] = {size_t(obs_dim_),
                           size_t(act_dim_),
                           size_t(obs_dim_),
                           size_t(buffer_.n_barriers()),
                           size_t(buffer_.n_barriers()),
                           1,
                           1};
    int a = 0;
    b.for_each_array([&](Floats &v) {
        w.u64(n * rows[a]);
        w.raw(v.data(), n * rows[a] * sizeof(float));
        ++a;
    });
    w.u64(n);
    w.raw(b.done_flags().data(), n);
    write_calibration(w, calibration_);
    // Version 3: the stage-2 step check's reference policy and its counters.
    w.u64(actor_stage1_.empty() ? 0 : 1);
    if (!actor_stage1_.empty()) w.vec(actor_stage1_);
    w.pod(check_counters_);
    // Version 4: the stage-2 gate's counters; version 5: the environment trained in.
    w.pod(gate_counters_);
    w.str(trained_env_);
    // restrict_critic=frozen (a key older writers never wrote): the frozen safety twins.
    if (config_.restrict_critic == RestrictCritic::Frozen) {
        w.u64(frozen_q1_.present() ? 1 : 0);
        if (frozen_q1_.present())
            for (int k = 0; k < 2; ++k) w.vec(frozen_q1_.params[k]);
    }
    wrap_file(kFileKindAgent, payload, out);
}

void Agent::read_frozen_critic(ByteReader &r) {
    const uint64_t has = r.u64();
    if (has > 1 || (has == 1) != (stage_ == 2))
        fail(CAC_ERR_FORMAT, "checkpoint: the frozen safety critic does not match the stage");
    if (!has) return;
    FrozenCritic f;
    for (int k = 0; k < 2; ++k) {
        r.vec_into(f.params[k], critic_[0].params[k].size(), "frozen safety critic");
        require_finite_read(f.params[k], "the frozen safety critic");
    }
    transpose_frozen(f);
    adopt_frozen_critic(true, f);
}

std::unique_ptr<Agent> Agent::load(const uint8_t *data, size_t size, uint32_t version) {
    ByteReader r(data, size);
    const uint64_t obs_dim = r.u64(), act_dim = r.u64();
    check_dims_read(obs_dim, act_dim);
    std::string options = r.str(kMaxOptionsBytes);
    const AgentConfig config = stored_config(options, obs_dim, act_dim, version);
    auto agent = std::make_unique<Agent>(int(obs_dim), int(act_dim), config, 0);
    Agent &g = *agent;
    g.read_policy(r);
    read_adam(r, g.actor_adam_, "actor optimizer");
    read_adam(r, g.actor_adam2_, "stage-2 actor optimizer");
    g.stage2_steps_ = r.u64();
    g.log_alpha_ = r.pod<float>();
    if (!std::isfinite(g.log_alpha_))
        fail(CAC_ERR_FORMAT, "checkpoint: the entropy temperature is NaN or Inf");
    read_adam(r, g.alpha_adam_, "temperature optimizer");
    const int families = config.tradeoff ? 1 : 2;
    for (int f = 0; f < families; ++f)
        for (int k = 0; k < 2; ++k) {
            TwinCritic &c = g.critic_[f];
            r.vec_into(c.params[k], c.params[k].size(), "critic");
            require_finite_read(c.params[k], "a critic");
            c.transposed_fresh[k] = false;
            r.vec_into(c.target[k], c.target[k].size(), "target critic");
            require_finite_read(c.target[k], "a target critic");
            read_adam(r, c.adam[k], "critic optimizer");
        }
    g.counters_ = r.pod<AgentCounters>();
    const uint64_t n = r.u64(), next = r.u64(), nb = r.u64();
    ReplayBuffer &b = g.buffer_;
    if (n > b.capacity() || next >= b.capacity() || nb > 1024 || (n < b.capacity() && next != n))
        fail(CAC_ERR_FORMAT, "checkpoint: bad replay buffer position");
    if (nb) b.set_barriers(int(nb));
    // Storage for n transitions only once the file is seen to hold them: a short file that
    // claims a full buffer must not commit its memory first.
    if (uint64_t(r.remaining()) /
            ReplayBuffer::bytes_per_transition(int(obs_dim), int(act_dim), int(nb)) <
        n)
        fail(CAC_ERR_FORMAT, "checkpoint: the replay buffer is larger than the file");
    b.reserve_rows(size_t(n));
    const size_t rows[] = {
        size_t(obs_dim), size_t(act_dim), size_t(obs_dim), size_t(nb), size_t(nb), 1, 1};
    int a = 0;
    b.for_each_array([&](Floats &v) {
        r.prefix_into(v, size_t(n) * rows[a], "replay buffer");
        require_finite_read(v.data(), size_t(n) * rows[a], "the replay buffer");
        ++a;
    });
    r.prefix_into(b.done_flags(), size_t(n), "replay buffer");
    for (size_t i = 0; i < size_t(n); ++i)
        if (b.done_flags()[i] > ReplayBuffer::kTimeLimit)
            fail(CAC_ERR_FORMAT, "checkpoint: bad episode ending in the replay buffer");
    b.restore_position(size_t(n), size_t(next));
    g.store_rewards(0, size_t(n));
    if (version >= 2) g.calibration_ = read_calibration(r);
    if (version >= 3) {
        const uint64_t has_stage1 = r.u64();
        if (has_stage1 > 1 || (has_stage1 == 1) != (g.stage_ == 2))
            fail(CAC_ERR_FORMAT,
                 "checkpoint: the stage-1 reference policy does not match the stage");
        if (has_stage1) {
            r.vec_into(g.actor_stage1_, g.actor_params_.size(), "stage-1 actor");
            require_finite_read(g.actor_stage1_, "the stage-1 actor");
        }
        g.check_counters_ = r.pod<StepCheckCounters>();
    } else if (g.stage_ == 2) {
        // Older files did not keep it (they trained without the check, see above): a check
        // turned on later measures from where the agent is.
        g.actor_stage1_ = g.actor_params_;
    }
    if (version >= 4) {
        g.gate_counters_ = r.pod<GateCounters>();
        if (g.gate_counters_.rejections > g.gate_counters_.tests)
            fail(CAC_ERR_FORMAT, "checkpoint: more stage-2 gate rejections than tests");
    }
    if (version >= 5) g.trained_env_ = read_env_spec(r);
    if (config.restrict_critic == RestrictCritic::Frozen) g.read_frozen_critic(r);
    g.refresh_query_weights();
    if (!r.at_end()) fail(CAC_ERR_FORMAT, "checkpoint: trailing data");
    return agent;
}

void Agent::export_to(std::vector<uint8_t> &out) const {
    std::vector<uint8_t> payload;
    ByteWriter w(payload);
    write_head(w);
    for (int k = 0; k < 2; ++k) w.vec(critic_[0].params[k]);
    write_calibration(w, calibration_);
    w.str(trained_env_);
    wrap_file(kFileKindCertificate, payload, out);
}

std::unique_ptr<Agent> Agent::load_export(const uint8_t *data, size_t size, uint32_t version) {
    ByteReader r(data, size);
    const uint64_t obs_dim = r.u64(), act_dim = r.u64();
    check_dims_read(obs_dim, act_dim);
    const AgentConfig config = stored_config(r.str(kMaxOptionsBytes), obs_dim, act_dim, version);
    auto agent = std::make_unique<Agent>(int(obs_dim), int(act_dim), config, 0, true);
    Agent &g = *agent;
    g.read_policy(r);
    for (int k = 0; k < 2; ++k) {
        r.vec_into(g.critic_[0].params[k], g.critic_[0].params[k].size(), "safety critic");
        require_finite_read(g.critic_[0].params[k], "the safety critic");
    }
    g.calibration_ = read_calibration(r);
    if (version >= 5) g.trained_env_ = read_env_spec(r);
    if (!r.at_end()) fail(CAC_ERR_FORMAT, "certificate file: trailing data");
    g.refresh_query_weights();
    return agent;
}

std::unique_ptr<Agent> Agent::load_file(const std::vector<uint8_t> &file) {
    uint32_t kind, version;
    const uint8_t *payload;
    size_t size;
    unwrap_any_file(file, &kind, &version, &payload, &size);
    if (kind == kFileKindAgent) return load(payload, size, version);
    if (kind == kFileKindCertificate) return load_export(payload, size, version);
    fail(CAC_ERR_FORMAT, "path: the cac file holds another kind of object");
}

bool Agent::same_state(const Agent &o) const {
    std::vector<uint8_t> a, b;
    save(a);
    o.save(b);
    return a == b;
}

}  // namespace cac
