#pragma once
// Whether this test runs in the sanitizer build: compiled in there (tests/CMakeLists.txt defines
// M3P_SANITIZED), or M3P_SANITIZED set in the environment (to try a sanitizer's test selection by hand).

#include <cstdlib>

namespace m3p {

inline bool SanitizedBuild() {
#ifdef M3P_SANITIZED
  return true;
#else
  return std::getenv("M3P_SANITIZED") != nullptr;
#endif
}

}  // namespace m3p
