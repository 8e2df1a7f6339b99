// libFuzzer target: the checkpoint and certificate-file loaders. The first byte picks how the
// rest is used: as a whole file (magic, version, kind, size and CRC checked first), or as a
// payload that the target wraps in a valid header and CRC of either kind, so that mutations
// reach the payload parsers instead of stopping at the checksum.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <vector>

#include "core/common/serialize.h"
#include "core/rl/agent.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size == 0) return 0;
    const uint8_t mode = data[0] % 3;
    std::vector<uint8_t> file;
    if (mode == 0) {
        file.assign(data + 1, data + size);
    } else {
        const std::vector<uint8_t> payload(data + 1, data + size);
        cac::wrap_file(mode == 1 ? cac::kFileKindAgent : cac::kFileKindCertificate, payload, file);
    }
    try {
        auto agent = cac::Agent::load_file(file);
        // What loaded must answer finitely.
        std::vector<float> obs(size_t(agent->obs_dim()), 0.5f);
        cac::Safety s;
        agent->query_safety(1, obs.data(), nullptr, &s);
        if (!(s.certificate >= 0.0f && s.certificate <= 1.0f)) __builtin_trap();
    } catch (const std::exception &) {
        // cac::Error (FORMAT) for bad files, bad_alloc where the host's limits bite.
    }
    return 0;
}
