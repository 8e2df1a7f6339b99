// Which exported call holds a handle. cac_train, cac_certify, cac_calibrate and cac_evaluate
// run host code in the middle of their work (the progress callback, a host environment's
// callbacks), and so do cac_env_reset, cac_env_step and cac_env_set_state. A call from there
// that changed the agent or the environment under them would leave the running call with
// weights, options, random numbers or an episode it did not make, so such calls fail with
// BAD_STATE naming both calls; reading calls go on. What may be called from a callback is
// documented at cac_progress_fn in include/cac/cac.h.
//
// The holder is atomic so that a second driver on another thread is refused too, but only
// nested calls are promised: the header's rule that no other call modifies a handle while a
// call runs on it still stands for other threads.
#ifndef CAC_CAPI_IN_USE_H
#define CAC_CAPI_IN_USE_H

#include <atomic>
#include <string>

#include "core/common/error.h"

namespace cac {
namespace capi {

// Part of every handle: the call that holds it (nullptr: none), and whether the host
// destroyed the handle from inside that call, so the holder frees it when it returns.
struct Holder {
    std::atomic<const char *> by{nullptr};
    std::atomic<bool> destroy_pending{false};
};

[[noreturn]] inline void fail_in_use(const char *call, const char *what, const char *by) {
    fail(CAC_ERR_BAD_STATE, std::string(call) + ": the " + what + " is in use by " + by +
                                " (a call from its callbacks may only read it; see "
                                "cac_progress_fn in cac.h)");
}

// BAD_STATE naming `call` and the holder if the handle is held. `what`: "agent" or "env".
inline void require_free(const Holder &h, const char *call, const char *what) {
    if (const char *by = h.by.load()) fail_in_use(call, what, by);
}

// Holds a handle (cac_agent or cac_env, each with a `holder` member) for the scope of an
// exported call. Exclusive: the handle must be free, else BAD_STATE. Shared (a reading call
// that runs host code): takes the handle if it is free, else goes on without it, inside the
// call that holds it. Whoever took the handle frees it at the end if the host destroyed it
// meanwhile, so the Hold must be the first thing of the call's scope.
template <class Handle>
class Hold {
  public:
    enum Mode { kExclusive, kShared };
    Hold(Handle *handle, const char *call, const char *what, Mode mode = kExclusive)
        : handle_(handle) {
        const char *by = nullptr;
        owner_ = handle->holder.by.compare_exchange_strong(by, call);
        if (!owner_ && mode == kExclusive) fail_in_use(call, what, by);
    }
    ~Hold() {
        if (!owner_) return;
        handle_->holder.by.store(nullptr);
        if (handle_->holder.destroy_pending.load()) delete handle_;
    }
    Hold(const Hold &) = delete;
    Hold &operator=(const Hold &) = delete;

  private:
    Handle *handle_;
    bool owner_ = false;
};

// For cac_agent_destroy and cac_env_destroy: frees the handle now, or, while a call holds
// it, marks it so that call frees it when it returns.
template <class Handle>
void destroy_handle(Handle *handle) {
    if (!handle) return;
    if (handle->holder.by.load()) {
        handle->holder.destroy_pending.store(true);
        return;
    }
    delete handle;
}

}  // namespace capi
}  // namespace cac

#endif
