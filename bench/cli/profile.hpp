#pragma once
// `m3p profile`: an episode's work, span and parallelism per phase, from its task traces
// (common/trace.hpp), and `m3p run --trace`'s file.
//
// The episode runs twice in one process, traced: on 1 thread and on T threads (the same result: an
// episode is a function of its seed; checked, timings aside). Per phase name (a phase's rows include
// the phases nested in it):
//   work      its wall time on 1 thread (where nothing runs in parallel, the time is the work);
//   span      its critical path, from the 1-thread trace (MakeChunkedSerialExecutor: a range in tasks of
//             its grain), as a model of independent tasks: per instance, the phase's own time outside
//             its tasks and nested phases, plus the nested phases' spans (they follow one another), plus
//             its longest chain of tasks (a pipeline item's first stage plus its longest second-stage
//             task; a range task alone), summed over instances;
//   parallelism = work / span; achieved = wall on 1 thread / wall on T threads (same process, same
//             machine, one after the other); bound(P) = min(P, parallelism): Brent's lower bound on the
//             time, max(work / P, span), as a speed-up.

#include <memory>
#include <string>
#include <vector>

#include "m3p/common/executor.hpp"
#include "m3p/common/trace.hpp"

namespace m3p::cli {

struct PhaseProfile {
  std::string name;
  int instances = 0;
  double wall1_s = 0.0;  ///< on 1 thread: the work
  double wallT_s = 0.0;  ///< on T threads
  double span_s = 0.0;
  int tasks = 0;  ///< tasks of the phase itself (on 1 thread)
  double parallelism() const { return span_s > 0.0 ? wall1_s / span_s : 1.0; }
  double achieved() const { return wallT_s > 0.0 ? wall1_s / wallT_s : 1.0; }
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

}  // namespace m3p::cli
