// What the opaque handles of cac.h hold.
#ifndef CAC_CAPI_HANDLES_H
#define CAC_CAPI_HANDLES_H

#include <memory>
#include <vector>

#include "core/common/error.h"
#include "core/rl/agent.h"
#include "sim/episode.h"

struct cac_env {
    std::unique_ptr<cac::sim::Episode> episode;
    std::vector<float> obs;  // staging, so a failing step leaves the caller's outputs alone
};

struct cac_agent {
    std::unique_ptr<cac::Agent> agent;
};

namespace cac {
namespace capi {

inline Agent &agent_of(cac_agent *a) {
    if (!a) fail(CAC_ERR_NULL_ARG, "agent is NULL");
    return *a->agent;
}

inline const Agent &agent_of(const cac_agent *a) {
    if (!a) fail(CAC_ERR_NULL_ARG, "agent is NULL");
    return *a->agent;
}

}  // namespace capi
}  // namespace cac

#endif
