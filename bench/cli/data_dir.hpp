#pragma once
// Where the m3p program finds its data (the report scripts): share/m3p relative to the running
// executable, so that an installed P/bin/m3p uses P/share/m3p and a build tree's m3p the build tree's
// share/m3p (links into the source tree: cmake/install.cmake). The source tree is never assumed.

#include <string>
#include <vector>

namespace m3p::cli {

/// The directory of the running executable (/proc/self/exe).
std::string ExecutableDir();

/// The data directories tried, in order: M3P_DATA_DIR if set, else <exe dir>/M3P_BIN_TO_DATA (the
/// installed layout, ../share/m3p) and <exe dir>/share/m3p (the build tree).
std::vector<std::string> DataDirCandidates();

/// The first candidate holding `relative` (e.g. "reports/study_report.py"), as a path; empty when none
/// does.
std::string FindDataFile(const std::string& relative);

}  // namespace m3p::cli
