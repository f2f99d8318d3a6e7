#include "m3p/common/output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "m3p/common/error.hpp"

namespace m3p {

namespace {

namespace fs = std::filesystem;

std::string DirectoryOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::string ErrnoText(int err) { return std::strerror(err); }

/// Can a file be created in `dir`? Probes by creating an anonymous file (nothing is left behind); falls
/// back to access(2) where O_TMPFILE is not supported. Returns "" or the reason.
std::string WritableDirectory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0600);
  if (fd >= 0) {
    ::close(fd);
    return "";
  }
  const int err = errno;
  if (err == EOPNOTSUPP || err == EISDIR || err == EINVAL) {
    if (::access(dir.c_str(), W_OK | X_OK) == 0) return "";
    return ErrnoText(errno);
  }
  return ErrnoText(err);
}

// ---- Removal of a named temporary file on SIGINT, SIGTERM, SIGHUP ----

constexpr int kCleanupSignals[] = {SIGINT, SIGTERM, SIGHUP};
char g_temp_path[4096];
std::atomic<bool> g_temp_registered{false};

extern "C" void RemoveTempAndReraise(int sig) {
  if (g_temp_registered.load()) ::unlink(g_temp_path);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

/// While alive, a named temporary file is removed if the process is interrupted.
class TempFileGuard {
 public:
  explicit TempFileGuard(const std::string& path) {
    if (path.size() >= sizeof(g_temp_path)) return;  // too long to register: no cleanup on a signal
    std::memcpy(g_temp_path, path.c_str(), path.size() + 1);
    g_temp_registered.store(true);
    struct sigaction action {};
    action.sa_handler = RemoveTempAndReraise;
    sigemptyset(&action.sa_mask);
    for (std::size_t i = 0; i < std::size(kCleanupSignals); ++i) {
      ::sigaction(kCleanupSignals[i], nullptr, &previous_[i]);
      // Leave signals the process ignores ignored.
      if (previous_[i].sa_handler != SIG_IGN) ::sigaction(kCleanupSignals[i], &action, nullptr);
    }
    installed_ = true;
  }
  ~TempFileGuard() {
    g_temp_registered.store(false);
    if (!installed_) return;
    for (std::size_t i = 0; i < std::size(kCleanupSignals); ++i)
      ::sigaction(kCleanupSignals[i], &previous_[i], nullptr);
  }
  TempFileGuard(const TempFileGuard&) = delete;
  TempFileGuard& operator=(const TempFileGuard&) = delete;

 private:
  struct sigaction previous_[std::size(kCleanupSignals)]{};
  bool installed_ = false;
};

std::string UniqueTempName(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(path);
  std::string name = ".";
  name += p.filename().string();
  name += ".m3p-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)) + ".tmp";
  return (p.parent_path() / name).string();
}

/// Writes all of `bytes` to `fd` and flushes it to the disk; "" or the reason.
std::string WriteAll(int fd, std::string_view bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoText(errno);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) return ErrnoText(errno);
  return "";
}

}  // namespace

void CheckOutputFile(const std::string& path, const std::string& option) {
  if (path.empty()) throw InputError("command line", option, "expected a file path, got an empty one");
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (fs::is_directory(status)) throw InputError(path, option, "expected a file path, got an existing directory");
  if (fs::exists(status) && !fs::is_regular_file(status))
    throw InputError(path, option, "expected a regular file (or a new path), got a device, socket or pipe");
  const std::string dir = DirectoryOf(path);
  if (!fs::is_directory(dir, ec))
    throw InputError(path, option, "expected a path in an existing directory; '" + dir + "' does not exist");
  if (const std::string why = WritableDirectory(dir); !why.empty())
    throw InputError(path, option, "cannot create files in the directory '" + dir + "' (" + why + ")");
}

void CheckOutputDirectory(const std::string& path, const std::string& option) {
  if (path.empty()) throw InputError("command line", option, "expected a directory path, got an empty one");
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status)) throw InputError(path, option, "expected a directory, got an existing file");
    if (const std::string why = WritableDirectory(path); !why.empty())
      throw InputError(path, option, "cannot create files in this directory (" + why + ")");
    return;
  }
  const std::string parent = DirectoryOf(fs::path(path).lexically_normal().string());
  if (!fs::is_directory(parent, ec))
    throw InputError(
        path, option,
        "expected an existing directory or a new one in an existing directory; '" + parent + "' does not exist");
  if (const std::string why = WritableDirectory(parent); !why.empty())
    throw InputError(path, option, "cannot create this directory in '" + parent + "' (" + why + ")");
}

void WriteFileAtomically(const std::string& path, std::string_view bytes, const std::string& option) {
  const std::string dir = DirectoryOf(path);
  auto fail = [&](const std::string& why) { throw InputError(path, option, "cannot write the file: " + why); };
  {
    std::error_code ec;
    if (fs::is_directory(path, ec)) fail("it is a directory");
    const fs::file_status status = fs::status(path, ec);
    if (fs::exists(status) && !fs::is_regular_file(status)) fail("it is not a regular file");
  }

  // Anonymous first: nothing to clean up if the process dies while writing.
  int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd >= 0) {
    const std::string why = WriteAll(fd, bytes);
    if (!why.empty()) {
      ::close(fd);
      fail(why);
    }
    const std::string temp = UniqueTempName(path);
    const std::string proc = "/proc/self/fd/" + std::to_string(fd);
    TempFileGuard guard(temp);
    const bool linked = ::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, temp.c_str(), AT_SYMLINK_FOLLOW) == 0;
    const int link_err = errno;
    ::close(fd);
    if (linked) {
      if (::rename(temp.c_str(), path.c_str()) != 0) {
        const int err = errno;
        ::unlink(temp.c_str());
        fail(ErrnoText(err));
      }
      return;
    }
    if (link_err != ENOENT && link_err != EPERM && link_err != EXDEV && link_err != EOPNOTSUPP)
      fail(ErrnoText(link_err));
    // No /proc to link through: write again through a named file below.
  } else if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL) {
    fail(ErrnoText(errno));
  }

  const std::string temp = UniqueTempName(path);
  TempFileGuard guard(temp);
  fd = ::open(temp.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0) fail(ErrnoText(errno));
  std::string why = WriteAll(fd, bytes);
  if (::close(fd) != 0 && why.empty()) why = ErrnoText(errno);
  if (why.empty() && ::rename(temp.c_str(), path.c_str()) != 0) why = ErrnoText(errno);
  if (!why.empty()) {
    ::unlink(temp.c_str());
    fail(why);
  }
}

}  // namespace m3p
