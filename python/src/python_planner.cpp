#include "python_planner.hpp"

#include <pybind11/numpy.h>

#include <algorithm>
#include <utility>
#include <vector>

#include "m3p/belief/particle_belief.hpp"
#include "m3p/common/format.hpp"

namespace m3p::python {

namespace {

py::array_t<double> PoseArray(const Pose& p) {
  py::array_t<double> a(3);
  auto m = a.mutable_unchecked<1>();
  for (int k = 0; k < 3; ++k) m(k) = p[k];
  return a;
}

py::array_t<double> PoseRows(const std::vector<Pose>& poses) {
  py::array_t<double> a({static_cast<py::ssize_t>(poses.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < poses.size(); ++i)
    for (int k = 0; k < 3; ++k) m(i, k) = poses[i][k];
  return a;
}

py::array_t<double> ControlRows(const std::vector<Control>& controls) {
  py::array_t<double> a({static_cast<py::ssize_t>(controls.size()), py::ssize_t{2}});
  auto m = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < controls.size(); ++i)
    for (int k = 0; k < 2; ++k) m(i, k) = controls[i][k];
  return a;
}

py::array_t<double> Doubles(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::dict BeliefDict(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) {
  const GaussianMixture& h = belief.hypotheses();
  const py::ssize_t n = static_cast<py::ssize_t>(h.size());
  py::array_t<double> weights(n);
  py::array_t<double> means({n, py::ssize_t{3}});
  py::array_t<double> covs({n, py::ssize_t{3}, py::ssize_t{3}});
  py::list labels;
  auto w = weights.mutable_unchecked<1>();
  auto mu = means.mutable_unchecked<2>();
  auto cv = covs.mutable_unchecked<3>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Mode& m = h[static_cast<std::size_t>(i)];
    w(i) = m.weight;
    labels.append(m.label);
    for (int r = 0; r < 3; ++r) {
      mu(i, r) = m.g.mean[r];
      for (int c = 0; c < 3; ++c) cv(i, r, c) = m.g.cov(r, c);
    }
  }
  py::dict d;
  d["kind"] = belief.kind();
  d["labels"] = labels;
  d["weights"] = weights;
  d["means"] = means;
  d["covariances"] = covs;
  d["particles"] = py::none();
  d["particle_weights"] = py::none();
  if (const auto* pb = dynamic_cast<const ParticleBelief*>(&belief)) {
    d["particles"] = PoseRows(pb->filter().poses());
    d["particle_weights"] = Doubles(pb->filter().Weights());
  }
  d["step"] = state.step;
  d["replan"] = ctx.replan_index;
  d["last_step_bumped"] = state.last_step_bumped;
  d["exploration_motions"] = state.exploration_motions;
  return d;
}

py::list CandidateList(const Decision& d, std::size_t modes) {
  py::list out;
  const PolicyChoice& ch = d.choice;
  auto at = [](const std::vector<double>& v, std::size_t j) { return j < v.size() ? py::cast(v[j]) : py::none(); };
  for (std::size_t j = 0; j < d.candidates.size(); ++j) {
    const CandidatePolicy& c = d.candidates[j];
    py::dict x;
    x["index"] = static_cast<int>(j);
    x["kind"] = d.exploratory ? "exploration" : "nbm3p";
    x["source_label"] = c.source_label;
    x["source_mode"] = c.source_mode;
    x["target_node"] = c.target_node;
    x["start"] = PoseArray(c.start);
    x["target"] = PoseArray(c.target);
    x["waypoints"] = PoseRows(c.waypoints);
    x["controls"] = ControlRows(c.controls);
    x["steps"] = static_cast<int>(c.controls.size());
    x["length_m"] = c.path_length_m;
    x["score"] = at(ch.scores, j);
    x["information"] = at(ch.information, j);
    x["risk"] = at(ch.risk, j);
    if (ch.rollouts.size() >= (j + 1) * modes && modes > 0) {
      py::array_t<double> gains(static_cast<py::ssize_t>(modes));
      auto g = gains.mutable_unchecked<1>();
      for (std::size_t i = 0; i < modes; ++i) g(i) = ch.rollouts[j * modes + i].gain;
      x["gains"] = gains;
    } else {
      x["gains"] = py::none();
    }
    x["chosen"] = static_cast<int>(j) == ch.best;
    out.append(x);
  }
  return out;
}

}  // namespace

PythonPlanner::PythonPlanner(std::unique_ptr<RecoveryPlanner> inner, py::function fn, py::object world)
    : inner_(std::move(inner)), fn_(std::move(fn)), world_(std::move(world)) {}

PythonPlanner::~PythonPlanner() = default;

Decision PythonPlanner::Decide(const Belief& belief, const PlanningContext& ctx, const DecisionState& state) const {
  // The inner planner's decision, with the GIL released (it may run TBB tasks).
  Decision d = inner_->Decide(belief, ctx, state);
  if (d.verdict != Verdict::kExecute || d.candidates.empty() || d.choice.best < 0) return d;
  const std::size_t modes = belief.size();
  const int n = static_cast<int>(d.candidates.size());
  int pick = d.choice.best;
  {
    py::gil_scoped_acquire gil;
    where_ = "decision " + std::to_string(calls_) + " (replan " + std::to_string(ctx.replan_index) + ", step " +
             std::to_string(state.step) + ")";
    ++calls_;
    py::object r;
    try {
      r = fn_(BeliefDict(belief, ctx, state), CandidateList(d, modes), world_);
    } catch (py::error_already_set& e) {
      error_.emplace(std::move(e));
      throw PythonPlannerError("the planner function raised an exception");
    }
    if (!r.is_none()) {
      // An int (or numpy integer), not a bool: True would silently mean candidate 1.
      const bool integer = PyLong_Check(r.ptr()) || py::hasattr(r, "__index__");
      if (!integer || PyBool_Check(r.ptr())) {
        bad_return_ = "returned " + py::repr(r).cast<std::string>() + " of type " +
                      py::str(py::type::of(r).attr("__name__")).cast<std::string>() +
                      Format(": expected a candidate index in [0, %d) or None", n);
        throw PythonPlannerError(bad_return_);
      }
      const long long k = py::int_(r).cast<long long>();
      if (k < 0 || k >= n) {
        bad_return_ = "returned " + std::to_string(k) + Format(": expected a candidate index in [0, %d) or None", n);
        throw PythonPlannerError(bad_return_);
      }
      pick = static_cast<int>(k);
    }
  }
  if (pick == d.choice.best) return d;
  // The function's pick replaces the inner planner's: the record shows its score, risk and information
  // (sim/recovery.cpp, RecordCandidates), and the look-ahead lets be the hypotheses whose collision it accepts.
  d.choice.best = pick;
  d.choice.informative = pick < static_cast<int>(d.choice.information.size()) && d.choice.information[pick] > 0.0;
  d.accepted.clear();
  if (!d.exploratory && d.choice.rollouts.size() >= static_cast<std::size_t>(n) * modes) {
    for (std::size_t i = 0; i < modes; ++i)
      if (d.choice.rollouts[pick * modes + i].risk_collision) d.accepted.push_back(belief.hypotheses()[i].label);
    std::sort(d.accepted.begin(), d.accepted.end());
  }
  return d;
}

void PythonPlanner::RaiseError() const {
  const std::string name = py::hasattr(fn_, "__name__") ? py::str(fn_.attr("__name__")).cast<std::string>()
                                                          : py::repr(fn_).cast<std::string>();
  if (error_) {
    // The function's own exception, re-raised as a RuntimeError that says where, with it as the cause.
    const std::string what = error_->what();
    error_->restore();
    error_.reset();
    py::raise_from(PyExc_RuntimeError,
                   ("m3p.run: the planner function " + name + " raised at " + where_ + ": " + what).c_str());
    throw py::error_already_set();
  }
  throw py::value_error("m3p.run: the planner function " + name + " " + bad_return_ + " (at " + where_ + ")");
}

py::dict WorldDict(const RecoveryWorld& world) {
  const Scenario& s = world.scenario();
  py::dict d;
  d["scenario"] = s.name;
  const Bounds& b = s.world.bounds;
  d["bounds"] = py::make_tuple(b.x_min, b.x_max, b.y_min, b.y_max);
  py::list obstacles;
  for (const Polygon& p : s.world.obstacles) {
    py::array_t<double> v({static_cast<py::ssize_t>(p.vertices.size()), py::ssize_t{2}});
    auto m = v.mutable_unchecked<2>();
    for (std::size_t i = 0; i < p.vertices.size(); ++i) {
      m(i, 0) = p.vertices[i].x();
      m(i, 1) = p.vertices[i].y();
    }
    obstacles.append(v);
  }
  d["obstacles"] = obstacles;
  py::array_t<double> lm({static_cast<py::ssize_t>(s.landmarks.size()), py::ssize_t{2}});
  auto l = lm.mutable_unchecked<2>();
  py::list ids;
  for (std::size_t i = 0; i < s.landmarks.size(); ++i) {
    l(i, 0) = s.landmarks[i].position.x();
    l(i, 1) = s.landmarks[i].position.y();
    ids.append(s.landmarks[i].id);
  }
  d["landmarks"] = lm;
  d["landmark_ids"] = ids;
  d["robot_radius_m"] = s.robot_radius_m;
  d["bumper"] = s.robot_bumper;
  d["roadmap"] = PoseRows(world.graph().nodes());
  return d;
}

}  // namespace m3p::python
