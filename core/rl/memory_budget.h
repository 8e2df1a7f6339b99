// What an agent will take in memory before it takes it, against what the host allows, so
// that options implying tens of gigabytes (wide layers at a large batch) fail with a status
// instead of the host being killed by the OOM killer halfway through.
#ifndef CAC_CORE_MEMORY_BUDGET_H
#define CAC_CORE_MEMORY_BUDGET_H

#include <cstdint>

#include "core/rl/agent_config.h"

namespace cac {

// Bytes an agent of these dimensions and options allocates at creation (networks, their
// copies and moments, the batch workspaces, the first replay rows), within a few percent.
uint64_t agent_bytes(int obs_dim, int act_dim, const AgentConfig &config, bool serving);

// The most memory this process may still reasonably take: the least of the address-space
// and data limits (getrlimit), the cgroup's memory.max and the machine's physical memory.
uint64_t memory_allowed();

// Throws CAC_ERR_NOMEM naming the options when agent_bytes exceeds memory_allowed.
void require_memory_for_agent(int obs_dim, int act_dim, const AgentConfig &config, bool serving);

}  // namespace cac

#endif
