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

// Installs (copies) a host environment's state callbacks, replacing earlier ones. Throws
// Error: NULL_ARG or INVALID_ARG naming the field, BAD_STATE when env is not a host
// environment made by make_custom_env.
void set_state_callbacks(Env &env, const cac_env_state_callbacks &callbacks);

}  // namespace sim
}  // namespace cac

#endif
