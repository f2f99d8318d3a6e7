#pragma once
// The entry points of the loader fuzz targets (tests/fuzz/fuzz_*.cpp, libFuzzer) and of their regression
// test (tests/hardening_test.cpp, which replays tests/fuzz/regressions/ in every build).
//
// Contract under test: a loader given any bytes either returns a valid result or throws InputError; any
// other exception (InvariantError, std::bad_alloc, an exception of a library) escapes these functions,
// and a crash, a sanitizer report, a timeout or an out-of-memory is a bug. Each entry runs the loader the
// way the command line does, up to the checks against the scenario (roadmaps are checked against
// six_corridor; setup files resolve their meshes beside tests/data/firm/; study profiles are expanded).

#include <string>

#include "m3p/common/error.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/scenario/scenario.hpp"
#include "study/profile.hpp"

namespace m3p::fuzz {

/// Loaders print warnings about tolerated input; fuzzing would drown in them.
inline void SilenceWarnings() {
  SetInputWarningSink([](const std::string&, const std::string&) {});
}

template <typename Fn>
void AcceptInputErrors(Fn&& fn) {
  try {
    fn();
  } catch (const InputError&) {
  }
}

inline void ScenarioYaml(const std::string& data) {
  AcceptInputErrors([&] { ParseScenarioYaml(data, "fuzz.yaml"); });
}

/// The setup is read as if it were tests/data/firm/fuzz.xml, so that its ./Models/ meshes resolve.
inline void SetupXml(const std::string& data) {
  AcceptInputErrors([&] { ImportFirmSetupXmlText(data, M3P_SOURCE_DIR "/tests/data/firm/fuzz.xml"); });
}

/// An OBJ world as the setup importer builds it: top faces, their bounds, validated as a scenario.
inline void ObjWorld(const std::string& data) {
  AcceptInputErrors([&] {
    Scenario s;
    s.name = "fuzz";
    s.source = "fuzz.obj";
    s.world.obstacles = ParseObjTopFaces(data, "fuzz.obj");
    if (s.world.obstacles.empty()) return;
    s.world.bounds = BoundsOfPolygons(s.world.obstacles);
    s.landmarks.push_back(Landmark{1, Vec2(s.world.bounds.x_min, s.world.bounds.y_min)});
    ValidateScenario(s, /*require_kidnap=*/false);
  });
}

inline const Scenario& SixCorridor() {
  static const Scenario s = LoadScenario("six_corridor");
  return s;
}

inline void RoadmapJson(const std::string& data) {
  AcceptInputErrors([&] { ParseFirmRoadmapFor(data, "fuzz.json", /*authors=*/false, SixCorridor()); });
}

inline void RoadmapXml(const std::string& data) {
  AcceptInputErrors([&] { ParseFirmRoadmapFor(data, "fuzz.xml", /*authors=*/true, SixCorridor()); });
}

/// A study profile as `m3p study PROFILE` takes it: parsed (every planner, parameter and scenario
/// checked), then expanded into its trials. Relative scenario paths resolve in profiles/studies/.
inline void StudyProfile(const std::string& data) {
  AcceptInputErrors([&] {
    const study::StudyProfile profile = study::ParseStudyProfile(data, "fuzz.yaml", M3P_SOURCE_DIR "/profiles/studies");
    study::ExpandTrials(profile);
  });
}

}  // namespace m3p::fuzz
