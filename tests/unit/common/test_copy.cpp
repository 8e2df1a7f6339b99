// copy_floats: every length across the sixteen-float blocks and the masked tail, copies
// exactly n values and writes nothing past them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "core/common/copy.h"

namespace cac {
namespace {

TEST(CopyFloats, CopiesExactlyNValuesAndNothingMore) {
    std::vector<float> src(80);
    for (size_t i = 0; i < src.size(); ++i) src[i] = 0.5f + float(i);
    src[3] = -0.0f;
    src[20] = std::nanf("");
    for (size_t offset : {0u, 1u, 7u})
        for (size_t n = 0; n <= 64; ++n) {
            std::vector<float> dst(n + 20, 9.0f);
            copy_floats(dst.data() + 2, src.data() + offset, n);
            EXPECT_EQ(dst[0], 9.0f);
            EXPECT_EQ(dst[1], 9.0f);
            for (size_t i = 0; i < n; ++i) {
                const float want = src[offset + i], got = dst[2 + i];
                uint32_t want_bits, got_bits;  // the same bits: -0 and NaN included
                std::memcpy(&want_bits, &want, sizeof want);
                std::memcpy(&got_bits, &got, sizeof got);
                EXPECT_EQ(got_bits, want_bits) << n << " at " << i;
            }
            for (size_t i = n + 2; i < dst.size(); ++i)
                EXPECT_EQ(dst[i], 9.0f) << "wrote past n = " << n << " at " << i;
        }
}

}  // namespace
}  // namespace cac
