#include "sim/registry.h"

#include <string>

#include "core/common/error.h"
#include "core/common/options.h"
#include "sim/auv_pool.h"
#include "sim/cartpole.h"

namespace cac {
namespace sim {

std::unique_ptr<Episode> make_builtin(const char *name, const char *options, uint64_t seed) {
    const std::string n(name);
    Options o(options);
    std::unique_ptr<Env> env;
    if (n == "cartpole")
        env = make_cartpole(o);
    else if (n == "auv_pool")
        env = make_auv_pool(o);
    else
        fail(CAC_ERR_INVALID_ARG,
             "name: unknown environment '" + n + "' (known: cartpole, auv_pool)");
    const double alpha0 = o.get_double("alpha0", 0.1, 1e-9, 0.999999999);
    const double beta0 = o.get_double("beta0", 0.1, 1e-9, 0.999999999);
    o.finish();
    auto episode = std::make_unique<Episode>(std::move(env), seed, alpha0, beta0);
    episode->set_spec(n + ":" + o.canonical());
    return episode;
}

}  // namespace sim
}  // namespace cac
