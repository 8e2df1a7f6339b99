#include "sim/env.h"

#include "core/error.h"

namespace cac {
namespace sim {

void Env::get_state(double *) const {
    fail(CAC_ERR_BAD_STATE, "env: this environment has no state to read");
}

void Env::set_state(const double *, float *, float *, float *) {
    fail(CAC_ERR_BAD_STATE, "env: this environment has no state to restore");
}

}  // namespace sim
}  // namespace cac
