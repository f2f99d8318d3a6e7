// FIRM roadmap files: m3p's JSON format (SaveFirmRoadmap / LoadFirmRoadmap, documented field by field
// in profiles/FIRM.md) and the import of the authors' saved roadmap (FIRMRoadMap_*.xml).
//
// The authors' file is not one XML document (it has two top-level elements, <Nodes> and <Edges>), so
// it is read with a small tolerant scanner: comments are skipped, every start tag <name a="v" .../> is
// collected with its attributes (values quoted with " or '), closing tags, declarations and text are
// ignored, and only <node> and <edge> tags are used.

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/firm/firm.hpp"

namespace m3p {

namespace {

using nlohmann::json;

constexpr const char* kFormatName = "m3p-firm-roadmap";
constexpr int kFormatVersion = 1;

json PoseJson(const Pose& p) { return json::array({p[0], p[1], p[2]}); }

json CovJson(const Mat3& c) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({c(r, 0), c(r, 1), c(r, 2)}));
  return rows;
}

// ---- JSON validation: every accessor names the field it failed on ----

class JsonReader {
 public:
  explicit JsonReader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(const std::string& field, const std::string& expected) const {
    throw InputError(path_, field, expected);
  }

  const json& Member(const json& object, const std::string& key, const std::string& field) const {
    if (!object.is_object()) Fail(field, "an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(field + key, "a value (the field is missing)");
    return *it;
  }
  double Number(const json& object, const std::string& key, const std::string& field) const {
    const json& v = Member(object, key, field);
    if (!v.is_number() || !std::isfinite(v.get<double>())) Fail(field + key, "a finite number");
    return v.get<double>();
  }
  int Integer(const json& object, const std::string& key, const std::string& field, int min) const {
    const json& v = Member(object, key, field);
    if (!v.is_number_integer() || v.get<long long>() < min || v.get<long long>() > std::numeric_limits<int>::max())
      Fail(field + key, "an integer >= " + std::to_string(min));
    return v.get<int>();
  }
  bool Boolean(const json& object, const std::string& key, const std::string& field) const {
    const json& v = Member(object, key, field);
    if (!v.is_boolean()) Fail(field + key, "true or false");
    return v.get<bool>();
  }
  const json& Array(const json& object, const std::string& key, const std::string& field) const {
    const json& v = Member(object, key, field);
    if (!v.is_array()) Fail(field + key, "an array");
    return v;
  }
  /// A fixed-size array of finite numbers.
  void Numbers(const json& v, std::size_t n, const std::string& field, double* out) const {
    if (!v.is_array() || v.size() != n) Fail(field, "an array of " + std::to_string(n) + " numbers");
    for (std::size_t i = 0; i < n; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        Fail(field, "an array of " + std::to_string(n) + " finite numbers");
      out[i] = v[i].get<double>();
    }
  }

 private:
  std::string path_;
};

class TagReader {
 public:
  TagReader(const XmlTag& tag, const std::string& source) : tag_(tag), source_(source) {}

  double Number(std::string_view key) const {
    std::string_view text = Raw(key);
    while (!text.empty() && IsXmlSpace(text.front())) text.remove_prefix(1);
    while (!text.empty() && IsXmlSpace(text.back())) text.remove_suffix(1);
    if (!text.empty() && text.front() == '+') text.remove_prefix(1);
    double value = 0.0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(value))
      Fail(key, "a finite number, got '" + std::string(Raw(key)) + "'");
    return value;
  }
  int Integer(std::string_view key) const {
    const double v = Number(key);
    if (v != std::floor(v) || std::abs(v) > 1e9) Fail(key, "an integer, got '" + std::string(Raw(key)) + "'");
    return static_cast<int>(v);
  }

 private:
  [[noreturn]] void Fail(std::string_view key, const std::string& expected) const {
    throw InputError(source_, "line " + std::to_string(tag_.line) + ": " + tag_.name + "." + std::string(key),
                     expected);
  }
  std::string_view Raw(std::string_view key) const {
    for (const auto& [k, v] : tag_.attributes)
      if (k == key) return v;
    Fail(key, "the attribute (it is missing)");
  }

  const XmlTag& tag_;
  const std::string& source_;
};

}  // namespace

void SaveFirmRoadmap(const FirmRoadmap& roadmap, const std::string& path, const std::string& scenario_name) {
  json j;
  j["format"] = kFormatName;
  j["version"] = kFormatVersion;
  j["scenario"] = scenario_name;
  json nodes = json::array();
  for (const FirmNode& n : roadmap.nodes) {
    nodes.push_back({{"pose", PoseJson(n.pose)},
                     {"covariance", CovJson(n.stationary_cov)},
                     {"observable", n.observable},
                     {"visible_landmarks", n.visible_landmarks}});
  }
  json edges = json::array();
  for (const FirmEdge& e : roadmap.edges) {
    edges.push_back({{"from", e.from},
                     {"to", e.to},
                     {"cost", e.cost},
                     {"success_prob", e.success_prob},
                     {"runs", e.runs},
                     {"length_m", e.length_m},
                     {"nominal_steps", e.nominal_steps}});
  }
  j["nodes"] = std::move(nodes);
  j["edges"] = std::move(edges);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path, "", "cannot open the file for writing");
  out << j.dump(1) << "\n";
  if (!out) throw InputError(path, "", "cannot write the file");
}

