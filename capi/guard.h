// The ABI boundary: every exported function runs its body inside guarded(), which turns
// every exception into a status code and a thread-local message, so nothing thrown in the
// core ever reaches the host.
#ifndef CAC_CAPI_GUARD_H
#define CAC_CAPI_GUARD_H

#include <cmath>
#include <cstddef>
#include <cstring>
#include <new>
#include <string>

#include "cac/cac.h"
#include "core/common/error.h"
#include "core/common/finite.h"

namespace cac {
namespace capi {

void set_last_error(const char *message) noexcept;

template <class F>
cac_status guarded(F &&body) noexcept {
    try {
        body();
        return CAC_OK;
    } catch (const Error &e) {
        set_last_error(e.what());
        return e.code();
    } catch (const std::bad_alloc &) {
        set_last_error("out of memory");
        return CAC_ERR_NOMEM;
    } catch (const std::exception &e) {
        set_last_error(e.what());
        return CAC_ERR_INTERNAL;
    } catch (...) {
        set_last_error("unknown internal error");
        return CAC_ERR_INTERNAL;
    }
}

inline void require(const void *p, const char *name) {
    if (!p) fail(CAC_ERR_NULL_ARG, std::string(name) + " is NULL");
}

inline void require_len(size_t got, size_t want, const char *name) {
    if (got != want)
        fail(CAC_ERR_SIZE_MISMATCH, std::string(name) + " is " + std::to_string(got) +
                                        ", expected " + std::to_string(want));
}

// The text-out protocol of cac.h (cac_env_describe): text and its NUL into buffer, its
// length into *written (may be NULL); BUFFER_TOO_SMALL with the capacity needed, buffer
// untouched, when it does not fit (buffer may be NULL to ask).
inline void copy_text_out(const std::string &text, char *buffer, size_t capacity, size_t *written) {
    if (!buffer || capacity < text.size() + 1) {
        if (written) *written = text.size() + 1;
        fail(CAC_ERR_BUFFER_TOO_SMALL, "capacity: " + std::to_string(capacity) +
                                           " bytes is too small, " +
                                           std::to_string(text.size() + 1) + " needed");
    }
    std::memcpy(buffer, text.c_str(), text.size() + 1);
    if (written) *written = text.size();
}

}  // namespace capi
}  // namespace cac

#endif
