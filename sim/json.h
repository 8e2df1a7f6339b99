// The few pieces of JSON writing that environments' describe() needs.
#ifndef CAC_SIM_JSON_H
#define CAC_SIM_JSON_H

#include <cmath>
#include <string>

#include "core/common/options.h"

namespace cac {
namespace sim {

// JSON has no inf or nan; a state that blew up still has to describe as valid JSON.
inline std::string json_number(double v) {
    return std::isfinite(v) ? format_double(v) : "null";
}

}  // namespace sim
}  // namespace cac

#endif
