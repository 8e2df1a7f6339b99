// The weights the const safety queries read, published by training at chosen points, so that
// queries on other threads run while cac_train, cac_agent_update or cac_certify change the
// agent's own weights, and never see a torn mix of two steps.
//
// Three slots and a reader count per slot: a reader takes the current slot (and checks it is
// still current after counting itself in); the writer fills a slot that is neither current
// nor held by a reader, then makes it current. Readers never wait for the writer; a writer
// that finds no free slot (readers holding both others) skips that publication.
#ifndef CAC_CORE_WEIGHT_BOARD_H
#define CAC_CORE_WEIGHT_BOARD_H

#include <atomic>
#include <cstdint>

#include "core/common/aligned.h"

namespace cac {

struct QueryWeights {
    Floats actor;
    Floats critic[2];  // the safety twins
    Halves half[2];    // their half copies (query_precision=half), when half_ok
    bool half_ok[2] = {false, false};
    // The observation scale the networks were trained with (obs_scale), as float factors;
    // empty slots when there is none. Part of the snapshot because the first cac_train of an
    // agent at obs_scale=auto sets it while queries may run.
    Floats obs_scale;
    bool scaled = false;
    const uint16_t *query_half(int twin, bool wanted) const {
        return wanted && half_ok[twin] ? half[twin].data() : nullptr;
    }
};

class WeightBoard {
  public:
    static constexpr int kSlots = 3;
    // Sizes every slot (allocation happens here only).
    void resize(size_t actor, size_t critic, bool with_half, size_t obs_dim);
    // Copies into a free slot and makes it current; false if every other slot is held.
    bool publish(const Floats &actor, const Floats critic[2], const Halves half[2],
                 const bool half_ok[2], const std::vector<double> &obs_scale);

    // A reader's hold on the current slot, released at the end of its scope.
    class Hold {
      public:
        explicit Hold(const WeightBoard &board);
        ~Hold();
        Hold(const Hold &) = delete;
        Hold &operator=(const Hold &) = delete;
        const QueryWeights &weights() const { return board_.slots_[slot_]; }

      private:
        const WeightBoard &board_;
        int slot_;
    };

  private:
    QueryWeights slots_[kSlots];
    std::atomic<int> current_{0};
    mutable std::atomic<int> readers_[kSlots] = {};
};

}  // namespace cac

#endif
