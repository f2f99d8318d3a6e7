#pragma once
// Skipping a test whose requirement is missing, except in CI. CI (CI=true, which .ci/run sets when
// the environment has not) installs everything such a test needs (the Debian packages of
// .ci/setup-debian.sh: Slurm and munge, chromium, ompl-demos, util-linux's setpriv), so there a missing
// requirement is CI's failure and the test fails with the reason instead of skipping, which ctest
// would count as a pass. Data CI does not provide (the authors' files beside the repository) is not
// for this macro.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace m3p::test {

/// CI=true (or 1, yes), as GitHub Actions, GitLab CI and .ci/run set it.
inline bool InCi() {
  const char* v = std::getenv("CI");
  if (!v) return false;
  const std::string s = v;
  return s == "true" || s == "TRUE" || s == "True" || s == "1" || s == "yes";
}

}  // namespace m3p::test

/// GTEST_SKIP() << reason, or in CI FAIL() << reason (both return from the test or SetUp).
#define M3P_SKIP_UNLESS_CI(reason)                                                                       \
  do {                                                                                                   \
    if (::m3p::test::InCi()) {                                                                           \
      FAIL() << (reason) << " (CI=true: CI provides what this test needs, so it fails instead of skipping)"; \
    } else {                                                                                             \
      GTEST_SKIP() << (reason);                                                                          \
    }                                                                                                    \
  } while (0)
