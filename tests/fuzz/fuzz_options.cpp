// libFuzzer target: the options parsers (agent, certification, environments). The first two
// bytes give the agent's dimensions, the rest is the options text.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "core/loop/certify.h"
#include "core/rl/agent_config.h"
#include "sim/registry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 2) return 0;
    const int obs = 1 + data[0] % 32, act = 1 + data[1] % 4;
    const std::string text(reinterpret_cast<const char *>(data + 2), size - 2);
    try {
        const cac::AgentConfig c = cac::parse_agent_config(text.c_str(), obs, act);
        // The canonical text parses to the same canonical text.
        if (cac::parse_agent_config(c.canonical.c_str(), obs, act).canonical != c.canonical)
            __builtin_trap();
    } catch (const std::exception &) {
    }
    try {
        cac::parse_certify_options(text.c_str(), 0.99);
    } catch (const std::exception &) {
    }
    for (const char *env : {"cartpole", "auv_pool"}) try {
            cac::sim::make_builtin(env, text.c_str(), 1);
        } catch (const std::exception &) {
        }
    return 0;
}
