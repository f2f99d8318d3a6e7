// FIRM roadmap files: m3p's JSON format (SaveFirmRoadmap / LoadFirmRoadmap, documented field by field
// in profiles/FIRM.md) and the import of the authors' saved roadmap (FIRMRoadMap_*.xml), read with the
// tolerant tag scanner of common/tolerant_xml.hpp (the file is not one XML document: <Nodes> and <Edges>
// are both top-level). LoadFirmRoadmapFor adds the checks that a roadmap belongs to the scenario it is
// loaded into.

#include <Eigen/Eigenvalues>
#include <charconv>
#include <cmath>
#include <filesystem>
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
#include "m3p/common/format.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/common/output_file.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

namespace {

using nlohmann::json;

constexpr const char* kFormatName = "m3p-firm-roadmap";
constexpr int kFormatVersion = 2;
constexpr double kAuthorsNodeToleranceM =
    0.05;  ///< see CheckNodesInWorld  ///< 2: scenario_fingerprint; 1 (still read): the scenario name only

json PoseJson(const Pose& p) { return json::array({p[0], p[1], p[2]}); }

json CovJson(const Mat3& c) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) rows.push_back(json::array({c(r, 0), c(r, 1), c(r, 2)}));
  return rows;
}

/// "" when `cov` is a usable stationary covariance (symmetric, positive semi-definite), else what it is.
/// Both hold up to the rounding of values printed with 6 significant digits, as the authors' files are:
/// their near-singular covariances come out with eigenvalues down to -4e-7 of the largest entry (the
/// Monte Carlo factorisation clamps such eigenvalues to 0).
std::string CovarianceProblem(const Mat3& cov) {
  const double scale = cov.cwiseAbs().maxCoeff();
  if ((cov - cov.transpose()).cwiseAbs().maxCoeff() > 1e-6 * scale) return "it is not symmetric";
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov, Eigen::EigenvaluesOnly);
  if (eig.eigenvalues().minCoeff() < -1e-5 * scale)
    return "it is not positive semi-definite (eigenvalue " + Num(eig.eigenvalues().minCoeff()) + ")";
  return "";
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
    // An unsigned integer above LLONG_MAX would wrap in get<long long>().
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<unsigned long long>() > 1ull << 31) ||
        v.get<long long>() < min || v.get<long long>() > std::numeric_limits<int>::max())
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

/// Reads the attributes of one tag of the authors' roadmap as their reader did (sscanf "%lf": the numeric
/// prefix, with a warning naming the line when there is more), refusing non-finite values.
class TagReader {
 public:
  TagReader(const XmlTag& tag, const std::string& source) : tag_(tag), source_(source) {}

  double Number(std::string_view key) const {
    const XmlAttribute& a = Attribute(key);
    if (!a.has_value) {
      WarnAboutInput(source_, "line " + std::to_string(a.line) + ": " + tag_.name + "." + std::string(key) +
                                  " has no value; read as 0, as the authors' reader did");
      return 0.0;
    }
    const std::optional<AtofNumber> n = ParseDoubleAsAtof(a.value);
    if (!n || !std::isfinite(n->value)) Fail(key, "a finite number, got '" + a.value + "'");
    if (!n->exact)
      WarnAboutInput(source_, "line " + std::to_string(a.line) + ": " + tag_.name + "." + std::string(key) + " = '" +
                                  a.value + "' read as " + Num(n->value) +
                                  ", its numeric prefix, as the authors' reader did");
    return n->value;
  }
  int Integer(std::string_view key) const {
    const double v = Number(key);
    if (v != std::floor(v) || std::abs(v) > 1e9) Fail(key, "an integer, got '" + Attribute(key).value + "'");
    return static_cast<int>(v);
  }
  [[noreturn]] void Fail(std::string_view key, const std::string& expected) const {
    throw InputError(source_, "line " + std::to_string(tag_.line) + ": " + tag_.name + "." + std::string(key),
                     expected);
  }

 private:
  const XmlAttribute& Attribute(std::string_view key) const {
    if (const XmlAttribute* a = tag_.FindAttribute(key)) return *a;
    Fail(key, "the attribute (it is missing)");
  }

