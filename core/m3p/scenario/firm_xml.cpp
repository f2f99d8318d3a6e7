// Import of the authors' FIRM-OMPL setup files (Setup*.xml and the OBJ meshes they name).
//
// Their XML is not well formed (TinyXML accepted it): attribute values may be unquoted (`x = 7.0`), '=' may
// have spaces around it, there are several top-level elements, and a comment may contain "<!--" (the first
// "-->" closes it). A full XML parser rejects such files, so they are read with m3p's tolerant tag
// scanner (common/tolerant_xml.hpp). The importer looks tags up by name only (the first one, or all of
// them for landmarks).
//
// As tolerant as the authors' reader (TinyXML's QueryDoubleAttribute, i.e. sscanf "%lf", like atof), and
// saying so with a warning naming the line: a number with trailing junk ("18.0.0", "3..0") is its numeric
// prefix; an attribute without a value (`<landmark id =  x = 7.0 .../>`) is 0. Defaults where the authors'
// code had them: eta_rd, eta_thetad (0, the initial values of their reader) and, for the setup files
// written before their reader took them from the file, camera_range 2.5 m and camera_half_fov 10 degrees
// (ompl::magic::CAMERA_DETECTION_RANGE and CAMERA_HALF_FIELD_OF_VIEW of their CamAruco2DObservationModel).
// Observation and motion models other than CamAruco2DObservationModel and UnicycleMotionModel are named
// in a clear refusal. Choices documented in profiles/SCENARIOS.md.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

namespace {

namespace fs = std::filesystem;

std::string Line(int line) { return "line " + std::to_string(line); }

// ---- OBJ meshes ------------------------------------------------------------------------------

struct ObjMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<int> vertex_lines;        ///< line of each vertex
  std::vector<std::vector<int>> faces;  ///< 0-based vertex indices, in file order
  std::vector<int> face_lines;
};

/// Reads the 'v' and 'f' lines of an OBJ text; every other statement is ignored. `path` names it in errors.
ObjMesh ParseObj(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  ObjMesh mesh;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    std::istringstream words(line);
    std::string keyword;
    if (!(words >> keyword)) continue;
    const std::string where = Line(line_no);
    if (keyword == "v") {
      Eigen::Vector3d v;
      for (int k = 0; k < 3; ++k) {
        std::string word;
        const std::optional<double> x = (words >> word) ? ParseDouble(word) : std::nullopt;
        if (!x) throw InputError(path, where, "expected 'v x y z' with three numbers, got '" + line + "'");
        v[k] = *x;
      }
      mesh.vertices.push_back(v);
      mesh.vertex_lines.push_back(line_no);
    } else if (keyword == "f") {
      std::vector<int> face;
      std::string word;
      while (words >> word) {
        // "a", "a/b", "a//c" or "a/b/c": the vertex index is the part before the first '/'.
        const std::optional<int> index = ParseInt(std::string_view(word).substr(0, word.find('/')));
        if (!index || *index == 0)
          throw InputError(path, where, "expected a non-zero vertex index, got '" + word + "'");
        // Negative indices count back from the last vertex read so far.
        const int resolved = *index > 0 ? *index - 1 : static_cast<int>(mesh.vertices.size()) + *index;
        if (resolved < 0) throw InputError(path, where, "vertex index " + word + " refers before the first vertex");
        face.push_back(resolved);
      }
      if (face.size() < 3) throw InputError(path, where, "expected a face with at least 3 vertices");
      mesh.faces.push_back(std::move(face));
      mesh.face_lines.push_back(line_no);
    }
  }
  if (mesh.vertices.empty()) throw InputError(path, "", "expected vertices ('v x y z' lines), found none");
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (const int index : mesh.faces[f])
      if (index >= static_cast<int>(mesh.vertices.size()))
        throw InputError(path, Line(mesh.face_lines[f]),
                         "expected vertex indices up to " + std::to_string(mesh.vertices.size()) + ", got " +
                             std::to_string(index + 1));
  return mesh;
}

// ---- The setup file --------------------------------------------------------------------------

/// Looks up tags and attributes of one setup file; errors name the file, "<Element>.<attribute>"
/// and the line; warnings about tolerated input name the line.
class SetupReader {
 public:
  SetupReader(std::string path, std::vector<XmlTag> tags) : path_(std::move(path)), tags_(std::move(tags)) {}

  const std::string& path() const { return path_; }
  const std::vector<XmlTag>& tags() const { return tags_; }

  const XmlTag* First(std::string_view name) const {
    for (const XmlTag& tag : tags_)
      if (tag.name == name) return &tag;
    return nullptr;
  }
  const XmlTag& Require(std::string_view name) const {
    if (const XmlTag* tag = First(name)) return *tag;
    throw InputError(path_, std::string(name),
                     "missing (required): expected an element <" + std::string(name) + " .../>");
  }

