#include "report_text.hpp"

#include "m3p/common/format.hpp"

#include <cstdio>
#include <sstream>

namespace m3p {

namespace {

std::string Ms(double s) { return Format("%8.2f ms", 1e3 * s); }

}  // namespace

std::string OneLineSummary(const RecoveryRecord& r) {
  return Format("seed %llu: %s%s, %d steps, %zu replans, planning compute %.3f s, final error %.3f m / %.1f deg%s",
                static_cast<unsigned long long>(r.seed),
                r.localized ? "localized"
                            : ("NOT localized (" + r.termination +
                               (r.unsolvable_reason.empty() ? std::string() : ": " + r.unsolvable_reason) + ")")
                                  .c_str(),
                r.localized ? (r.correct ? " (correct)" : " (WRONG mode)") : "", r.steps, r.replans.size(),
                r.planning_compute_s, r.final_error_m, RadToDeg(r.final_error_rad), r.collided ? ", COLLIDED" : "");
}

std::string RecoverySummary(const RecoveryRecord& r, const Scenario& scenario) {
  std::ostringstream out;
  out << Format("m3p run: scenario %s (%s), planner %s, seed %llu, %d thread%s\n", r.scenario.c_str(),
                scenario.source.c_str(), r.planner.c_str(), static_cast<unsigned long long>(r.seed), r.threads,
                r.threads == 1 ? "" : "s");
  out << Format("recovery starts with the robot at (%.2f, %.2f, %.2f rad), where it is lost\n", r.kidnap_pose[0],
                r.kidnap_pose[1], r.kidnap_pose[2]);
  out << Format(
      "\nAlgorithm 1: %zu valid lattice samples -> %zu after prefilter -> %d modes after %d observations (%s)\n",
      r.initial_samples, r.initial_prefilter_survivors, r.initial_modes, r.initial_iterations,
      Ms(r.belief_generation_s).c_str());
  constexpr std::size_t kListed = 12;  // a belief of thousands of modes is summarised, not listed
  for (std::size_t i = 0; i < r.initial_mode_means.size() && i < kListed; ++i) {
    const Pose& m = r.initial_mode_means[i];
    out << Format("  m%zu  (%6.2f, %6.2f, %6.2f rad)\n", i, m[0], m[1], m[2]);
  }
  if (r.initial_mode_means.size() > kListed)
    out << Format("  ... and %zu more modes\n", r.initial_mode_means.size() - kListed);
  out << "\nReplans (compute per phase):\n";
  out << "   #   step  reason               modes  cands  chosen      targets   candidates     rollouts        total  "
         "alive\n";
  for (std::size_t i = 0; i < r.replans.size(); ++i) {
    const ReplanRecord& p = r.replans[i];
    const std::string chosen = p.kind == "exploration" ? std::string("explore")
                               : p.chosen >= 0         ? Format("from m%d", p.chosen_source_label)
                                                       : std::string("none");
    std::string alive;
    for (std::size_t a = 0; a < p.mode_labels.size() && a < kListed; ++a)
      alive += Format(alive.empty() ? "m%d" : " m%d", p.mode_labels[a]);
    if (p.mode_labels.size() > kListed) alive += Format(" ... (%zu)", p.mode_labels.size());
    out << Format("  %2zu  %5d  %-19s  %5d  %5d  %-8s  %s  %s  %s  %s  %s\n", i, p.step, p.reason.c_str(),
                  p.modes_before, p.candidates, chosen.c_str(), Ms(p.targets_s).c_str(), Ms(p.candidates_s).c_str(),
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
  } else if (r.termination == "unsolvable") {
    std::string why;
    if (r.unsolvable_reason == "indistinguishable") {
      why = "every remaining mode has a twin no place on the roadmap tells apart";
    } else {
      why = "no motion within the collision-risk bound is expected to tell the modes apart; ";
      why += r.required_risk > 1.0 ? std::string("none of the exploratory motions would, at any risk")
                                   : Format("the least risky informative one would risk %.0f%%", 100.0 * r.required_risk);
      if (!r.bumper && !r.collided)
        why += "; a robot with a bumper learns from the walls instead (the scenario's robot.bumper, with "
               "execution.bumper = true: profiles/ALGORITHMS.md)";
    }
    out << Format("not localized after %d steps: unsolvable (%s)\n", r.steps, why.c_str());
  } else {
    out << Format("not localized (%s) after %d steps\n", r.termination.c_str(), r.steps);
  }
  if (r.exploration_motions > 0)
    out << Format("        %d exploratory motions (%d steps) while the belief was too large or uninformative\n",
                  r.exploration_motions, r.exploration_steps);
  if (r.bumps > 0) out << Format("        %d bumps (the bumper stopped the robot; each was a measurement)\n", r.bumps);
  if (r.accepted_risk > 0.0)
    out << Format("        collision risk accepted along the way (as the planner saw it): %.1f%%\n",
                  100.0 * r.accepted_risk);
  out << (r.collided ? "        the robot COLLIDED\n" : "        no collision\n");
  double replans_s = 0.0;
  for (const ReplanRecord& p : r.replans) replans_s += p.compute_s;
  out << Format("Planning compute: %.3f s (belief generation %.3f s + %zu replans %.3f s); episode wall time %.3f s\n",
                r.planning_compute_s, r.belief_generation_s, r.replans.size(), replans_s, r.wall_s);
  return out.str();
}

std::string OneLineSummary(const MissionRecord& m) {
  return Format(
      "seed %llu: %s, %d steps, kidnapped at %d, lost detected at %d (delay %d), recovery %s%s, %s",
      static_cast<unsigned long long>(m.seed), m.reached_goal ? "reached the goal" : "did NOT reach the goal", m.steps,
      m.kidnapped_at_step, m.lost_detected_at_step,
      m.kidnapped_at_step >= 0 && m.lost_detected_at_step >= 0 ? m.lost_detected_at_step - m.kidnapped_at_step : -1,
      m.recovered ? "localized" : "not localized", m.recovered ? (m.recovery_correct ? " (correct)" : " (WRONG)") : "",
      m.collided ? "COLLIDED" : "no collision");
}

std::string MissionSummary(const MissionRecord& m, const Scenario& scenario) {
  std::ostringstream out;
  const double dt = scenario.motion.dt_s;
  out << Format("m3p run: full mission on %s (%s), seed %llu, %d thread%s\n", m.scenario.c_str(),
                scenario.source.c_str(), static_cast<unsigned long long>(m.seed), m.threads, m.threads == 1 ? "" : "s");
  if (m.roadmap_loaded) {
    out << Format("FIRM roadmap loaded: %d nodes, %d edges (start/goal joined in %.3f s)\n", m.roadmap_nodes,
                  m.roadmap_edges, m.roadmap_build_s);
  } else {
    out << Format("FIRM roadmap built: %d nodes, %d edges with Monte Carlo statistics in %.3f s\n", m.roadmap_nodes,
                  m.roadmap_edges, m.roadmap_build_s);
  }
  if (m.roadmap_unobservable_nodes > 0)
    out << Format(
        "Note: %d of these nodes see too few landmarks to localize the robot; they get a fixed covariance "
        "(FirmParams::unobservable_variance) and are drawn grey\n",
        m.roadmap_unobservable_nodes);
  out << Format("Initial FIRM policy: %zu nodes from S to G\n", m.initial_policy_nodes.size());
  out << "\nTimeline:\n   phase    steps            compute\n";
  for (const MissionPhase& p : m.timeline)
    out << Format("   %-6s  %5d-%-5d  %s\n", p.name.c_str(), p.start_step, p.end_step, Ms(p.compute_s).c_str());
  out << Format(
      "\nKidnapped at step %d; lost detected at step %d (%d steps later)\n", m.kidnapped_at_step,
      m.lost_detected_at_step,
      m.kidnapped_at_step >= 0 && m.lost_detected_at_step >= 0 ? m.lost_detected_at_step - m.kidnapped_at_step : -1);
  if (m.lost_detected_at_step >= 0) {
    out << "\n--- NBM3P recovery ---\n";
    std::string rec = RecoverySummary(m.recovery, scenario);
    out << rec.substr(rec.find('\n') + 1);
    out << "--- end of recovery ---\n";
    if (m.recovered) {
      out << Format(
          "Rejoined the roadmap in %.3f s (Monte Carlo edges of the new node); new policy: %zu nodes to G%s\n",
          m.rejoin_s, m.final_policy_nodes.size(),
          m.recovery_correct ? "" : " (from a WRONG localization: the robot is not where it believes)");
    } else {
      out << Format("The recovery ended without localizing the robot (%s%s%s); the mission ends here\n",
                    m.recovery.termination.c_str(), m.recovery.unsolvable_reason.empty() ? "" : ": ",
                    m.recovery.unsolvable_reason.c_str());
    }
  }
  out << Format("\nMission: %s after %d steps (%.1f s of motion); %s; final distance to the goal %.3f m\n",
                m.reached_goal ? "reached the goal" : ("ended: " + m.termination).c_str(), m.steps, m.steps * dt,
                m.collided ? "COLLIDED" : "no collision", m.goal_error_m);
  out << Format(
      "Compute: roadmap %.3f s, dynamic programming %.4f s, belief generation %.3f s, NBM3P replans %.3f s; "
      "episode wall time %.3f s\n",
      m.roadmap_build_s, m.policy_solve_s, m.recovery.belief_generation_s,
      m.recovery.planning_compute_s - m.recovery.belief_generation_s, m.wall_s);
  return out.str();
}

}  // namespace m3p
