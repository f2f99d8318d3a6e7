#include "report_text.hpp"

#include <cstdio>
#include <sstream>

namespace m3p {

namespace {

std::string Format(const char* fmt, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

std::string Ms(double s) { return Format("%8.2f ms", 1e3 * s); }

}  // namespace

std::string OneLineSummary(const RecoveryRecord& r) {
  return Format("seed %llu: %s%s, %d steps, %zu replans, planning compute %.3f s, final error %.3f m / %.1f deg%s",
                static_cast<unsigned long long>(r.seed), r.localized ? "localized" : "NOT localized",
                r.localized ? (r.correct ? " (correct)" : " (WRONG mode)") : "", r.steps, r.replans.size(),
                r.planning_compute_s, r.final_error_m, RadToDeg(r.final_error_rad), r.collided ? ", COLLIDED" : "");
}

std::string RecoverySummary(const RecoveryRecord& r, const Scenario& scenario) {
  std::ostringstream out;
  out << Format("m3p run: scenario %s (%s), planner %s, seed %llu, %d thread%s\n", r.scenario.c_str(),
                scenario.source.c_str(), r.planner.c_str(), static_cast<unsigned long long>(r.seed), r.threads,
                r.threads == 1 ? "" : "s");
  out << Format("kidnapped to (%.2f, %.2f, %.2f rad)\n", r.kidnap_pose[0], r.kidnap_pose[1], r.kidnap_pose[2]);
  out << Format("\nAlgorithm 1: %zu valid lattice samples -> %zu after prefilter -> %d modes after %d observations (%s)\n",
                r.initial_samples, r.initial_prefilter_survivors, r.initial_modes, r.initial_iterations,
                Ms(r.belief_generation_s).c_str());
  for (std::size_t i = 0; i < r.initial_mode_means.size(); ++i) {
    const Pose& m = r.initial_mode_means[i];
    out << Format("  m%zu  (%6.2f, %6.2f, %6.2f rad)\n", i, m[0], m[1], m[2]);
  }
  out << "\nReplans (compute per phase):\n";
  out << "   #   step  reason               modes  cands  chosen      targets   candidates     rollouts        total  alive\n";
  for (std::size_t i = 0; i < r.replans.size(); ++i) {
    const ReplanRecord& p = r.replans[i];
    const std::string chosen = p.chosen >= 0 ? Format("from m%d", p.chosen_source_label) : std::string("none");
    std::string alive;
    for (int l : p.mode_labels) alive += Format(alive.empty() ? "m%d" : " m%d", l);
    out << Format("  %2zu  %5d  %-19s  %5d  %5d  %-8s  %s  %s  %s  %s  %s\n", i, p.step, p.reason.c_str(), p.modes_before,
                  p.candidates, chosen.c_str(), Ms(p.targets_s).c_str(), Ms(p.candidates_s).c_str(),
                  Ms(p.rollouts_s).c_str(), Ms(p.compute_s).c_str(), alive.c_str());
  }
  out << "\nMode count over time (step: modes):";
  int last = -1;
  for (std::size_t k = 0; k < r.mode_history.size(); ++k) {
    if (r.mode_history[k] != last) {
      out << Format(" %zu:%d", k, r.mode_history[k]);
      last = r.mode_history[k];
    }
  }
  out << Format(" (end %d)\n", r.steps);
  const double dt = scenario.motion.dt_s;
  out << "\nResult: ";
  if (r.localized) {
    out << Format("localized %s after %d steps (%.1f s of motion); final error %.3f m, %.2f deg\n",
                  r.correct ? "to the true pose" : "to a WRONG hypothesis", r.steps, r.steps * dt, r.final_error_m,
                  RadToDeg(r.final_error_rad));
  } else {
    out << Format("not localized (%s) after %d steps\n", r.termination.c_str(), r.steps);
  }
  out << (r.collided ? "        the robot COLLIDED\n" : "        no collision\n");
  double replans_s = 0.0;
  for (const ReplanRecord& p : r.replans) replans_s += p.compute_s;
  out << Format("Planning compute: %.3f s (belief generation %.3f s + %zu replans %.3f s); episode wall time %.3f s\n",
                r.planning_compute_s, r.belief_generation_s, r.replans.size(), replans_s, r.wall_s);
  return out.str();
}

}  // namespace m3p