  const XmlAttribute& Attribute(const XmlTag& tag, std::string_view key) const {
    if (const XmlAttribute* a = tag.FindAttribute(key)) return *a;
    throw InputError(path_, Field(tag, key), "missing (required) in <" + tag.name + "> at " + Line(tag.line));
  }
  const std::string& Text(const XmlTag& tag, std::string_view key) const { return Attribute(tag, key).value; }

  /// The attribute as the authors' reader took it (see the file comment), with a warning when that
  /// differs from what the file literally says.
  double Number(const XmlTag& tag, std::string_view key) const {
    const XmlAttribute& a = Attribute(tag, key);
    if (!a.has_value) {
      Warn(a.line, Field(tag, key) + " has no value; read as 0, as the authors' atof did");
      return 0.0;
    }
    const std::optional<AtofNumber> n = ParseDoubleAsAtof(a.value);
    if (!n) throw InputError(path_, Field(tag, key), "expected a number, got '" + a.value + "' (" + Line(a.line) + ")");
    if (!n->exact)
      Warn(a.line, Field(tag, key) + " = '" + a.value + "' read as " + Num(n->value) +
                       ", its numeric prefix, as the authors' TinyXML/atof did");
    return n->value;
  }
  /// The attribute's value, or `fallback` when the attribute is absent.
  double Number(const XmlTag& tag, std::string_view key, double fallback) const {
    return tag.FindAttribute(key) ? Number(tag, key) : fallback;
  }
  int Integer(const XmlTag& tag, std::string_view key) const {
    const double v = Number(tag, key);
    if (!(v == std::floor(v) && std::abs(v) <= 1e9))
      throw InputError(path_, Field(tag, key),
                       "expected an integer, got '" + Text(tag, key) + "' (" + Line(Attribute(tag, key).line) + ")");
    return static_cast<int>(v);
  }
  Pose ReadPose(const XmlTag& tag) const {
    return Pose(Number(tag, "x"), Number(tag, "y"), WrapAngle(Number(tag, "theta")));
  }

  void Warn(int line, const std::string& message) const { WarnAboutInput(path_, Line(line) + ": " + message); }

  /// The file an attribute names: as written (relative to the working directory), else relative to
  /// the setup file's directory, else its bare file name in that directory.
  std::optional<fs::path> ResolveModel(const XmlTag& tag, std::string_view key, std::string* tried) const {
    const fs::path written(Text(tag, key));
    const fs::path dir = fs::path(path_).parent_path();
    for (const fs::path& candidate : {written, dir / written, dir / written.filename()}) {
      std::error_code ec;
      if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal();
      *tried += (tried->empty() ? "'" : ", '") + candidate.lexically_normal().string() + "'";
    }
    return std::nullopt;
  }

  static std::string Field(const XmlTag& tag, std::string_view key) { return tag.name + "." + std::string(key); }

 private:
  std::string path_;
  std::vector<XmlTag> tags_;
};

// The models the authors' setup files name; m3p implements the first of each list.
constexpr const char* kObservationModels[] = {"CamAruco2DObservationModel", "HeadingBeaconObservationModel",
                                              "TwoDBeaconObservationModel"};
constexpr const char* kMotionModels[] = {"UnicycleMotionModel", "OmnidirectionalMotionModel", "TwoDPointMotionModel"};

/// The element of the supported model; a clear refusal naming the unsupported one the file uses instead.
const XmlTag& RequireModel(const SetupReader& xml, const char* const (&models)[3], const char* what,
                           const char* m3p_model) {
  if (const XmlTag* tag = xml.First(models[0])) return *tag;
  for (const char* other : models) {
    if (const XmlTag* tag = xml.First(other))
      throw InputError(xml.path(), other,
                       std::string("unsupported ") + what + " (" + Line(tag->line) + "): m3p implements only " +
                           models[0] + " (" + m3p_model + ")");
  }
  return xml.Require(models[0]);
}

