// The const safety queries: V1(s) and Q1(s, a) from the published weights, on the caller's
// stack.
#include <algorithm>
#include <cmath>

#include "core/nn/critic_input.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

// Stack scratch of the const safety queries; see query_safety.
constexpr int kQueryScratch = 4096;  // floats; at least every layer width (<= 4096)
constexpr int kQueryChunk = 256;     // rows per pass

}  // namespace

// ---- safety queries --------------------------------------------------------------------

Safety Agent::make_safety(float value) const {
    Safety s;
    s.value = value;
    const double c = double(value) / config_.v_max();
    s.certificate = float(c < 0.0 ? 0.0 : (c > 1.0 ? 1.0 : c));
    s.certified = is_certified(s.certificate);
    return s;
}

void Agent::query_safety(size_t n, const float *obs, const float *actions, Safety *out) const {
    // One snapshot answers the whole call.
    const WeightBoard::Hold hold(board_);
    query_with(hold.weights(), n, obs, actions, out);
}

void Agent::query_with(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                       Safety *out) const {
    // kQueryChunk rows at a time, so the twins' outputs fit on this call's stack.
    float q0[kQueryChunk], q1[kQueryChunk];
    for (size_t start = 0; start < n; start += kQueryChunk) {
        const size_t m = std::min(size_t(kQueryChunk), n - start);
        safety_twins(w, m, obs + start * obs_dim_, actions ? actions + start * act_dim_ : nullptr,
                     q0, q1);
        for (size_t j = 0; j < m; ++j) out[start + j] = make_safety(std::min(q0[j], q1[j]));
    }
}

void Agent::policy_values(size_t n, const float *obs, float *out) const {
    const WeightBoard::Hold hold(board_);
    float q0[kQueryChunk], q1[kQueryChunk];
    for (size_t start = 0; start < n; start += kQueryChunk) {
        const size_t m = std::min(size_t(kQueryChunk), n - start);
        safety_twins(hold.weights(), m, obs + start * obs_dim_, nullptr, q0, q1);
        for (size_t j = 0; j < m; ++j) out[start + j] = 0.5f * (q0[j] + q1[j]);
    }
}

void Agent::safety_twins(const QueryWeights &w, size_t n, const float *obs, const float *actions,
                         float *q0, float *q1) const {
    // Everything lives on this call's stack (about 70 KB), so any number of threads may query
    // at once and nothing is allocated. Rows go through in chunks that fit the scratch.
    const TwinCritic &c = critic_[0];
    const int O = obs_dim_, A = act_dim_;
    const int width = std::max({c.layout.max_width(), actor_layout_.max_width(), O + A});
    const int chunk = std::min(kQueryChunk, std::max(1, kQueryScratch / width));
    float scratch_a[kQueryScratch], scratch_b[kQueryScratch], input[kQueryScratch];
    float scaled[kQueryScratch];
    for (size_t start = 0; start < n; start += size_t(chunk)) {
        const int m = int(std::min(size_t(chunk), n - start));
        // Row-major n x O is column-major O x n: the rows are the network input as they are.
        const float *obs_rows = obs + start * O;
        if (w.scaled) {
            scale_rows(w, obs_rows, scaled, size_t(m));
            obs_rows = scaled;
        }
        const float *act_rows;
        float *act_buf = scratch_a;  // free between the actor and the critics
        if (actions) {
            act_rows = actions + start * A;
        } else {
            mlp_forward_scratch(actor_layout_, w.actor.data(), obs_rows, m, scratch_a, scratch_b,
                                input);
            for (int j = 0; j < m; ++j)
                for (int k = 0; k < A; ++k) act_buf[j * A + k] = std::tanh(input[j * 2 * A + k]);
            act_rows = act_buf;
        }
        fill_critic_input(input, obs_rows, act_rows, O, A, m);
        // The twins' weights (four 256 x 256 matrices at the AUV shapes, just over 1 MB) do
        // not quite fit in L2, and read in the same order every time each pass would evict
        // what the next one reads first. Alternating which twin goes first makes a query start
        // on what the previous one read last. The order changes no bit of the result.
        static thread_local unsigned calls = 0;
        const int first = int(calls++ & 1u);
        float *q[2] = {q0 + start, q1 + start};
        for (int k : {first, 1 - first})
            mlp_forward_scratch(c.layout, w.critic[k].data(), input, m, scratch_a, scratch_b, q[k],
                                w.query_half(k, config_.query_half()));
    }
}

}  // namespace cac
