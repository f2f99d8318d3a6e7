#pragma once
// Running the m3p binary from a test: its exit code, stdout and stderr.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace m3p::test {

struct CliResult {
  int code = -1;  ///< exit status, -1 when killed by a signal
  std::string out, err;
};

inline std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `command` through the shell, its output captured in the two files (overwritten).
inline CliResult RunCommand(const std::string& command, const std::filesystem::path& out,
                            const std::filesystem::path& err) {
  const std::string cmd = command + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadFile(out);
  r.err = ReadFile(err);
  return r;
}

}  // namespace m3p::test
