// Built-in environments by name, as cac_env_create sees them.
#ifndef CAC_SIM_REGISTRY_H
#define CAC_SIM_REGISTRY_H

#include <memory>

#include "sim/episode.h"

namespace cac {
namespace sim {

// name "cartpole" or "auv_pool"; options as documented in include/cac/cac.h (plus alpha0 and beta0,
// the decay rates of the rewards reported in cac_step_info). Throws Error naming the
// unknown name or key.
std::unique_ptr<Episode> make_builtin(const char *name, const char *options, uint64_t seed);

}  // namespace sim
}  // namespace cac

#endif
