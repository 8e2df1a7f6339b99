// all_finite, the check before every optimizer step: any single NaN or infinity at any
// position of arrays around its block size, and the finite extremes that must pass.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "core/common/finite.h"

namespace cac {
namespace {

TEST(AllFinite, FindsOneBadValueAnywhere) {
    const float bad[] = {
        std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN(),
        std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity()};
    for (size_t n : {1u, 2u, 1023u, 1024u, 1025u, 3000u}) {
        std::vector<float> x(n, 0.5f);
        EXPECT_TRUE(all_finite(x.data(), n)) << n;
        for (size_t i = 0; i < n; i += (n > 64 ? 37 : 1))
            for (float b : bad) {
                x[i] = b;
                EXPECT_FALSE(all_finite(x.data(), n)) << "n " << n << " at " << i;
                x[i] = 0.5f;
            }
        x[n - 1] = bad[2];  // the very last value
        EXPECT_FALSE(all_finite(x.data(), n)) << n;
    }
    EXPECT_TRUE(all_finite(nullptr, 0));
}

TEST(AllFinite, FiniteExtremesPass) {
    const float ok[] = {std::numeric_limits<float>::max(),
                        -std::numeric_limits<float>::max(),
                        std::numeric_limits<float>::min(),
                        std::numeric_limits<float>::denorm_min(),
                        -0.0f,
                        0.0f};
    std::vector<float> x(ok, ok + sizeof ok / sizeof ok[0]);
    EXPECT_TRUE(all_finite(x.data(), x.size()));
}

}  // namespace
}  // namespace cac
