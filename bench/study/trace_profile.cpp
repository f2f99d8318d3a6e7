#include "study/trace_profile.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>
#include <string_view>

namespace m3p::study {

namespace {

bool IsPhase(const trace::Event& e) { return std::string_view(e.category) == "phase"; }

long long ArgOf(const trace::Event& e, const char* key, long long fallback) {
  for (int k = 0; k < e.nargs; ++k)
    if (std::string_view(e.arg_names[k]) == key) return e.arg_values[k];
  return fallback;
}

// The longest chain of a phase instance's tasks: a pipeline item's first stage plus its longest
// second-stage task, or a range task alone.
double LongestChainUs(const std::vector<const trace::Event*>& tasks) {
  double longest = 0.0;
  std::map<long long, std::pair<double, double>> items;  // item -> (first stage, longest second-stage task)
  for (const trace::Event* t : tasks) {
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
  return longest;
}

// The length of the union of the intervals, clipped to [begin, end].
double CoveredUs(std::vector<std::pair<double, double>> intervals, double begin, double end) {
  std::sort(intervals.begin(), intervals.end());
  double covered = 0.0, reach = begin;
  for (auto [b, e] : intervals) {
    b = std::max(b, reach);
    e = std::min(e, end);
    if (e > b) {
      covered += e - b;
      reach = e;
    }
  }
  return covered;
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

double BrentBound(const std::vector<std::pair<double, double>>& instances, int p) {
  double work = 0.0, time = 0.0;
  for (const auto& [w, s] : instances) {
    work += w;
    time += std::max(w / std::max(1, p), s);
  }
  return time > 0.0 ? work / time : 1.0;
}

}  // namespace

double PhaseSummary::Bound(int p) const { return BrentBound(instances_work_span, p); }
double PhaseProfile::Bound(int p) const { return BrentBound(instances_work_span, p); }

std::unique_ptr<Executor> MakeChunkedSerialExecutor() { return std::make_unique<ChunkedSerialExecutor>(); }

std::vector<PhaseSummary> SummarizePhases(const std::vector<trace::Event>& events) {
  constexpr double kSlackUs = 1e-3;  // the clocks' rounding in a trace
  std::vector<const trace::Event*> phases;
  for (const trace::Event& e : events)
    if (IsPhase(e)) phases.push_back(&e);
  std::sort(phases.begin(), phases.end(), [](const trace::Event* a, const trace::Event* b) {
    return a->begin_us != b->begin_us ? a->begin_us < b->begin_us : a->end_us > b->end_us;
  });
  std::vector<std::vector<const trace::Event*>> tasks_of(phases.size());
  std::map<std::string_view, std::vector<std::size_t>> phases_named;  // in order of begin
  for (std::size_t k = 0; k < phases.size(); ++k) phases_named[phases[k]->name].push_back(k);
  for (const trace::Event& e : events) {
    if (IsPhase(e)) continue;
    // The phase of the task's name that contains it, on any thread: the latest to begin before it
    // (phases of one name follow one another on the thread that opens them).
    const auto it = phases_named.find(e.name);
    if (it == phases_named.end()) continue;
    const std::vector<std::size_t>& ks = it->second;
    auto after = std::upper_bound(ks.begin(), ks.end(), e.begin_us,
                                  [&](double t, std::size_t k) { return t < phases[k]->begin_us; });
    while (after != ks.begin() && phases[*(after - 1)]->end_us + kSlackUs < e.end_us) --after;
    if (after == ks.begin()) continue;
    tasks_of[*(after - 1)].push_back(&e);
  }
  // The phases nested in each (by containment on its thread), leaving out those inside one of its
  // tasks (part of the task).
  std::vector<int> parent(phases.size(), -1);
  std::vector<std::vector<std::size_t>> stacks;  // per thread
  for (std::size_t k = 0; k < phases.size(); ++k) {
    const int thread = phases[k]->thread;
    if (thread >= static_cast<int>(stacks.size())) stacks.resize(static_cast<std::size_t>(thread) + 1);
    std::vector<std::size_t>& stack = stacks[static_cast<std::size_t>(thread)];
    while (!stack.empty() && phases[stack.back()]->end_us + kSlackUs < phases[k]->end_us) stack.pop_back();
    if (!stack.empty()) {
      const std::size_t q = stack.back();
      bool in_task = false;
      for (const trace::Event* t : tasks_of[q])
        in_task = in_task || (t->thread == thread && t->begin_us <= phases[k]->begin_us &&
                              phases[k]->end_us <= t->end_us + kSlackUs);
      if (!in_task) parent[k] = static_cast<int>(q);
    }
    stack.push_back(k);
  }
  // Bottom-up: children begin after their parents, so a reverse pass sees every child first.
  std::vector<double> work_us(phases.size(), 0.0), span_us(phases.size(), 0.0);
  std::vector<double> child_work_us(phases.size(), 0.0), child_span_us(phases.size(), 0.0);
  std::vector<std::vector<std::pair<double, double>>> covered(phases.size());
  for (std::size_t k = 0; k < phases.size(); ++k)
    if (parent[k] >= 0) covered[static_cast<std::size_t>(parent[k])].emplace_back(phases[k]->begin_us, phases[k]->end_us);
  for (std::size_t k = phases.size(); k-- > 0;) {
    std::vector<std::pair<double, double>>& spans = covered[k];
    double in_tasks = 0.0;
    for (const trace::Event* t : tasks_of[k]) {
      spans.emplace_back(t->begin_us, t->end_us);
      in_tasks += t->duration_us();
    }
    const double serial =
        std::max(0.0, phases[k]->duration_us() - CoveredUs(std::move(spans), phases[k]->begin_us, phases[k]->end_us));
    work_us[k] = serial + in_tasks + child_work_us[k];
    span_us[k] = serial + LongestChainUs(tasks_of[k]) + child_span_us[k];
    if (parent[k] >= 0) {
      child_work_us[static_cast<std::size_t>(parent[k])] += work_us[k];
      child_span_us[static_cast<std::size_t>(parent[k])] += span_us[k];
    }
  }
  std::map<std::string, PhaseSummary> by_name;
  for (std::size_t k = 0; k < phases.size(); ++k) {
    PhaseSummary& p = by_name[phases[k]->name];
    p.name = phases[k]->name;
    ++p.instances;
    p.tasks += static_cast<int>(tasks_of[k].size());
    p.work_s += work_us[k] * 1e-6;
    p.span_s += span_us[k] * 1e-6;
    p.wall_s += phases[k]->duration_us() * 1e-6;
    p.instances_work_span.emplace_back(work_us[k] * 1e-6, span_us[k] * 1e-6);
  }
  std::vector<PhaseSummary> out;
  for (auto& [name, p] : by_name)
    if (!p.name.empty()) out.push_back(p);
  std::sort(out.begin(), out.end(), [](const PhaseSummary& a, const PhaseSummary& b) {
    return a.work_s != b.work_s ? a.work_s > b.work_s : a.name < b.name;
  });
  return out;
}

std::vector<PhaseProfile> ProfilePhases(const std::vector<trace::Event>& one, const std::vector<trace::Event>& many) {
  std::map<std::string, double> wall_many;
  for (const trace::Event& e : many)
    if (IsPhase(e)) wall_many[e.name] += e.duration_us() * 1e-6;
  std::vector<PhaseProfile> out;
  for (const PhaseSummary& s : SummarizePhases(one)) {
    PhaseProfile p;
    p.name = s.name;
    p.instances = s.instances;
    p.tasks = s.tasks;
    p.wall1_s = s.wall_s;  // on one thread, the work (the model's; the same up to the clocks' rounding)
    p.span_s = s.span_s;
    p.wallT_s = wall_many[s.name];
    p.instances_work_span = s.instances_work_span;
    out.push_back(p);
  }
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
                  p.Bound(threads), p.Bound(16));
    os << line;
  }
  os << "\nwork: wall time on 1 thread; span: the critical path of the phase's tasks (1-thread trace; see m3p "
        "profile --help); par. = work / span; achieved: 1-thread over "
     << threads << "-thread wall time, one run after the other; bound(P) = work / the sum over instances of max(work_i / P, span_i) (Brent's bound per instance). Rows nest (a replan "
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

}  // namespace m3p::study
