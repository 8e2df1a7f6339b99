// What the opaque handles of cac.h hold.
#ifndef CAC_CAPI_HANDLES_H
#define CAC_CAPI_HANDLES_H

#include <memory>
#include <vector>

#include "capi/in_use.h"
#include "core/common/error.h"
#include "core/rl/agent.h"
#include "sim/episode.h"

// Each handle knows the call that holds it (capi/in_use.h); mutable, since a const call that
// runs host code holds its handle too.
struct cac_env {
    std::unique_ptr<cac::sim::Episode> episode;
    std::vector<float> obs;  // staging, so a failing step leaves the caller's outputs alone
    mutable cac::capi::Holder holder;
};

struct cac_agent {
    std::unique_ptr<cac::Agent> agent;
    mutable cac::capi::Holder holder;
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

// The agent of a call that changes it or writes it out: BAD_STATE while another call holds it.
inline Agent &agent_to_change(cac_agent *a, const char *call) {
    Agent &agent = agent_of(a);
    require_free(a->holder, call, "agent");
    return agent;
}

inline const Agent &agent_to_write(const cac_agent *a, const char *call) {
    const Agent &agent = agent_of(a);
    require_free(a->holder, call, "agent");
    return agent;
}

using AgentHold = Hold<const cac_agent>;
using EnvHold = Hold<const cac_env>;

}  // namespace capi
}  // namespace cac

#endif
