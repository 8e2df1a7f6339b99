// Version, status names and the thread-local error message.
#include <cstring>

#include "capi/guard.h"

namespace cac {
namespace capi {
namespace {

constexpr size_t kMessageCapacity = 1024;
// A fixed buffer, not std::string: setting an error must not allocate or throw.
thread_local char last_error[kMessageCapacity] = "";

}  // namespace

void set_last_error(const char *message) noexcept {
    std::strncpy(last_error, message, kMessageCapacity - 1);
    last_error[kMessageCapacity - 1] = '\0';
}

}  // namespace capi
}  // namespace cac

#define CAC_STR2(x) #x
#define CAC_STR(x) CAC_STR2(x)

extern "C" {

CAC_API int cac_version(void) {
    return CAC_VERSION_NUMBER;
}

CAC_API const char *cac_version_string(void) {
    return CAC_STR(CAC_VERSION_MAJOR) "." CAC_STR(CAC_VERSION_MINOR) "." CAC_STR(CAC_VERSION_PATCH);
}

CAC_API const char *cac_status_string(cac_status status) {
    // A host may pass any int: read it as one, since an enum value outside the enumerators'
    // range is undefined behaviour in C++ (UBSan's -fsanitize=enum reports it).
    static_assert(sizeof(cac_status) == sizeof(int), "cac_status is read as an int");
    int code;
    std::memcpy(&code, &status, sizeof code);
    switch (code) {
        case CAC_OK:
            return "CAC_OK: success";
        case CAC_ERR_NULL_ARG:
            return "CAC_ERR_NULL_ARG: a required pointer is NULL";
        case CAC_ERR_INVALID_ARG:
            return "CAC_ERR_INVALID_ARG: invalid argument or option";
        case CAC_ERR_SIZE_MISMATCH:
            return "CAC_ERR_SIZE_MISMATCH: a length differs from the dimension";
        case CAC_ERR_NONFINITE:
            return "CAC_ERR_NONFINITE: NaN or Inf in an input";
        case CAC_ERR_BAD_STATE:
            return "CAC_ERR_BAD_STATE: the call is not valid now";
        case CAC_ERR_IO:
            return "CAC_ERR_IO: input/output error";
        case CAC_ERR_FORMAT:
            return "CAC_ERR_FORMAT: not a valid cac file";
        case CAC_ERR_BUFFER_TOO_SMALL:
            return "CAC_ERR_BUFFER_TOO_SMALL: output buffer too small";
        case CAC_ERR_NOMEM:
            return "CAC_ERR_NOMEM: out of memory";
        case CAC_ERR_INTERNAL:
            return "CAC_ERR_INTERNAL: internal error";
    }
    return "unknown cac_status";
}

CAC_API const char *cac_last_error(void) {
    return cac::capi::last_error;
}

}  // extern "C"
