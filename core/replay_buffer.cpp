#include "core/replay_buffer.h"

#include <cstring>

namespace cac {

ReplayBuffer::ReplayBuffer(size_t capacity, int obs_dim, int act_dim)
    : capacity_(capacity), obs_dim_(obs_dim), act_dim_(act_dim) {
    obs_.resize(capacity * obs_dim);
    act_.resize(capacity * act_dim);
    next_obs_.resize(capacity * obs_dim);
    l_.resize(capacity);
    l_next_.resize(capacity);
    done_.resize(capacity);
}

void ReplayBuffer::set_barriers(int n) {
    if (n_barriers_ == n) return;
    n_barriers_ = n;
    h_.assign(capacity_ * n, 0.0f);
    h_next_.assign(capacity_ * n, 0.0f);
}

void ReplayBuffer::add(const float *obs, const float *act, const float *next_obs, const float *h,
                       const float *h_next, float l, float l_next, Ending ending) {
    const size_t i = next_;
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
