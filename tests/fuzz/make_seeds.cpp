// Writes the seed corpus of the fuzz targets: small valid files of both kinds (as whole
// files and as payloads) and option texts. Run by scripts/fuzz.sh --seeds; the output is
// committed under tests/fuzz/corpus.
#include <cstdio>
#include <string>
#include <vector>

#include "core/common/serialize.h"
#include "core/rl/agent.h"

namespace {

void write(const std::string &path, uint8_t mode, const std::vector<uint8_t> &bytes) {
    FILE *f = std::fopen(path.c_str(), "wb");
    if (!f) return;
    std::fputc(mode, f);
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
}

std::vector<uint8_t> payload_of(const std::vector<uint8_t> &file) {
    uint32_t kind, version;
    const uint8_t *p;
    size_t n;
    cac::unwrap_any_file(file, &kind, &version, &p, &n);
    return std::vector<uint8_t>(p, p + n);
}

}  // namespace

int main(int argc, char **argv) {
    if (argc != 2) return 2;
    const std::string dir = argv[1];
    cac::Agent a(
        3, 1,
        cac::parse_agent_config("actor_hidden=4;critic_hidden=4;batch=2;buffer=8;warmup=0", 3, 1),
        1);
    float o[3] = {0.1f, 0.2f, 0.3f}, u[1] = {0.5f}, h[1] = {0.5f}, h2[1] = {0.4f};
    for (int i = 0; i < 4; ++i) a.observe(cac::Transition{o, u, o, h, h2, 1, 1.0f, 0.9f, i == 3});
    a.gradient_step();
    // Format version 5 ends both files with the environment trained in: give it one.
    a.set_trained_env("custom");
    std::vector<uint8_t> ckpt, cert;
    a.save(ckpt);
    a.export_to(cert);
    write(dir + "/load/checkpoint_file", 0, ckpt);
    write(dir + "/load/certificate_file", 0, cert);
    write(dir + "/load/checkpoint_payload", 1, payload_of(ckpt));
    write(dir + "/load/certificate_payload", 2, payload_of(cert));
    // A stage-2 checkpoint of restrict_critic=frozen, which ends with the frozen twins.
    cac::Agent f(3, 1,
                 cac::parse_agent_config("actor_hidden=4;critic_hidden=4;batch=2;buffer=8;warmup=0;"
                                         "restrict_critic=frozen",
                                         3, 1),
                 2);
    for (int i = 0; i < 4; ++i) f.observe(cac::Transition{o, u, o, h, h2, 1, 1.0f, 0.9f, i == 3});
    f.set_stage(2);
    f.gradient_step();
    std::vector<uint8_t> frozen;
    f.save(frozen);
    write(dir + "/load/checkpoint_frozen_file", 0, frozen);
    write(dir + "/load/checkpoint_frozen_payload", 1, payload_of(frozen));
    const char *texts[] = {"actor_hidden=4,4;critic_hidden=8;gamma=0.9;restrict=cos:0.2",
                           "reward=tradeoff:0.5;epsilon=0.01;query_precision=half",
                           "horizon=10;starts=4;branch=0.5;push=3;lr=1e-3",
                           "max_steps=100;obstacles=3;reset_scale=1;force_mag=5"};
    int k = 0;
    for (const char *t : texts) {
        const std::string s = std::string("\x03\x01") + t;
        write(dir + "/options/seed" + std::to_string(k++), uint8_t(s[0]),
              std::vector<uint8_t>(s.begin() + 1, s.end()));
    }
    return 0;
}
