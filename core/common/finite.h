// The one NaN/Inf check, used wherever values cross into the library (host arguments,
// pushed transitions, environment callbacks) and before an optimizer step is applied.
#ifndef CAC_CORE_FINITE_H
#define CAC_CORE_FINITE_H

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/common/error.h"

namespace cac {

inline bool all_finite(const float *x, size_t n) {
    // Each value on its own (a sum would overflow to Inf on large finite values), by its
    // exponent bits (all ones: Inf or NaN), in blocks with no exit inside so that the
    // compiler vectorizes them: every optimizer step checks a whole gradient, 137k values
    // per AUV critic, which an early-exit loop over std::isfinite reads one at a time
    // (docs/performance.md).
    constexpr size_t kBlock = 1024;
    for (size_t i0 = 0; i0 < n; i0 += kBlock) {
        const size_t end = n - i0 < kBlock ? n : i0 + kBlock;
        uint32_t bad = 0;
        for (size_t i = i0; i < end; ++i) {
            uint32_t bits;
            std::memcpy(&bits, x + i, sizeof bits);
            bad |= uint32_t((bits & 0x7f800000u) == 0x7f800000u);
        }
        if (bad) return false;
    }
    return true;
}

// Throws Error(code) naming the first bad entry, e.g. "obs[2] is NaN". The name is a plain
// C string so that a passing check allocates nothing (a std::string parameter would copy a
// long literal to the heap on every call: environment steps and pushed transitions).
inline void require_finite(const float *x, size_t n, const char *name,
                           cac_status code = CAC_ERR_NONFINITE) {
    for (size_t i = 0; i < n; ++i)
        if (!std::isfinite(x[i]))
            fail(code, std::string(name) + (n > 1 ? "[" + std::to_string(i) + "]" : std::string()) +
                           " is " + (std::isnan(x[i]) ? "NaN" : "infinite"));
}

}  // namespace cac

#endif
