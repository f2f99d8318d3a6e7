#pragma once
// A planner written in Python (profiles/PYTHON.md): a RecoveryPlanner (planning/decision.hpp) that lets
// a Python function choose among the candidates of a registered planner (NBM3P's by default).
//
// At every decision the inner planner decides as usual (targets, candidates, rollouts, its choice, the
// fallbacks and the exploration); when it would execute a policy, the function is called with
//   belief      dict: kind, labels, weights (n), means (n x 3), covariances (n x 3 x 3), particles and
//               particle_weights (particle beliefs; None otherwise), and what the loop knows: step,
//               replan, last_step_bumped, exploration_motions;
//   candidates  list of dicts, one per candidate: index, kind ("nbm3p" or "exploration"), source_label,
//               source_mode, target_node, start, target (x, y, theta), waypoints (k x 3), controls
//               (s x 2: v, omega), steps, length_m, score, information, risk, gains (Delta I per hypothesis, or
//               None), and chosen (the inner planner's pick);
//   world       dict built once per episode: scenario, bounds, obstacles, landmarks, landmark_ids,
//               robot_radius_m, bumper, roadmap (the uniqueness graph's nodes, m x 3);
// and returns the index of the candidate to execute, or None for the inner planner's choice.
//
// Threads: the function runs on the thread that runs the loop (the caller of m3p.run), after the
// inner planner's decision has returned and no TBB task of it is left; the GIL is taken only for the
// call (the episode runs with it released). A Python exception or a bad return value ends the episode:
// the planner keeps the error and throws PythonPlannerError, which m3p.run turns into a Python
// exception (the function's own, chained).

#include <pybind11/pybind11.h>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "m3p/planning/decision.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p::python {

namespace py = pybind11;

/// Thrown through the episode when the Python function failed; the details stay in the planner.
class PythonPlannerError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class PythonPlanner final : public RecoveryPlanner {
 public:
  /// `fn` and `world` are Python objects: construct and destroy the planner with the GIL held.
  PythonPlanner(std::unique_ptr<RecoveryPlanner> inner, py::function fn, py::object world);
  ~PythonPlanner() override;

  Decision Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const override;

  /// After a PythonPlannerError (GIL held): raises the Python exception m3p.run reports.
  [[noreturn]] void RaiseError() const;
  /// Decisions the function made.
  int calls() const { return calls_; }

 private:
  std::unique_ptr<RecoveryPlanner> inner_;
  py::function fn_;
  py::object world_;
  mutable int calls_ = 0;
  // The first failure: a Python exception (error_) or a bad return value (bad_return_), with where it
  // happened.
  mutable std::optional<py::error_already_set> error_;
  mutable std::string bad_return_;
  mutable std::string where_;
};

/// The world as the function sees it (see the header comment).
py::dict WorldDict(const RecoveryWorld& world);

}  // namespace m3p::python
