// Prints docs/options.md from the option table (core/rl/agent_options.cpp):
//   tools/options_doc > docs/options.md
// The unit test AgentOptions.DocsAreTheTable fails while the file differs.
#include <cstdio>

#include "core/rl/agent_options.h"

int main() {
    const std::string md = cac::agent_options_markdown();
    return std::fwrite(md.data(), 1, md.size(), stdout) == md.size() ? 0 : 1;
}
