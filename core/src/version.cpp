#include "drift/version.hpp"

namespace drift {

const char* library_version() {
  return DRIFT_VERSION;
}

}  // namespace drift
