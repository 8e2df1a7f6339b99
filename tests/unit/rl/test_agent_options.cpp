// The option table (core/rl/agent_options.cpp) is the one list of agent keys: the parser, the
// canonical text, the live keys, checkpoint migration, docs/options.md and the header's
// list all agree with it.
#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/common/error.h"
#include "core/common/options.h"
#include "core/common/serialize.h"
#include "core/rl/agent_config.h"
#include "core/rl/agent_options.h"

namespace cac {
namespace {

// The repository's root, from this file's own path (tests/unit/...).
std::string source_path(const std::string &relative) {
    const std::string self = __FILE__;
    return self.substr(0, self.rfind("tests/unit/")) + relative;
}

std::string read_text(const std::string &path) {
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << path;
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::vector<std::pair<std::string, std::string>> canonical_pairs(const std::string &text) {
    std::vector<std::pair<std::string, std::string>> pairs;
    std::stringstream s(text);
    for (std::string item; std::getline(s, item, ';');) {
        const size_t eq = item.find('=');
        pairs.emplace_back(item.substr(0, eq), item.substr(eq + 1));
    }
    return pairs;
}

TEST(AgentOptions, DocsAreTheTable) {
    EXPECT_EQ(read_text(source_path("docs/options.md")), agent_options_markdown())
        << "docs/options.md is out of date: build/tools/options_doc > docs/options.md";
}

// A key line of the header's list, " *   key=default  text": the key and its default.
std::optional<std::pair<std::string, std::string>> key_and_default(const std::string &line) {
    const std::string lead = " *   ";
    if (line.compare(0, lead.size(), lead) != 0) return std::nullopt;
    size_t k = lead.size();
    while (k < line.size() && (std::islower(static_cast<unsigned char>(line[k])) ||
                               std::isdigit(static_cast<unsigned char>(line[k])) || line[k] == '_'))
        ++k;
    if (k == lead.size() || k >= line.size() || line[k] != '=') return std::nullopt;
    const size_t end = line.find_first_of(" \t", k + 1);
    const std::string value = line.substr(k + 1, end == std::string::npos ? end : end - k - 1);
    if (value.empty()) return std::nullopt;
    return std::make_pair(line.substr(lead.size(), k - lead.size()), value);
}

TEST(AgentOptions, HeaderListsEachKeyOnceWithItsDefault) {
    const std::string header = read_text(source_path("include/cac/cac.h"));
    const size_t from = header.find(" * Agent keys (cac_agent_create)");
    const size_t to = header.find(" * Environment keys (cac_env_create)");
    ASSERT_NE(from, std::string::npos);
    ASSERT_NE(to, std::string::npos);
    std::stringstream section(header.substr(from, to - from));
    std::vector<std::pair<std::string, std::string>> listed, table;
    for (std::string line; std::getline(section, line);)
        if (auto entry = key_and_default(line)) listed.push_back(*entry);
    for (const AgentOption &o : agent_options()) table.emplace_back(o.key, o.def);
    EXPECT_EQ(listed, table);
}

TEST(AgentOptions, EachKeyOnceAndTheCanonicalTextHoldsThemAll) {
    std::set<std::string> keys;
    std::vector<std::string> order;
    for (const AgentOption &o : agent_options()) {
        EXPECT_TRUE(keys.insert(o.key).second) << o.key << " twice";
        EXPECT_NE(std::string(o.doc), "") << o.key;
        order.push_back(o.key);
    }
    std::vector<std::string> canonical;
    for (const auto &kv : canonical_pairs(parse_agent_config("", 4, 1).canonical))
        canonical.push_back(kv.first);
    EXPECT_EQ(canonical, order);
    // Every default text (bar the two that name other values) is the canonical value.
    for (const auto &kv : canonical_pairs(parse_agent_config("", 4, 1).canonical)) {
        for (const AgentOption &o : agent_options()) {
            const std::string def = o.def;
            if (kv.first != o.key || def == "lr_actor" || def == "-act_dim") continue;
            EXPECT_EQ(parse_agent_config((kv.first + "=" + def).c_str(), 4, 1).canonical,
                      parse_agent_config("", 4, 1).canonical)
                << o.key;
        }
    }
}

TEST(AgentOptions, OnlyLiveKeysChangeOnALiveAgent) {
    const AgentConfig current = parse_agent_config("", 4, 1);
    for (const auto &kv : canonical_pairs(current.canonical)) {
        bool live = false;
        for (const AgentOption &o : agent_options()) live = live || (o.live && kv.first == o.key);
        const std::string change = kv.first + "=" + kv.second;
        try {
            changed_agent_config(current, change.c_str(), 4, 1);
            EXPECT_TRUE(live) << kv.first << " changed on a live agent";
        } catch (const Error &e) {
            EXPECT_FALSE(live) << kv.first << ": " << e.what();
            EXPECT_NE(std::string(e.what()).find(kv.first), std::string::npos) << e.what();
        }
    }
}

TEST(AgentOptions, OlderFilesGetWhatAYoungerKeyMeantThen) {
    const std::string text = parse_agent_config("", 4, 1).canonical;
    int migrated = 0;
    for (const AgentOption &o : agent_options()) {
        if (o.since <= 1) continue;
        std::string without;
        for (const auto &kv : canonical_pairs(text))
            if (kv.first != o.key)
                without += (without.empty() ? "" : ";") + kv.first + "=" + kv.second;
        const std::string old = migrate_agent_options(without, o.since - 1);
        EXPECT_NE((";" + old + ";").find(std::string(";") + o.key + "=" + o.before + ";"),
                  std::string::npos)
            << o.key << ": " << old;
        // A file of the key's own version or later holds the key; nothing is added.
        EXPECT_EQ(migrate_agent_options(without, kFormatVersion), without) << o.key;
        ++migrated;
    }
    EXPECT_GE(migrated, 4);
    // A key the old file has keeps its value.
    EXPECT_NE(migrate_agent_options("query_precision=half", 1).find("query_precision=half"),
              std::string::npos);
}

}  // namespace
}  // namespace cac
