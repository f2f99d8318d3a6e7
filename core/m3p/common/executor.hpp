#pragma once
// The seam between the single-threaded algorithms of core/ and the TBB executors of parallel/.
//
// Core algorithms that have independent pieces of work (one RRT* per mode, one rollout per
// (candidate, hypothesis), one weight update per sample) describe them as a loop over [0, n) and
// hand it to an Executor. Contract for the body: iteration i writes only to slots it owns (output[i])
// and draws randomness only from streams derived from i, never from shared state. Results are then
// reduced by the caller in index order, which makes every result independent of the thread count.

#include <chrono>
#include <cstddef>
#include <functional>
#include <vector>

#include "m3p/common/trace.hpp"

namespace m3p {

/// What Executor::Pipeline measured: per item, the seconds of its first stage and of each of its
/// second-stage tasks (each task times itself; with several threads the times overlap).
struct PipelineTimes {
  std::vector<double> first_s;                ///< [item]
  std::vector<std::vector<double>> second_s;  ///< [item][task]

  double FirstWork() const;   ///< sum of the first stages
  double SecondWork() const;  ///< sum of the second-stage tasks
  /// The critical path: the longest first stage plus that item's longest task, over the items (a
  /// lower bound of the pipeline's wall time at any thread count; the items are independent).
  double Span() const;
};

class Executor {
 public:
  using RangeBody = std::function<void(std::size_t begin, std::size_t end)>;
  /// Stage 1 of a pipeline item; returns how many stage-2 tasks the item has.
  using FirstStage = std::function<std::size_t(std::size_t item)>;
  using SecondStage = std::function<void(std::size_t item, std::size_t task)>;

  virtual ~Executor() = default;

  /// Number of worker threads this executor may use (1 for the serial executor).
  virtual int NumThreads() const = 0;

  /// Calls body on sub-ranges that partition [0, n). `grain` is the smallest sub-range worth
  /// running as a task; implementations run everything on the calling thread when n <= grain.
  virtual void ForRange(std::size_t n, std::size_t grain, const RangeBody& body) const = 0;

  /// A two-stage pipeline over n items with no barrier between the stages: first(j) runs once per
  /// item (one RRT* per mode), and as soon as it returns c_j the item's tasks second(j, t), t in
  /// [0, c_j) (the rollouts of that candidate), may run, while other items' first stages are still
  /// running. Same contract as ForRange: each call writes only slots it owns, so results do not
  /// depend on the schedule. `times` (optional) receives what each stage took. The reference (this
  /// implementation, the serial executor's) runs first(0), second(0, 0..), first(1), ... in order.
  virtual void Pipeline(std::size_t n, const FirstStage& first, const SecondStage& second,
                        PipelineTimes* times = nullptr) const {
    if (times) {
      times->first_s.assign(n, 0.0);
      times->second_s.assign(n, {});
    }
    const char* phase = trace::Enabled() ? trace::CurrentPhase() : "";
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t tasks = RunFirstStage(phase, j, first, times);
      for (std::size_t t = 0; t < tasks; ++t) RunSecondStage(phase, j, t, second, times);
    }
  }

  /// Convenience: calls fn(i) for every i in [0, n).
  template <typename Fn>
  void ForEach(std::size_t n, std::size_t grain, Fn&& fn) const {
    ForRange(n, grain, [&fn](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) fn(i);
    });
  }

 protected:
  /// A pipeline item's first stage as every implementation runs it: traced as a task of `phase`, timed
  /// into `times` (with the item's second-stage slots sized), returning its task count.
  static std::size_t RunFirstStage(const char* phase, std::size_t j, const FirstStage& first, PipelineTimes* times) {
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t tasks = 0;
    {
      trace::Span span(phase, "task");
      span.Arg("item", static_cast<long long>(j));
      tasks = first(j);
    }
    if (times) {
      times->first_s[j] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      times->second_s[j].assign(tasks, 0.0);  // item j's own slots, before its tasks exist
    }
    return tasks;
  }
  /// A second-stage task, traced and timed likewise.
  static void RunSecondStage(const char* phase, std::size_t j, std::size_t t, const SecondStage& second,
                             PipelineTimes* times) {
    const auto t1 = std::chrono::steady_clock::now();
    {
      trace::Span span(phase, "task");
      span.Arg("item", static_cast<long long>(j)).Arg("task", static_cast<long long>(t));
      second(j, t);
    }
    if (times) times->second_s[j][t] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  }
};

/// The 1-thread reference: runs the whole range on the calling thread, in order.
class SerialExecutor final : public Executor {
 public:
  int NumThreads() const override { return 1; }
  void ForRange(std::size_t n, std::size_t /*grain*/, const RangeBody& body) const override {
    if (n == 0) return;
    trace::Span span(trace::Enabled() ? trace::CurrentPhase() : "", "task");
    span.Arg("begin", 0).Arg("end", static_cast<long long>(n));
    body(0, n);
  }
};

inline double PipelineTimes::FirstWork() const {
  double w = 0.0;
  for (double t : first_s) w += t;
  return w;
}

inline double PipelineTimes::SecondWork() const {
  double w = 0.0;
  for (const std::vector<double>& item : second_s)
    for (double t : item) w += t;
  return w;
}

inline double PipelineTimes::Span() const {
  double span = 0.0;
  for (std::size_t j = 0; j < first_s.size(); ++j) {
    double longest = 0.0;
    if (j < second_s.size())
      for (double t : second_s[j]) longest = t > longest ? t : longest;
    span = first_s[j] + longest > span ? first_s[j] + longest : span;
  }
  return span;
}

/// A process-wide serial executor for callers that do not care about parallelism.
inline const Executor& Serial() {
  static const SerialExecutor kSerial;
  return kSerial;
}

}  // namespace m3p
