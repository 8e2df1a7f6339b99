#include "core/rl/weight_board.h"

#include <cstring>

namespace cac {

void WeightBoard::resize(size_t actor, size_t critic, bool with_half, size_t obs_dim) {
    for (QueryWeights &w : slots_) {
        w.actor.resize(actor);
        w.obs_scale.resize(obs_dim);
        for (int k = 0; k < 2; ++k) {
            w.critic[k].resize(critic);
            w.half[k].resize(with_half ? critic : 0);
        }
    }
}

bool WeightBoard::publish(const Floats &actor, const Floats critic[2], const Halves half[2],
                          const bool half_ok[2], const std::vector<double> &obs_scale) {
    // Sequentially consistent throughout: a slot whose count the writer saw at 0 can only be
    // taken by a reader that then sees another slot current and lets go before reading.
    const int now = current_.load();
    int free = -1;
    for (int s = 0; s < kSlots && free < 0; ++s)
        if (s != now && readers_[s].load() == 0) free = s;
    if (free < 0) return false;
    QueryWeights &w = slots_[free];
    std::memcpy(w.actor.data(), actor.data(), sizeof(float) * actor.size());
    for (int k = 0; k < 2; ++k) {
        std::memcpy(w.critic[k].data(), critic[k].data(), sizeof(float) * critic[k].size());
        w.half_ok[k] = half_ok[k] && !w.half[k].empty();
        if (w.half_ok[k])
            std::memcpy(w.half[k].data(), half[k].data(), sizeof(uint16_t) * half[k].size());
    }
    w.scaled = !obs_scale.empty() && obs_scale.size() == w.obs_scale.size();
    if (w.scaled)
        for (size_t k = 0; k < obs_scale.size(); ++k) w.obs_scale[k] = float(obs_scale[k]);
    current_.store(free);
    return true;
}

WeightBoard::Hold::Hold(const WeightBoard &board) : board_(board) {
    for (;;) {
        const int s = board.current_.load();
        board.readers_[s].fetch_add(1);
        if (board.current_.load() == s) {
            slot_ = s;
            return;
        }
        board.readers_[s].fetch_sub(1);
    }
}

WeightBoard::Hold::~Hold() {
    board_.readers_[slot_].fetch_sub(1);
}

}  // namespace cac