  const XmlTag& tag_;
  const std::string& source_;
};

void CheckRoadmapSize(const std::string& path, std::size_t nodes, std::size_t edges, const std::string& node_field,
                      const std::string& edge_field) {
  if (nodes > limits::kMaxRoadmapNodes)
    throw InputError(path, node_field,
                     "at most " + std::to_string(limits::kMaxRoadmapNodes) + " nodes, got " + std::to_string(nodes));
  if (edges > limits::kMaxRoadmapEdges)
    throw InputError(path, edge_field,
                     "at most " + std::to_string(limits::kMaxRoadmapEdges) + " edges, got " + std::to_string(edges));
}

/// Every node's robot disk inside the bounds and free of the obstacles; the error names the node (by its
/// index, and by `node_names[i]` when given, e.g. the authors' ids and lines). `tolerance_m`: the disk
/// checked is smaller by this much, and a node within it only draws a warning (the authors checked their
/// robot mesh, a polygon inside m3p's disk, with FCL: one node of their six_corridor roadmap lies 1.1 cm
/// inside m3p's disk of a wall).
void CheckNodesInWorld(const FirmRoadmap& roadmap, const std::string& path, const Scenario& scenario,
                       const std::vector<std::string>& node_names, double tolerance_m) {
  const CollisionMap map(scenario.world);
  const double r = scenario.robot_radius_m;
  const double r_strict = std::max(0.5 * r, r - tolerance_m);
  for (std::size_t i = 0; i < roadmap.nodes.size(); ++i) {
    const Pose& p = roadmap.nodes[i].pose;
    if (map.IsDiskFree(Position(p), r)) continue;
    const std::string name = i < node_names.size() ? node_names[i] : "nodes[" + std::to_string(i) + "]";
    const std::string at = "(" + Num(p.x()) + ", " + Num(p.y()) + ")";
    if (r_strict < r && map.IsDiskFree(Position(p), r_strict)) {
      WarnAboutInput(path, name + " at " + at + ": the robot disk (radius " + Num(r) + " m) touches an obstacle of " +
                               scenario.name + " by less than " + Num(tolerance_m) +
                               " m; the robot may collide near this node");
      continue;
    }
    const Bounds& b = scenario.world.bounds;
    const bool inside = p.x() - r >= b.x_min && p.x() + r <= b.x_max && p.y() - r >= b.y_min && p.y() + r <= b.y_max;
    throw InputError(path, name,
                     "a node whose robot disk (radius " + Num(r) + " m) is " +
                         (inside ? "collision free" : "inside the bounds") + " in " + scenario.name + " (" +
                         scenario.source + "); at " + at + " it is " + (inside ? "in collision" : "outside") +
                         ": is this the roadmap of another world?");
  }
}

}  // namespace

std::string FirmRoadmapToJson(const FirmRoadmap& roadmap, const Scenario& scenario) {
  json j;
  j["format"] = kFormatName;
  j["version"] = kFormatVersion;
  j["scenario"] = scenario.name;
  j["scenario_fingerprint"] = ScenarioGeometryFingerprint(scenario);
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
                     {"collision_prob", e.collision_prob},
                     {"runs", e.runs},
                     {"length_m", e.length_m},
                     {"nominal_steps", e.nominal_steps}});
  }
  j["nodes"] = std::move(nodes);
  j["edges"] = std::move(edges);
  return j.dump(1) + "\n";
}

void SaveFirmRoadmap(const FirmRoadmap& roadmap, const std::string& path, const Scenario& scenario,
                     const std::string& option) {
  WriteFileAtomically(path, FirmRoadmapToJson(roadmap, scenario), option);
}

FirmRoadmap LoadFirmRoadmap(const std::string& path, RoadmapFileInfo* info) {
  return ParseFirmRoadmapJson(ReadTextFile(path, limits::kMaxDataFileBytes), path, info);
}

