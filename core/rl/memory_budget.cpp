#include "core/rl/memory_budget.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "core/common/error.h"
#include "core/rl/replay_buffer.h"

namespace cac {
namespace {

struct Net {
    uint64_t params = 0, activations = 0;  // per sample, summed over every layer
};

Net net_of(int in, const std::vector<int> &hidden, int out) {
    Net n;
    int prev = in;
    n.activations = uint64_t(in);
    for (int w : hidden) {
        n.params += uint64_t(prev) * uint64_t(w) + uint64_t(w);
        n.activations += uint64_t(w);
        prev = w;
    }
    n.params += uint64_t(prev) * uint64_t(out) + uint64_t(out);
    n.activations += uint64_t(out);
    return n;
}

uint64_t cgroup_memory_max() {
    FILE *f = std::fopen("/sys/fs/cgroup/memory.max", "r");
    if (!f) return UINT64_MAX;
    unsigned long long v = 0;
    const bool number = std::fscanf(f, "%llu", &v) == 1;
    std::fclose(f);
    return number ? uint64_t(v) : UINT64_MAX;  // "max": no limit
}

}  // namespace

uint64_t agent_bytes(int obs_dim, int act_dim, const AgentConfig &c, bool serving) {
    const Net actor = net_of(obs_dim, c.actor_hidden, 2 * act_dim);
    const Net critic = net_of(obs_dim + act_dim, c.critic_hidden, 1);
    const uint64_t B = uint64_t(c.batch), f = sizeof(float);
    // Published copies: three slots of the actor and both safety twins (with half copies).
    const uint64_t board = 3 * (actor.params + 2 * critic.params * 3 / 2);
    if (serving) return f * (actor.params + 2 * critic.params * 3 / 2 + board);
    const int families = c.tradeoff ? 1 : 2;
    // Actor: parameters, g1, g2, e, d2, two Adam moments twice; batch activations and
    // deltas. Each twin: parameters, target, gradient, transposed copy, two moments (and a
    // half copy) plus its batch activations and deltas.
    const uint64_t actor_bytes = f * (9 * actor.params + 2 * B * actor.activations);
    const uint64_t critic_bytes =
        uint64_t(2 * families) * f * (7 * critic.params + 2 * B * critic.activations);
    // restrict_critic=frozen: each safety twin's frozen copy and its transpose.
    const uint64_t frozen_bytes =
        c.restrict_critic == RestrictCritic::Frozen ? 2 * f * 2 * critic.params : 0;
    const uint64_t rows = std::min<uint64_t>(uint64_t(c.buffer), ReplayBuffer::kFirstRows);
    const uint64_t replay =
        rows * (ReplayBuffer::bytes_per_transition(obs_dim, act_dim, 8) + 2 * sizeof(float));
    return actor_bytes + critic_bytes + frozen_bytes + replay + f * board;
}

uint64_t memory_allowed() {
    uint64_t allowed = UINT64_MAX;
    for (int resource : {RLIMIT_AS, RLIMIT_DATA}) {
        rlimit r;
        if (getrlimit(resource, &r) == 0 && r.rlim_cur != RLIM_INFINITY)
            allowed = std::min<uint64_t>(allowed, uint64_t(r.rlim_cur));
    }
    allowed = std::min(allowed, cgroup_memory_max());
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    if (pages > 0 && page > 0) allowed = std::min(allowed, uint64_t(pages) * uint64_t(page));
    return allowed;
}

void require_memory_for_agent(int obs_dim, int act_dim, const AgentConfig &c, bool serving) {
    const uint64_t need = agent_bytes(obs_dim, act_dim, c, serving), have = memory_allowed();
    if (need <= have) return;
    const auto mib = [](uint64_t b) { return std::to_string(b >> 20) + " MiB"; };
    fail(CAC_ERR_NOMEM, "options: an agent with obs_dim " + std::to_string(obs_dim) +
                            ", batch=" + std::to_string(c.batch) +
                            " and these actor_hidden/critic_hidden needs about " + mib(need) +
                            ", more than the " + mib(have) +
                            " this process may take (memory limits and physical memory)");
}

}  // namespace cac