FirmRoadmap LoadFirmRoadmap(const std::string& path, std::string* scenario_name) {
  const std::string text = ReadTextFile(path);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(path, "", std::string("valid JSON (") + e.what() + ")");
  }
  const JsonReader r(path);
  if (!j.is_object()) r.Fail("", "a JSON object");
  const json& format = r.Member(j, "format", "");
  if (!format.is_string() || format.get<std::string>() != kFormatName)
    r.Fail("format", std::string("\"") + kFormatName + "\"");
  if (r.Integer(j, "version", "", 0) != kFormatVersion) r.Fail("version", std::to_string(kFormatVersion));
  const json& scenario = r.Member(j, "scenario", "");
  if (!scenario.is_string()) r.Fail("scenario", "a string");

  FirmRoadmap rm;
  const json& nodes = r.Array(j, "nodes", "");
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::string field = "nodes[" + std::to_string(i) + "].";
    const json& n = nodes[i];
    FirmNode node;
    r.Numbers(r.Member(n, "pose", field), 3, field + "pose", node.pose.data());
    const json& cov = r.Member(n, "covariance", field);
    if (!cov.is_array() || cov.size() != 3) r.Fail(field + "covariance", "3 rows of 3 numbers");
    for (int row = 0; row < 3; ++row) {
      double v[3];
      r.Numbers(cov[row], 3, field + "covariance[" + std::to_string(row) + "]", v);
      for (int c = 0; c < 3; ++c) node.stationary_cov(row, c) = v[c];
    }
    node.observable = r.Boolean(n, "observable", field);
    node.visible_landmarks = r.Integer(n, "visible_landmarks", field, 0);
    rm.nodes.push_back(node);
  }
  const json& edges = r.Array(j, "edges", "");
  const int n_nodes = static_cast<int>(rm.nodes.size());
  for (std::size_t i = 0; i < edges.size(); ++i) {
    const std::string field = "edges[" + std::to_string(i) + "].";
    const json& e = edges[i];
    FirmEdge edge;
    edge.from = r.Integer(e, "from", field, 0);
    edge.to = r.Integer(e, "to", field, 0);
    if (edge.from >= n_nodes) r.Fail(field + "from", "a node index < " + std::to_string(n_nodes));
    if (edge.to >= n_nodes) r.Fail(field + "to", "a node index < " + std::to_string(n_nodes));
    edge.cost = r.Number(e, "cost", field);
    edge.success_prob = r.Number(e, "success_prob", field);
    if (edge.success_prob < 0.0 || edge.success_prob > 1.0) r.Fail(field + "success_prob", "a probability in [0, 1]");
    edge.runs = r.Integer(e, "runs", field, 0);
    edge.length_m = r.Number(e, "length_m", field);
    if (edge.length_m < 0.0) r.Fail(field + "length_m", "a length >= 0");
    edge.nominal_steps = r.Integer(e, "nominal_steps", field, 0);
    rm.edges.push_back(edge);
  }
  rm.Index();
  if (scenario_name != nullptr) *scenario_name = scenario.get<std::string>();
  return rm;
}

// Node ids need not be contiguous: nodes take indices in file order and edges are mapped through their
// ids. Covariance = (c11 .. c33); observable = trace > 0 (the file stores zeros for nodes without a
// stationary covariance); visible_landmarks is not in the file (0). Edges: successProb and cost as
// stored, runs = 0 and nominal_steps = 0 (unknown), length_m = the straight-line distance of the nodes.
FirmRoadmap ImportAuthorsFirmRoadmap(const std::string& path) {
  const std::vector<XmlTag> tags = ScanXmlTags(ReadTextFile(path), path);
  FirmRoadmap rm;
  std::map<int, int> index_of_id;
  static constexpr const char* kCov[3][3] = {{"c11", "c12", "c13"}, {"c21", "c22", "c23"}, {"c31", "c32", "c33"}};
  for (const XmlTag& tag : tags) {
    if (tag.name != "node") continue;
    const TagReader r(tag, path);
    const int id = r.Integer("id");
    if (!index_of_id.emplace(id, static_cast<int>(rm.nodes.size())).second)
      throw InputError(path, "line " + std::to_string(tag.line) + ": node.id",
                       "a unique id (" + std::to_string(id) + " repeats)");
    FirmNode node;
    node.pose = Pose(r.Number("x"), r.Number("y"), WrapAngle(r.Number("theta")));
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 3; ++c) node.stationary_cov(row, c) = r.Number(kCov[row][c]);
    node.observable = node.stationary_cov.trace() > 0.0;
    node.visible_landmarks = 0;
    rm.nodes.push_back(node);
  }
  for (const XmlTag& tag : tags) {
    if (tag.name != "edge") continue;
    const TagReader r(tag, path);
    const auto node_index = [&](const char* key) {
      const int id = r.Integer(key);
      const auto it = index_of_id.find(id);
      if (it == index_of_id.end())
        throw InputError(path, "line " + std::to_string(tag.line) + ": edge." + key,
                         "the id of a <node> (" + std::to_string(id) + " is none)");
      return it->second;
    };
    FirmEdge edge;
    edge.from = node_index("startVertexID");
    edge.to = node_index("endVertexID");
    edge.success_prob = r.Number("successProb");
    if (edge.success_prob < 0.0 || edge.success_prob > 1.0)
      throw InputError(path, "line " + std::to_string(tag.line) + ": edge.successProb", "a probability in [0, 1]");
    edge.cost = r.Number("cost");
    edge.runs = 0;
    edge.length_m = (Position(rm.nodes[edge.from].pose) - Position(rm.nodes[edge.to].pose)).norm();
    edge.nominal_steps = 0;
    rm.edges.push_back(edge);
  }
  rm.Index();
  return rm;
}

}  // namespace m3p