/// The sensor of the CamAruco2DObservationModel element, with the authors' defaults.
SensorParams ReadCamera(const SetupReader& xml, const XmlTag& camera) {
  SensorParams sensor;
  // Setup files written before the authors' reader took the range and the field of view from the file
  // lack them; their code then used its constants CAMERA_DETECTION_RANGE and CAMERA_HALF_FIELD_OF_VIEW.
  constexpr double kAuthorsCameraRangeM = 2.5, kAuthorsCameraHalfFovDeg = 10.0;
  auto with_default = [&](const char* key, double fallback, const char* unit) {
    if (camera.FindAttribute(key)) return xml.Number(camera, key);
    xml.Warn(camera.line, SetupReader::Field(camera, key) + " missing; using " + Num(fallback) + " " + unit +
                              ", the authors' constant from before their setup files carried it");
    return fallback;
  };
  sensor.range_m = with_default("camera_range", kAuthorsCameraRangeM, "m");
  sensor.half_fov_rad = DegToRad(with_default("camera_half_fov", kAuthorsCameraHalfFovDeg, "degrees"));
  if (const XmlAttribute* fov = camera.FindAttribute("camera_horizontal_fov"))
    xml.Warn(fov->line, SetupReader::Field(camera, "camera_horizontal_fov") + " = " + fov->value +
                            " ignored, as the authors' reader ignored it (the half field of view is camera_half_fov)");
  sensor.sigma_range_m = xml.Number(camera, "sigma_range");
  sensor.sigma_bearing_rad = DegToRad(xml.Number(camera, "sigma_angle"));
  sensor.eta_range = xml.Number(camera, "eta_rd", 0.0);
  sensor.eta_bearing = xml.Number(camera, "eta_thetad", 0.0);
  for (const char* key : {"eta_rphi", "eta_thetaphi"})
    if (const double eta = xml.Number(camera, key, 0.0); eta != 0.0)
      xml.Warn(camera.FindAttribute(key)->line,
               SetupReader::Field(camera, key) + " = " + Num(eta) +
                   " ignored: noise that grows with the viewing angle is not modelled");
  return sensor;
}

/// True when every vertex lies on the line through the first two distinct ones (within rounding).
bool AllCollinear(const std::vector<Vec2>& v) {
  std::size_t k = 1;
  while (k < v.size() && v[k] == v[0]) ++k;
  if (k == v.size()) return true;
  const Vec2 d = v[k] - v[0];
  return std::all_of(v.begin(), v.end(), [&](const Vec2& p) {
    const Vec2 e = p - v[0];
    return std::abs(d.x() * e.y() - d.y() * e.x()) <= 1e-9 * d.norm() * e.norm();
  });
}

}  // namespace

Bounds BoundsOfPolygons(const std::vector<Polygon>& polygons) {
  Bounds b;
  b.x_min = b.y_min = std::numeric_limits<double>::infinity();
  b.x_max = b.y_max = -std::numeric_limits<double>::infinity();
  for (const Polygon& polygon : polygons)
    for (const Vec2& v : polygon.vertices) {
      b.x_min = std::min(b.x_min, v.x());
      b.x_max = std::max(b.x_max, v.x());
      b.y_min = std::min(b.y_min, v.y());
      b.y_max = std::max(b.y_max, v.y());
    }
  return b;
}

std::vector<Polygon> ReadObjTopFaces(const std::string& path) {
  return ParseObjTopFaces(ReadTextFile(path, limits::kMaxDataFileBytes), path);
}

std::vector<Polygon> ParseObjTopFaces(const std::string& text, const std::string& path) {
  const ObjMesh mesh = ParseObj(text, path);
  double z_max = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : mesh.vertices) z_max = std::max(z_max, v.z());

  std::vector<Polygon> footprints;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const std::vector<int>& face = mesh.faces[f];
    const bool on_top =
        std::all_of(face.begin(), face.end(), [&](int i) { return std::abs(mesh.vertices[i].z() - z_max) < 1e-6; });
    if (!on_top) continue;
    Polygon polygon;
    polygon.name = "obj_face_" + std::to_string(f + 1);
    for (const int i : face) {
      const Eigen::Vector3d& v = mesh.vertices[i];
      if (!(std::abs(v.x()) <= limits::kMaxCoordinateM && std::abs(v.y()) <= limits::kMaxCoordinateM))
        throw InputError(path, Line(mesh.vertex_lines[i]),
                         "expected a top-face vertex (of the face at " + Line(mesh.face_lines[f]) +
                             ") with finite x and y within +-" + Num(limits::kMaxCoordinateM) + " m, got (" +
                             Num(v.x()) + ", " + Num(v.y()) + ")");
      polygon.vertices.emplace_back(v.x(), v.y());
    }
    // Faces whose vertices all lie on one line (as SketchUp leaves along some walls) cover nothing and
    // would only add spurious edges. Other faces without net area (a bow-tie) are kept, for
    // ValidateScenario to refuse.
    if (AllCollinear(polygon.vertices)) continue;
    MakeCounterClockwise(&polygon);
    footprints.push_back(std::move(polygon));
  }
  return footprints;
}

