#include "m3p/planning/path_processing.hpp"

#include <stdexcept>

namespace m3p {

std::vector<Pose> ShortcutPostProcessor::Process(const std::vector<Pose>& path, const PlanValidity& validity) const {
  if (path.size() <= 2) return path;
  std::vector<Pose> out{path.front()};
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t next = i + 1;
    for (std::size_t j = path.size() - 1; j > i + 1; --j) {
      if (validity.MotionValid(Position(path[i]), Position(path[j]))) {
        next = j;
        break;
      }
    }
    out.push_back(path[next]);
    i = next;
  }
  return out;
}

std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name) {
  if (name == "none") return std::make_unique<IdentityPostProcessor>();
  if (name == "shortcut") return std::make_unique<ShortcutPostProcessor>();
  throw std::invalid_argument("unknown path post-processor '" + name + "' (expected none or shortcut)");
}

}  // namespace m3p
