// Uniform replay of transitions. It stores the barrier and Lyapunov values of both ends of
// every transition, not rewards, so rewards can be recomputed under any alpha0/beta0 and a
// stage-2 critic can learn from transitions gathered in stage 1.
#ifndef CAC_CORE_REPLAY_BUFFER_H
#define CAC_CORE_REPLAY_BUFFER_H

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/common/aligned.h"

namespace cac {

class ReplayBuffer {
  public:
    ReplayBuffer() = default;
    // Room for `capacity` transitions, committed as they arrive: storage starts at
    // kFirstRows rows and doubles when full (a 1M-transition buffer of wide observations
    // would otherwise take tens of GB before the first transition). Barrier storage follows
    // the first add (its count is fixed by the first transition).
    ReplayBuffer(size_t capacity, int obs_dim, int act_dim);
    static constexpr size_t kFirstRows = 1024;
    size_t rows() const { return rows_; }  // transitions the storage holds now
    // Grows the storage to hold n transitions (n <= capacity); never shrinks.
    void reserve_rows(size_t n);
    // Bytes of storage one transition takes (with n_barriers barriers).
    static size_t bytes_per_transition(int obs_dim, int act_dim, int n_barriers);

    int obs_dim() const { return obs_dim_; }
    int act_dim() const { return act_dim_; }
    int n_barriers() const { return n_barriers_; }  // 0 until the first add
    size_t capacity() const { return capacity_; }
    size_t size() const { return size_; }
    size_t next_slot() const { return next_; }

    // Fixes the barrier count (allocating its storage). No-op if already n.
    void set_barriers(int n);

    // How a stored transition ended its episode: not at all, by the environment's
    // termination, or at the time limit treated as terminal (timelimit_terminal=1).
    enum Ending : uint8_t { kContinues = 0, kTerminated = 1, kTimeLimit = 2 };

    void add(const float *obs, const float *act, const float *next_obs, const float *h,
             const float *h_next, float l, float l_next, Ending ending);

    const float *obs(size_t i) const { return obs_.data() + i * obs_dim_; }
    const float *act(size_t i) const { return act_.data() + i * act_dim_; }
    const float *next_obs(size_t i) const { return next_obs_.data() + i * obs_dim_; }
    const float *barrier(size_t i) const { return h_.data() + i * n_barriers_; }
    const float *next_barrier(size_t i) const { return h_next_.data() + i * n_barriers_; }
    float lyapunov(size_t i) const { return l_[i]; }
    float next_lyapunov(size_t i) const { return l_next_[i]; }
    // Terminal for the critics' targets (either ending).
    bool terminated(size_t i) const { return done_[i] != kContinues; }
    Ending ending(size_t i) const { return Ending(done_[i]); }
    // Whether s' of transition i is in the safe set: every h_i(s') >= 0 (stored values are
    // finite: observe refuses NaN).
    bool next_safe(size_t i) const {
        const float *h = next_barrier(i);
        for (int k = 0; k < n_barriers_; ++k)
            if (h[k] < 0.0f) return false;
        return true;
    }

    // For checkpoints: raw arrays and the ring position.
    void restore_position(size_t size, size_t next) { size_ = size, next_ = next; }
    template <class F>
    void for_each_array(F &&f) {
        f(obs_), f(act_), f(next_obs_), f(h_), f(h_next_), f(l_), f(l_next_);
    }
    std::vector<uint8_t> &done_flags() { return done_; }

  private:
    size_t capacity_ = 0, size_ = 0, next_ = 0, rows_ = 0;
    int obs_dim_ = 0, act_dim_ = 0, n_barriers_ = 0;
    Floats obs_, act_, next_obs_, h_, h_next_, l_, l_next_;
    std::vector<uint8_t> done_;
};

}  // namespace cac

#endif
