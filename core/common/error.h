// Errors inside the core are exceptions carrying a cac_status; the C layer (capi/) catches
// every exception at the ABI and turns it into a status code and a thread-local message.
#ifndef CAC_CORE_ERROR_H
#define CAC_CORE_ERROR_H

#include <stdexcept>
#include <string>

#include "cac/cac.h"

namespace cac {

class Error : public std::runtime_error {
  public:
    Error(cac_status code, const std::string &message) : std::runtime_error(message), code_(code) {}
    cac_status code() const { return code_; }

  private:
    cac_status code_;
};

[[noreturn]] inline void fail(cac_status code, const std::string &message) {
    throw Error(code, message);
}

}  // namespace cac

#endif
