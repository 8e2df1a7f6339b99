// Prints docs/options.md from the option table (core/rl/agent_options.cpp):
//   tools/options_doc > docs/options.md
// The unit test AgentOptions.DocsAreTheTable fails while the file differs.
#include <getopt.h>

#include <cstdio>

#include "core/rl/agent_options.h"

int main(int argc, char **argv) {
    static const option longopts[] = {{"help", no_argument, nullptr, 'h'},
                                      {nullptr, 0, nullptr, 0}};
    const char *usage =
        "usage: options_doc [--help] > docs/options.md\n"
        "  prints the Markdown table of every agent option key, from the one table that\n"
        "  parses them\n";
    int opt;
    while ((opt = getopt_long(argc, argv, "h", longopts, nullptr)) != -1) {
        std::fputs(usage, opt == 'h' ? stdout : stderr);
        return opt == 'h' ? 0 : 2;
    }
    if (optind != argc) {
        std::fputs(usage, stderr);
        return 2;
    }
    const std::string md = cac::agent_options_markdown();
    return std::fwrite(md.data(), 1, md.size(), stdout) == md.size() ? 0 : 1;
}
