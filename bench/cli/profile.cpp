#include "cli/profile.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>
#include <string_view>

namespace m3p::cli {

namespace {

bool IsPhase(const trace::Event& e) { return std::string_view(e.category) == "phase"; }

long long ArgOf(const trace::Event& e, const char* key, long long fallback) {
  for (int k = 0; k < e.nargs; ++k)
    if (std::string_view(e.arg_names[k]) == key) return e.arg_values[k];
  return fallback;
}

// The span of one phase instance from its own tasks (see profile.hpp).
double InstanceSpanUs(const trace::Event& phase, const std::vector<const trace::Event*>& tasks) {
  double in_tasks = 0.0;
  double longest = 0.0;
  std::map<long long, std::pair<double, double>> items;  // item -> (first stage, longest second-stage task)
  for (const trace::Event* t : tasks) {
    in_tasks += t->duration_us();
    const long long item = ArgOf(*t, "item", -1);
    if (item < 0) {
      longest = std::max(longest, t->duration_us());
    } else if (ArgOf(*t, "task", -1) < 0) {
      items[item].first += t->duration_us();
    } else {
      items[item].second = std::max(items[item].second, t->duration_us());
    }
  }
  for (const auto& [item, chain] : items) longest = std::max(longest, chain.first + chain.second);
  return std::max(0.0, phase.duration_us() - in_tasks) + longest;
}

class ChunkedSerialExecutor final : public Executor {
 public:
  int NumThreads() const override { return 1; }
  void ForRange(std::size_t n, std::size_t grain, const RangeBody& body) const override {
    grain = std::max<std::size_t>(1, grain);
    const char* phase = trace::Enabled() ? trace::CurrentPhase() : "";
    for (std::size_t b = 0; b < n; b += grain) {
      const std::size_t e = std::min(n, b + grain);
      trace::Span span(phase, "task");
      span.Arg("begin", static_cast<long long>(b)).Arg("end", static_cast<long long>(e));
      body(b, e);
    }
  }
};

}  // namespace

std::unique_ptr<Executor> MakeChunkedSerialExecutor() { return std::make_unique<ChunkedSerialExecutor>(); }

std::vector<PhaseProfile> ProfilePhases(const std::vector<trace::Event>& one, const std::vector<trace::Event>& many) {
  std::map<std::string, PhaseProfile> by_name;
  // 1 thread: every task runs on the calling thread inside the phase that handed it out.
  std::vector<const trace::Event*> phases;
  for (const trace::Event& e : one)
    if (IsPhase(e)) phases.push_back(&e);
  std::vector<std::vector<const trace::Event*>> tasks_of(phases.size());
  std::map<std::string_view, std::vector<std::size_t>> phases_named;  // in order of begin
  for (std::size_t k = 0; k < phases.size(); ++k) phases_named[phases[k]->name].push_back(k);
  for (const trace::Event& e : one) {
    if (IsPhase(e)) continue;
    // The phase of the task's name that contains it: on one thread, phases of one name never overlap,
    // so it is the last one to begin before the task.
    const auto it = phases_named.find(e.name);
    if (it == phases_named.end()) continue;
    const std::vector<std::size_t>& ks = it->second;
    const auto after = std::upper_bound(ks.begin(), ks.end(), e.begin_us,
                                        [&](double t, std::size_t k) { return t < phases[k]->begin_us; });
    if (after == ks.begin()) continue;
    const std::size_t k = *(after - 1);
    if (e.end_us > phases[k]->end_us + 1e-3) continue;
    // A task inside another task of the same phase (an executor call nested in a task) is part of it.
    std::vector<const trace::Event*>& mine = tasks_of[k];
    if (!mine.empty() && mine.back()->begin_us <= e.begin_us && e.end_us <= mine.back()->end_us + 1e-3) continue;
    mine.push_back(&e);
  }
  // The phases nested in each (by containment on the calling thread), leaving out those inside one of
  // its tasks (part of the task).
  std::vector<int> parent(phases.size(), -1);
  std::vector<std::size_t> stack;
  for (std::size_t k = 0; k < phases.size(); ++k) {
    while (!stack.empty() && !(phases[stack.back()]->end_us + 1e-3 >= phases[k]->end_us &&
                               phases[stack.back()]->thread == phases[k]->thread))
      stack.pop_back();
    if (!stack.empty()) {
      const std::size_t q = stack.back();
      bool in_task = false;
      for (const trace::Event* t : tasks_of[q])
        in_task = in_task || (t->begin_us <= phases[k]->begin_us && phases[k]->end_us <= t->end_us + 1e-3);
      if (!in_task) parent[k] = static_cast<int>(q);
    }
    stack.push_back(k);
  }
  // Span bottom-up: the instance's own time outside its children and tasks, plus its children's spans
  // (they run one after the other on the calling thread), plus its longest chain of tasks.
  std::vector<double> span_us(phases.size(), 0.0), child_us(phases.size(), 0.0), child_span_us(phases.size(), 0.0);
  for (std::size_t k = phases.size(); k-- > 0;) {
    trace::Event own = *phases[k];
    own.end_us = own.begin_us + std::max(0.0, phases[k]->duration_us() - child_us[k]);
    span_us[k] = InstanceSpanUs(own, tasks_of[k]) + child_span_us[k];
    if (parent[k] >= 0) {
      child_us[parent[k]] += phases[k]->duration_us();
      child_span_us[parent[k]] += span_us[k];
    }
  }
  for (std::size_t k = 0; k < phases.size(); ++k) {
    PhaseProfile& p = by_name[phases[k]->name];
    p.name = phases[k]->name;
    ++p.instances;
    p.wall1_s += phases[k]->duration_us() * 1e-6;
    p.span_s += span_us[k] * 1e-6;
    p.tasks += static_cast<int>(tasks_of[k].size());
  }
  for (const trace::Event& e : many)
    if (IsPhase(e)) by_name[e.name].wallT_s += e.duration_us() * 1e-6;
  std::vector<PhaseProfile> out;
  for (auto& [name, p] : by_name)
    if (!p.name.empty()) out.push_back(p);
  std::sort(out.begin(), out.end(), [](const PhaseProfile& a, const PhaseProfile& b) {
    return a.wall1_s != b.wall1_s ? a.wall1_s > b.wall1_s : a.name < b.name;
  });
  return out;
}

std::string ProfileTable(const std::vector<PhaseProfile>& phases, int threads, int top_spans,
                         const std::vector<trace::Event>& many) {
  std::ostringstream os;
  char line[256];
  std::snprintf(line, sizeof line, "%-32s %9s %7s %11s %11s %11s %8s %9s %9s %9s\n", "phase", "instances", "tasks",
                "work", "span", "wall(T)", "par.", "achieved", "bound(T)", "bound(16)");
  os << line;
  for (const PhaseProfile& p : phases) {
    const double par = p.parallelism();
    std::snprintf(line, sizeof line, "%-32s %9d %7d %9.3f s %9.3f s %9.3f s %7.2fx %8.2fx %8.2fx %8.2fx\n",
                  p.name.c_str(), p.instances, p.tasks, p.wall1_s, p.span_s, p.wallT_s, par, p.achieved(),
                  std::min<double>(threads, par), std::min(16.0, par));
    os << line;
  }
  os << "\nwork: wall time on 1 thread; span: the critical path of the phase's tasks (1-thread trace; see m3p "
        "profile --help); par. = work / span; achieved: 1-thread over "
     << threads << "-thread wall time, one run after the other; bound(P) = min(P, par.). Rows nest (a replan "
        "contains its targets and pipeline).\n";
  // The hottest spans of the T-thread trace.
  std::vector<const trace::Event*> hot;
  for (const trace::Event& e : many) hot.push_back(&e);
  std::sort(hot.begin(), hot.end(), [](const trace::Event* a, const trace::Event* b) {
    return a->duration_us() != b->duration_us() ? a->duration_us() > b->duration_us() : a->begin_us < b->begin_us;
  });
  os << "\nHottest spans on " << threads << " thread(s):\n";
  for (int k = 0; k < top_spans && k < static_cast<int>(hot.size()); ++k) {
    const trace::Event& e = *hot[k];
    std::string args;
    for (int a = 0; a < e.nargs; ++a)
      args += (a ? ", " : "") + std::string(e.arg_names[a]) + "=" + std::to_string(e.arg_values[a]);
    std::snprintf(line, sizeof line, "  %9.3f ms  %-5s %-32s thread %d at %.3f s  %s\n", e.duration_us() * 1e-3,
                  e.category, e.name, e.thread, e.begin_us * 1e-6, args.c_str());
    os << line;
  }
  return os.str();
}

}  // namespace m3p::cli
