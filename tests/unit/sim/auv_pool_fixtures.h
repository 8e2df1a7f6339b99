// Shared by the auv_pool tests (test_auv_*.cpp).
#ifndef CAC_TESTS_UNIT_AUV_POOL_FIXTURES_H
#define CAC_TESTS_UNIT_AUV_POOL_FIXTURES_H

#include <cstdint>

#include "sim/auv_pool.h"

namespace cac {
namespace sim {

// The default pool with n obstacles.
inline AuvPoolParams params_with_obstacles(uint32_t n) {
    AuvPoolParams p;
    p.obstacles = n;
    return p;
}

}  // namespace sim
}  // namespace cac

#endif