FirmRoadmap ParseFirmRoadmapJson(const std::string& text, const std::string& path, RoadmapFileInfo* info) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(path, "", std::string("valid JSON (") + e.what() + ")");
  }
  const JsonReader r(path);
  if (!j.is_object()) r.Fail("", "a JSON object");
  const json& format = r.Member(j, "format", "");
  if (!format.is_string() || format.get<std::string>() != kFormatName)
    r.Fail("format", std::string("\"") + kFormatName + "\"");
  const int version = r.Integer(j, "version", "", 0);
  if (version != 1 && version != kFormatVersion) r.Fail("version", "1 or " + std::to_string(kFormatVersion));
  const json& scenario = r.Member(j, "scenario", "");
  if (!scenario.is_string()) r.Fail("scenario", "a string");
  std::string fingerprint;
  if (version >= 2) {
    const json& f = r.Member(j, "scenario_fingerprint", "");
    if (!f.is_string()) r.Fail("scenario_fingerprint", "a string");
    fingerprint = f.get<std::string>();
  }

  FirmRoadmap rm;
  const json& nodes = r.Array(j, "nodes", "");
  const json& edges = r.Array(j, "edges", "");
  CheckRoadmapSize(path, nodes.size(), edges.size(), "nodes", "edges");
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
    if (const std::string why = CovarianceProblem(node.stationary_cov); !why.empty())
      r.Fail(field + "covariance", "a symmetric positive semi-definite matrix; " + why);
    node.observable = r.Boolean(n, "observable", field);
    node.visible_landmarks = r.Integer(n, "visible_landmarks", field, 0);
    rm.nodes.push_back(node);
  }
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
    if (edge.cost < 0.0) r.Fail(field + "cost", "a cost >= 0");
    edge.success_prob = r.Number(e, "success_prob", field);
    if (edge.success_prob < 0.0 || edge.success_prob > 1.0) r.Fail(field + "success_prob", "a probability in [0, 1]");
    // Optional (files written before it existed): unknown, every failure counts as a collision.
    edge.collision_prob = 1.0 - edge.success_prob;
    if (e.contains("collision_prob")) {
      edge.collision_prob = r.Number(e, "collision_prob", field);
      if (edge.collision_prob < 0.0 || edge.collision_prob > 1.0 - edge.success_prob + 1e-12)
        r.Fail(field + "collision_prob", "a probability in [0, 1 - success_prob]");
    }
    edge.runs = r.Integer(e, "runs", field, 0);
    edge.length_m = r.Number(e, "length_m", field);
    if (edge.length_m < 0.0) r.Fail(field + "length_m", "a length >= 0");
    edge.nominal_steps = r.Integer(e, "nominal_steps", field, 0);
    rm.edges.push_back(edge);
  }
  rm.Index();
  if (info != nullptr) {
    info->version = version;
    info->scenario = scenario.get<std::string>();
    info->geometry_fingerprint = fingerprint;
  }
  return rm;
}

// Node ids need not be contiguous: nodes take indices in file order and edges are mapped through their
// ids. Covariance = (c11 .. c33); observable = trace > 0 (the file stores zeros for nodes without a
// stationary covariance); visible_landmarks is not in the file (0). Edges: successProb and cost as
// stored, runs = 0 and nominal_steps = 0 (unknown), length_m = the straight-line distance of the nodes.
FirmRoadmap ImportAuthorsFirmRoadmap(const std::string& path) {
  return ParseAuthorsFirmRoadmap(ReadTextFile(path, limits::kMaxDataFileBytes), path);
}

