#pragma once
// Output files that are checked before any work and written atomically.
//
// WriteFileAtomically never leaves a partial target nor a temporary file behind: the bytes go to an
// anonymous file in the target's directory (Linux O_TMPFILE: it has no name, so a process killed while
// writing leaves nothing), which then gets a unique hidden name beside the target for the instant of the
// rename(2) over it. Where O_TMPFILE is not supported, the temporary file is named from the start
// (".NAME.m3p-PID-N.tmp" beside the target) and removed on failure and on SIGINT, SIGTERM and SIGHUP;
// only SIGKILL during that write can leave it. The target is thus either untouched or complete.
//
// The checks let a command refuse an output it cannot write before it spends minutes computing: they
// name the option (`--json`) and say whether the path is a directory, its directory is missing, or the
// directory is not writable (probed by creating and dropping an anonymous file there).
//
// Thread safety: WriteFileAtomically may be called from one thread at a time (it installs signal
// handlers for the duration of a named temporary file).

#include <string>
#include <string_view>

namespace m3p {

/// InputError(path, option, ...) unless `path` can be written as a file: not a directory nor a device,
/// its directory exists and is writable.
void CheckOutputFile(const std::string& path, const std::string& option);

/// InputError(path, option, ...) unless `path` is a writable directory, or does not exist and can be
/// created (its parent exists and is writable).
void CheckOutputDirectory(const std::string& path, const std::string& option);

/// Writes `bytes` to `path` atomically (see the file comment). InputError(path, option, ...) when it
/// cannot; the target is then untouched.
void WriteFileAtomically(const std::string& path, std::string_view bytes, const std::string& option);

}  // namespace m3p
