#include "sim/env.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/common/error.h"
#include "sim/json.h"

namespace cac {
namespace sim {

const char *env_kind_name(EnvKind kind) {
    switch (kind) {
        case EnvKind::cartpole:
            return "cartpole";
        case EnvKind::auv_pool:
            return "auv_pool";
        case EnvKind::custom:
            return "custom";
    }
    return "unknown";
}

void Env::get_state(double *) const {
    fail(CAC_ERR_BAD_STATE, "env: this environment has no state to read");
}

void Env::set_state(const double *, float *, float *, float *) {
    fail(CAC_ERR_BAD_STATE, "env: this environment has no state to restore");
}

void require_within(double value, double bound, const char *name, const char *what) {
    if (!(std::abs(value) <= bound))
        fail(CAC_ERR_INVALID_ARG, std::string("state ") + name + ": " + json_number(value) +
                                      " is beyond " + what + " (" + json_number(bound) + ")");
}

uint64_t require_count(double value, double max, const char *name) {
    if (!(value >= 0 && value <= max && value == std::floor(value)))
        fail(CAC_ERR_INVALID_ARG, std::string("state ") + name + ": " + json_number(value) +
                                      " is not an integer in [0, " + json_number(max) + "]");
    return uint64_t(value);
}

void require_float_range(double value, const char *name) {
    // Compared in double: converting a double beyond the float range is undefined in C++.
    if (!(std::abs(value) <= double(std::numeric_limits<float>::max())))
        fail(CAC_ERR_INVALID_ARG, std::string("state ") + name + ": " + json_number(value) +
                                      " is beyond the float range of the observation");
}

}  // namespace sim
}  // namespace cac
