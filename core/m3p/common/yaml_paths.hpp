#pragma once
// Field paths and node descriptions for the error messages of the YAML readers (scenarios, study
// profiles): "world.obstacles[3].polygon: expected ..., got a mapping".

#include <cstddef>
#include <string>
#include <string_view>

#include <yaml-cpp/yaml.h>

namespace m3p::yaml_paths {

/// "parent.key" (or "key" at the top).
inline std::string Child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

/// "path[i]".
inline std::string Index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

/// What a node holds, for "got ..." in messages.
inline std::string Describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Scalar:
      return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    default:
      return "nothing";
  }
}

}  // namespace m3p::yaml_paths
