// The layers of m3p, checked on the source tree (no build system can forget them): the folders of
// core/m3p/ form a strict order, and a file may include only its own folder and the folders below
// it. No header include cycle; no TBB in core/ (parallel/ is the only TBB user); parallel/ builds on
// core's common/ only.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

// Lowest first: a folder may include the folders before it.
const std::vector<std::string> kCoreLayers = {"common", "geometry", "models",   "belief",
                                              "planning", "scenario", "firm", "sim"};

int Rank(const std::string& folder) {
  for (std::size_t i = 0; i < kCoreLayers.size(); ++i)
    if (kCoreLayers[i] == folder) return static_cast<int>(i);
  return -1;
}

struct Include {
  std::string file;  // relative to the source root
  int line;
  std::string target;  // "m3p/<folder>/<name>"
};

std::vector<Include> Includes(const fs::path& root, const fs::path& dir) {
  std::vector<Include> out;
  const std::regex quoted(R"re(^\s*#\s*include\s*"(m3p/[^"]+)")re");
  for (const auto& e : fs::recursive_directory_iterator(root / dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = e.path().extension().string();
    if (ext != ".hpp" && ext != ".cpp") continue;
    std::ifstream in(e.path());
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
      ++n;
      std::smatch m;
      if (std::regex_search(line, m, quoted))
        out.push_back({fs::relative(e.path(), root).string(), n, m[1].str()});
    }
  }
  return out;
}

std::string FolderOf(const std::string& path_in_m3p) {  // "m3p/belief/x.hpp" -> "belief"
  const std::size_t a = path_in_m3p.find('/');
  const std::size_t b = path_in_m3p.find('/', a + 1);
  return path_in_m3p.substr(a + 1, b - a - 1);
}

const fs::path kRoot = M3P_SOURCE_DIR;

}  // namespace

TEST(Layers, CoreFoldersIncludeOnlyLowerLayers) {
  std::vector<std::string> violations;
  std::set<std::string> folders;
  for (const auto& e : fs::directory_iterator(kRoot / "core/m3p"))
    if (e.is_directory()) folders.insert(e.path().filename().string());
  for (const std::string& f : folders) EXPECT_GE(Rank(f), 0) << "core/m3p/" << f << " has no place in kCoreLayers";
  for (const Include& inc : Includes(kRoot, "core/m3p")) {
    const std::string from = FolderOf(fs::path(inc.file).lexically_relative("core").string());
    const std::string to = FolderOf(inc.target);
    if (Rank(to) > Rank(from))
      violations.push_back(inc.file + ":" + std::to_string(inc.line) + " (" + from + ") includes " + inc.target +
                           " (" + to + ", a higher layer)");
  }
  std::ostringstream all;
  for (const std::string& v : violations) all << "\n  " << v;
  EXPECT_TRUE(violations.empty()) << "layer violations:" << all.str();
}

TEST(Layers, NoHeaderIncludeCycle) {
  std::map<std::string, std::vector<std::string>> edges;  // header -> headers it includes
  for (const Include& inc : Includes(kRoot, "core/m3p")) {
    if (fs::path(inc.file).extension() != ".hpp") continue;
    edges["m3p/" + fs::path(inc.file).lexically_relative("core/m3p").string()].push_back(inc.target);
  }
  std::map<std::string, int> state;  // 0 new, 1 on the stack, 2 done
  std::vector<std::string> stack, cycle;
  std::function<bool(const std::string&)> visit = [&](const std::string& h) {
    state[h] = 1;
    stack.push_back(h);
    for (const std::string& t : edges[h]) {
      if (state[t] == 1) {
        cycle.assign(std::find(stack.begin(), stack.end(), t), stack.end());
        cycle.push_back(t);
        return true;
      }
      if (state[t] == 0 && visit(t)) return true;
    }
    stack.pop_back();
    state[h] = 2;
    return false;
  };
  for (const auto& [h, targets] : edges) {
    if (state[h] == 0 && visit(h)) break;
  }
  std::string text;
  for (const std::string& h : cycle) text += (text.empty() ? "" : " -> ") + h;
  EXPECT_TRUE(cycle.empty()) << "include cycle: " << text;
}

TEST(Layers, OnlyParallelKnowsTbb) {
  const std::regex tbb(R"re(^\s*#\s*include\s*<(tbb|oneapi)/)re");
  for (const std::string dir : {"core"}) {
    for (const auto& e : fs::recursive_directory_iterator(kRoot / dir)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path());
      std::string line;
      while (std::getline(in, line)) EXPECT_FALSE(std::regex_search(line, tbb)) << e.path() << ": " << line;
    }
  }
  for (const Include& inc : Includes(kRoot, "parallel"))
    if (FolderOf(inc.target) != "common" && FolderOf(inc.target) != "parallel")
      ADD_FAILURE() << inc.file << ":" << inc.line << " includes " << inc.target
                    << " (parallel/ builds on core's common/ only)";
}
