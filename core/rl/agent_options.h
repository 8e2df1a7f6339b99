// The agent's option keys, each once: what parse_agent_config reads, what the canonical text
// holds, which keys may change on a live agent, what older checkpoints meant by a missing
// key, and what docs/options.md says (generated from this table by tools/options_doc).
#ifndef CAC_CORE_AGENT_OPTIONS_H
#define CAC_CORE_AGENT_OPTIONS_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/options.h"
#include "core/rl/agent_config.h"

namespace cac {

struct AgentOption;

// What a row's reader gets: the options being parsed, the config being filled, the row.
struct OptionReader {
    const AgentOption &spec;
    Options &o;
    AgentConfig &c;
    int obs_dim, act_dim;

    double number() const;              // the row's default, range [lo, hi]
    double number(double def) const;    // a default that depends on others or the dims
    int64_t integer() const;            // the same for integers
    bool flag() const;                  // 0 or 1
    std::string text() const;           // the raw value (the row's default if unset)
    std::vector<int> int_list() const;  // 1..8 entries in [lo, hi]
    // A key that takes "auto" or a value in [lo, hi]: true for auto (with *value = fallback,
    // until the environment resolves it), else false and the value.
    bool number_or_auto(double fallback, double *value) const;
    bool integer_or_auto(int64_t fallback, int64_t *value) const;
    [[noreturn]] void bad(const std::string &value, const char *expected) const;
};

struct AgentOption {
    const char *key;
    const char *def;    // the default as the options text writes it
    const char *type;   // for the docs: int, number, 0/1, list, or the values a text takes
    double lo, hi;      // range of numbers (of each entry of a list)
    bool live;          // may change on a live agent (cac_agent_set_options)
    bool experimental;  // a research knob: may change or go in a minor release
    // Checkpoints of format versions below `since` may lack the key; for them it means
    // `before`. Keys every file holds have since = 1.
    uint32_t since;
    const char *before;
    const char *doc;  // one line
    void (*read)(const OptionReader &r);
};

// Every key, in the order the canonical text lists them.
const std::vector<AgentOption> &agent_options();

// The options text of a checkpoint of format `version`, with every key it lacks because it
// predates the key written as what it meant then.
std::string migrate_agent_options(const std::string &text, uint32_t version);

// docs/options.md.
std::string agent_options_markdown();

}  // namespace cac

#endif