double ReadObjFootprintRadius(const std::string& path) {
  const ObjMesh mesh = ParseObj(ReadTextFile(path, limits::kMaxDataFileBytes), path);
  Eigen::Vector3d lo = mesh.vertices.front(), hi = mesh.vertices.front();
  for (const Eigen::Vector3d& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return 0.5 * std::max(hi.x() - lo.x(), hi.y() - lo.y());
}

Scenario ImportFirmSetupXml(const std::string& path) {
  return ImportFirmSetupXmlText(ReadTextFile(path, limits::kMaxScenarioFileBytes), path);
}

Scenario ImportFirmSetupXmlText(const std::string& text, const std::string& path) {
  const SetupReader xml(path, ScanXmlTags(text, path));

  Scenario s;
  s.source = path;
  s.name = fs::path(path).stem().string();

  // The models first: a file written for another sensor is refused as such, not for a missing attribute.
  const XmlTag& camera =
      RequireModel(xml, kObservationModels, "observation model", "range and bearing to landmarks with IDs");
  const XmlTag& motion = RequireModel(xml, kMotionModels, "motion model", "a unicycle");

  std::size_t landmark_tags = 0;
  for (const XmlTag& tag : xml.tags()) landmark_tags += tag.name == "landmark" ? 1 : 0;
  if (landmark_tags > limits::kMaxLandmarks)
    throw InputError(path, "landmark",
                     "expected at most " + std::to_string(limits::kMaxLandmarks) + " landmarks, got " +
                         std::to_string(landmark_tags));
  for (const XmlTag& tag : xml.tags()) {
    if (tag.name != "landmark") continue;
    Landmark landmark;
    landmark.id = xml.Integer(tag, "id");
    landmark.position = Vec2(xml.Number(tag, "x"), xml.Number(tag, "y"));
    s.landmarks.push_back(landmark);
  }
  if (s.landmarks.empty())
    throw InputError(path, "landmark", "missing (required): expected <landmark id x y/> elements");

  s.sensor = ReadCamera(xml, camera);

  s.motion.sigma_v_mps = xml.Number(motion, "sigmaV");
  s.motion.eta_v = xml.Number(motion, "etaV");
  s.motion.sigma_omega_radps = xml.Number(motion, "sigmaOmega");
  s.motion.eta_omega = xml.Number(motion, "etaOmega");
  s.motion.v_max_mps = xml.Number(motion, "max_linear_velocity");
  s.motion.omega_max_radps = xml.Number(motion, "max_angular_velocity");
  s.motion.dt_s = xml.Number(motion, "dt");

  const XmlTag& environment = xml.Require("Environment");
  std::string tried;
  const std::optional<fs::path> obj = xml.ResolveModel(environment, "environmentFile", &tried);
  if (!obj)
    throw InputError(path, SetupReader::Field(environment, "environmentFile"),
                     "expected an OBJ file at one of " + tried + "; none exists");
  s.world.obstacles = ReadObjTopFaces(obj->string());
  if (s.world.obstacles.empty())
    throw InputError(obj->string(), "", "expected top faces (the obstacle footprints) in the mesh, found none");
  s.world.bounds = BoundsOfPolygons(s.world.obstacles);

  if (const XmlTag* robot = xml.First("Robot")) {
    tried.clear();
    if (const std::optional<fs::path> mesh = xml.ResolveModel(*robot, "robotFile", &tried)) {
      s.robot_radius_m = ReadObjFootprintRadius(mesh->string());
      // The authors' only robot, iRobot.obj, is an iRobot Create: it has a bumper.
      std::string file = mesh->filename().string();
      for (char& ch : file) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      s.robot_bumper = file == "irobot.obj";
    } else
      WarnAboutInput(
          path, "robot mesh not found (tried " + tried + "); using the default radius " + Num(s.robot_radius_m) + " m");
  } else {
    WarnAboutInput(path, "no <Robot robotFile=.../>; using the default radius " + Num(s.robot_radius_m) + " m");
  }

  if (const XmlTag* tag = xml.First("StartPose")) s.start = xml.ReadPose(*tag);
  if (const XmlTag* tag = xml.First("GoalPose")) s.goal = xml.ReadPose(*tag);
  if (const XmlTag* tag = xml.First("KidnappedState")) s.kidnap = xml.ReadPose(*tag);
  if (const XmlTag* tag = xml.First("FIRMNodes")) {
    s.min_roadmap_nodes = xml.Integer(*tag, "minNodes");
    if (const XmlAttribute* max = tag->FindAttribute("maxNodes"))
      xml.Warn(max->line, "FIRMNodes.maxNodes = " + max->value +
                              " ignored: m3p grows the roadmap from minNodes until start reaches goal");
  }

  s.description = "Imported from the FIRM setup " + path + " with the world mesh " + obj->string() + ".";
  try {
    ValidateScenario(s, /*require_kidnap=*/false);
  } catch (const InputError& e) {
    // The world (its polygons and bounds) comes from the mesh: name the mesh.
    if (e.field().rfind("world.", 0) == 0) throw InputError(obj->string(), e.field(), e.expected());
    throw;
  }
  return s;
}

}  // namespace m3p