FirmRoadmap ParseAuthorsFirmRoadmap(const std::string& text, const std::string& path) {
  const std::vector<XmlTag> tags = ScanXmlTags(text, path);
  std::size_t node_tags = 0, edge_tags = 0;
  for (const XmlTag& tag : tags) {
    node_tags += tag.name == "node" ? 1 : 0;
    edge_tags += tag.name == "edge" ? 1 : 0;
  }
  CheckRoadmapSize(path, node_tags, edge_tags, "node", "edge");
  FirmRoadmap rm;
  std::map<int, int> index_of_id;
  static constexpr const char* kCov[3][3] = {{"c11", "c12", "c13"}, {"c21", "c22", "c23"}, {"c31", "c32", "c33"}};
  for (const XmlTag& tag : tags) {
    if (tag.name != "node") continue;
    const TagReader r(tag, path);
    const int id = r.Integer("id");
    if (!index_of_id.emplace(id, static_cast<int>(rm.nodes.size())).second)
      r.Fail("id", "a unique id (" + std::to_string(id) + " repeats)");
    FirmNode node;
    node.pose = Pose(r.Number("x"), r.Number("y"), WrapAngle(r.Number("theta")));
    for (int row = 0; row < 3; ++row)
      for (int c = 0; c < 3; ++c) node.stationary_cov(row, c) = r.Number(kCov[row][c]);
    if (const std::string why = CovarianceProblem(node.stationary_cov); !why.empty())
      r.Fail("c11", "a symmetric positive semi-definite covariance c11..c33; " + why);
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
      if (it == index_of_id.end()) r.Fail(key, "the id of a <node> (" + std::to_string(id) + " is none)");
      return it->second;
    };
    FirmEdge edge;
    edge.from = node_index("startVertexID");
    edge.to = node_index("endVertexID");
    edge.success_prob = r.Number("successProb");
    if (edge.success_prob < 0.0 || edge.success_prob > 1.0) r.Fail("successProb", "a probability in [0, 1]");
    edge.cost = r.Number("cost");
    if (edge.cost < 0.0) r.Fail("cost", "a cost >= 0");
    edge.collision_prob = 1.0 - edge.success_prob;  // the authors' files do not say why an edge failed
    edge.runs = 0;
    edge.length_m = (Position(rm.nodes[edge.from].pose) - Position(rm.nodes[edge.to].pose)).norm();
    edge.nominal_steps = 0;
    rm.edges.push_back(edge);
  }
  rm.Index();
  return rm;
}

FirmRoadmap LoadFirmRoadmapFor(const std::string& path, const Scenario& scenario) {
  const bool authors = std::filesystem::path(path).extension() == ".xml";
  return ParseFirmRoadmapFor(ReadTextFile(path, limits::kMaxDataFileBytes), path, authors, scenario);
}

FirmRoadmap ParseFirmRoadmapFor(const std::string& text, const std::string& path, bool authors,
                                const Scenario& scenario) {
  std::vector<std::string> node_names;
  FirmRoadmap rm;
  if (authors) {
    rm = ParseAuthorsFirmRoadmap(text, path);
    // Name nodes as the file does: by id and line.
    for (const XmlTag& tag : ScanXmlTags(text, path))
      if (tag.name == "node")
        node_names.push_back("line " + std::to_string(tag.line) + ": node " +
                             (tag.Find("id") ? "id=" + *tag.Find("id") : std::string("without id")));
  } else {
    RoadmapFileInfo info;
    rm = ParseFirmRoadmapJson(text, path, &info);
    if (info.scenario != scenario.name)
      throw InputError(path, "scenario",
                       "a roadmap saved for the scenario '" + scenario.name + "' (" + scenario.source +
                           "), got one saved for '" + info.scenario + "'");
    const std::string fingerprint = ScenarioGeometryFingerprint(scenario);
    if (info.version >= 2 && info.geometry_fingerprint != fingerprint)
      throw InputError(
          path, "scenario_fingerprint",
          "the geometry fingerprint " + fingerprint + " of " + scenario.name + " (" + scenario.source + "), got " +
              info.geometry_fingerprint +
              ": the roadmap was built for a world with other obstacles, bounds, landmarks or robot radius");
    if (info.version < 2)
      WarnAboutInput(path,
                     "a version 1 roadmap file has no geometry fingerprint; only its scenario name and its "
                     "nodes are checked against " +
                         scenario.source);
  }
  // m3p's own roadmaps were built with its disk model: no tolerance.
  CheckNodesInWorld(rm, path, scenario, node_names, authors ? kAuthorsNodeToleranceM : 0.0);
  return rm;
}

}  // namespace m3p
