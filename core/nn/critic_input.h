// The input of a critic network: each sample's observation and action stacked in one column.
#ifndef CAC_CORE_CRITIC_INPUT_H
#define CAC_CORE_CRITIC_INPUT_H

#include <cstddef>

#include "core/common/copy.h"

namespace cac {

// Writes [obs_j; act_j] into column j of a critic input (O + A rows), for B samples.
inline void fill_critic_input(float *in, const float *obs, const float *act, int O, int A, int B) {
    for (int j = 0; j < B; ++j) {
        float *col = in + size_t(j) * (O + A);
        copy_floats(col, obs + size_t(j) * O, size_t(O));
        copy_floats(col + O, act + size_t(j) * A, size_t(A));
    }
}

}  // namespace cac

#endif
