// A small, fully specified random generator (xoshiro256** seeded by splitmix64) with its own
// uniform and normal draws: std:: distributions differ between standard libraries, and the
// whole state must be serializable for bit-exact checkpoints.
#ifndef CAC_CORE_RNG_H
#define CAC_CORE_RNG_H

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "core/common/vector_math.h"

namespace cac {

inline uint64_t splitmix64(uint64_t &x) {
    uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

class Rng {
  public:
    explicit Rng(uint64_t seed = 0) { reseed(seed); }

    void reseed(uint64_t seed) {
        uint64_t x = seed;
        for (auto &w : s_) w = splitmix64(x);
    }

    uint64_t next_u64() {
        const uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    // Uniform in [0, 1) with 53 bits.
    double uniform() { return double(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // Uniform integer in [0, n) (n > 0), by rejection so it is unbiased.
    uint64_t below(uint64_t n) {
        const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
        uint64_t r;
        do r = next_u64();
        while (r >= limit);
        return r % n;
    }
    // Standard normal by Box-Muller; no cached second value so the state is just s_.
    double normal() {
        double u1, u2;
        box_muller_uniforms(u1, u2);
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }
    // The two uniforms of one Box-Muller draw: u1 in (0, 1), u2 in [0, 1).
    void box_muller_uniforms(double &u1, double &u2) {
        u1 = uniform();
        while (u1 <= 0.0) u1 = uniform();
        u2 = uniform();
    }

    // n draws of normal(), from the same uniforms in the same order; the logarithms and
    // cosines run over arrays (vector_math.h), so the values can differ from normal()'s in
    // the last bits.
    void normal_n(float *out, size_t n) {
        constexpr size_t kChunk = 64;
        double u1[kChunk], u2[kChunk], y[kChunk];
        for (size_t i0 = 0; i0 < n; i0 += kChunk) {
            const size_t m = std::min(kChunk, n - i0);
            for (size_t q = 0; q < m; ++q) box_muller_uniforms(u1[q], u2[q]);
            box_muller_n(u1, u2, y, m);
            for (size_t q = 0; q < m; ++q) out[i0 + q] = float(y[q]);
        }
    }

    const uint64_t *state() const { return s_; }
    void set_state(const uint64_t s[4]) {
        for (int i = 0; i < 4; ++i) s_[i] = s[i];
    }

  private:
    static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
    uint64_t s_[4];
};

}  // namespace cac

#endif
