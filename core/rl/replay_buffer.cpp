#include "core/rl/replay_buffer.h"

#include <algorithm>
#include <cstring>

namespace cac {

ReplayBuffer::ReplayBuffer(size_t capacity, int obs_dim, int act_dim)
    : capacity_(capacity), obs_dim_(obs_dim), act_dim_(act_dim) {
    reserve_rows(std::min(capacity, kFirstRows));
}

size_t ReplayBuffer::bytes_per_transition(int obs_dim, int act_dim, int n_barriers) {
    return sizeof(float) * size_t(2 * obs_dim + act_dim + 2 * n_barriers + 2) + 1;
}

void ReplayBuffer::reserve_rows(size_t n) {
    if (n <= rows_) return;
    rows_ = std::min(n, capacity_);
    obs_.resize(rows_ * obs_dim_);
    act_.resize(rows_ * act_dim_);
    next_obs_.resize(rows_ * obs_dim_);
    h_.resize(rows_ * n_barriers_);
    h_next_.resize(rows_ * n_barriers_);
    l_.resize(rows_);
    l_next_.resize(rows_);
    done_.resize(rows_);
}

void ReplayBuffer::set_barriers(int n) {
    if (n_barriers_ == n) return;
    n_barriers_ = n;
    h_.assign(rows_ * n, 0.0f);
    h_next_.assign(rows_ * n, 0.0f);
}

void ReplayBuffer::add(const float *obs, const float *act, const float *next_obs, const float *h,
                       const float *h_next, float l, float l_next, Ending ending) {
    const size_t i = next_;
    if (i >= rows_) reserve_rows(std::max(2 * rows_, i + 1));
    std::memcpy(obs_.data() + i * obs_dim_, obs, sizeof(float) * obs_dim_);
    std::memcpy(act_.data() + i * act_dim_, act, sizeof(float) * act_dim_);
    std::memcpy(next_obs_.data() + i * obs_dim_, next_obs, sizeof(float) * obs_dim_);
    std::memcpy(h_.data() + i * n_barriers_, h, sizeof(float) * n_barriers_);
    std::memcpy(h_next_.data() + i * n_barriers_, h_next, sizeof(float) * n_barriers_);
    l_[i] = l;
    l_next_[i] = l_next;
    done_[i] = ending;
    next_ = (next_ + 1) % capacity_;
    if (size_ < capacity_) ++size_;
}

}  // namespace cac
