#pragma once
// What a measurement was made on: the machine and the build, stored beside every study's data (as
// OMPL's benchmark logs and Google Benchmark's context do).

#include <string>

namespace m3p::study {

struct GitState {
  std::string commit;  ///< full hash at build time, "unknown" outside a git checkout
  bool dirty = false;  ///< tracked files differed from the commit at build time
};

/// The git state the binary was built from (generated at build time by cmake/git_version.cmake).
GitState BuildGitState();

struct MachineInfo {
  std::string host;        ///< gethostname()
  std::string cpu_model;   ///< /proc/cpuinfo "model name"
  int cores = 0;           ///< online logical CPUs
  std::string compiler;    ///< e.g. "GCC 12.2.0"
  std::string build_type;  ///< CMAKE_BUILD_TYPE of this binary
};

MachineInfo DescribeMachine();

}  // namespace m3p::study
