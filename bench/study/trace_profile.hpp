#pragma once
// Work, span and parallelism per phase, from task traces (common/trace.hpp): what `m3p profile`
// prints and what `m3p study --trace` stores per trial.
//
// SummarizePhases reads one trace, taken on any number of threads. Per phase instance (a phase span
// on its calling thread):
//   tasks     the task spans named after it that lie inside it, on any thread (an executor call made
//             inside a task records none: it is part of that task);
//   children  the phases nested in it on its thread, outside its tasks;
//   serial    its own time that no task or child of it covers: its duration less the union of its
//             tasks' and children's intervals;
//   work      serial + the tasks' durations + the children's work;
//   span      serial + its longest chain of tasks (a pipeline item's first stage plus its longest
//             second-stage task; a range task alone) + the children's spans (they follow one another),
//             a model of independent tasks;
//   wall      its duration.
// Rows sum the instances of a name. Rows nest: a replan's row contains its targets' and pipeline's.
// On one thread (the tasks run one after another inside the phase) work is the wall time. On T
// threads work sums the tasks' times there (a thread shared with others runs slower), so work / wall
// is the mean number of threads busy with the phase, and work / span its parallelism.
//
// `m3p profile` runs the episode twice in one process, traced: on 1 thread (MakeChunkedSerialExecutor:
// a range handed out in tasks of its grain, so that the trace knows the pieces) and on T threads (the
// same result: an episode is a function of its seed; checked, timings aside). ProfilePhases takes
// work and span from the 1-thread trace and the wall time on T threads from the other:
// achieved = wall on 1 thread / wall on T threads; bound(P) = work / sum over the instances of
// max(work_i / P, span_i), Brent's lower bound on each instance's time on P threads, as a speed-up
// (at most min(P, parallelism): a replan whose longest RRT* is half its work cannot gain 2x on two
// threads, whatever the other replans allow). The report, from the stored sums, shows min(P,
// parallelism).

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "m3p/common/executor.hpp"
#include "m3p/common/trace.hpp"

namespace m3p::study {

/// One phase name of one trace (see above).
struct PhaseSummary {
  std::string name;
  int instances = 0;
  int tasks = 0;
  double work_s = 0.0;
  double span_s = 0.0;
  double wall_s = 0.0;
  std::vector<std::pair<double, double>> instances_work_span;  ///< (work, span) of each instance, s
  double parallelism() const { return span_s > 0.0 ? work_s / span_s : 1.0; }
  /// Brent's bound per instance, summed (see above), as a speed-up on p threads.
  double Bound(int p) const;
};

/// Per phase name of the trace, in order of descending work.
std::vector<PhaseSummary> SummarizePhases(const std::vector<trace::Event>& events);

struct PhaseProfile {
  std::string name;
  int instances = 0;
  double wall1_s = 0.0;  ///< on 1 thread: the work
  double wallT_s = 0.0;  ///< on T threads
  double span_s = 0.0;
  int tasks = 0;  ///< tasks of the phase itself (on 1 thread)
  std::vector<std::pair<double, double>> instances_work_span;  ///< from the 1-thread trace
  double parallelism() const { return span_s > 0.0 ? wall1_s / span_s : 1.0; }
  double achieved() const { return wallT_s > 0.0 ? wall1_s / wallT_s : 1.0; }
  double Bound(int p) const;  ///< as PhaseSummary::Bound
};

/// The 1-thread reference of `m3p profile`: runs everything on the calling thread, in order, but hands
/// a range out in tasks of its grain (as a parallel executor may), each traced, so that the trace knows
/// the pieces a range could be split into (the same results: the executor contract).
std::unique_ptr<Executor> MakeChunkedSerialExecutor();

/// Per phase name, from the two traces, in order of descending work.
std::vector<PhaseProfile> ProfilePhases(const std::vector<trace::Event>& one_thread,
                                        const std::vector<trace::Event>& t_threads);

/// The table `m3p profile` prints.
std::string ProfileTable(const std::vector<PhaseProfile>& phases, int threads, int top_spans,
                         const std::vector<trace::Event>& t_threads);

}  // namespace m3p::study
