#include "cli/data_dir.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace m3p::cli {

namespace fs = std::filesystem;

std::string ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

std::vector<std::string> DataDirCandidates() {
  if (const char* env = std::getenv("M3P_DATA_DIR"); env != nullptr && *env != '\0') return {env};
  const fs::path dir = ExecutableDir();
  return {(dir / M3P_BIN_TO_DATA).lexically_normal().string(), (dir / "share/m3p").string()};
}

std::string FindDataFile(const std::string& relative) {
  for (const std::string& d : DataDirCandidates()) {
    std::error_code ec;
    const fs::path p = fs::path(d) / relative;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return {};
}

}  // namespace m3p::cli
