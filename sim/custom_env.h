// A host-defined environment: the host's reset/step callbacks behind the Env interface.
#ifndef CAC_SIM_CUSTOM_ENV_H
#define CAC_SIM_CUSTOM_ENV_H

#include <memory>

#include "cac/cac.h"
#include "sim/env.h"

namespace cac {
namespace sim {

// Validates the callbacks (throws Error naming the field) and wraps them. The destroy
// callback runs when the returned Env is destroyed.
std::unique_ptr<Env> make_custom_env(const cac_env_callbacks &callbacks, void *user);

}  // namespace sim
}  // namespace cac

#endif
