#pragma once
// Task traces (issue 18): what each thread did, as spans, written in the Chrome trace-event format
// (the JSON that chrome://tracing, Perfetto and speedscope read).
//
// Off by default. While a trace is recording (Start ... Stop), a Span records its name, its category,
// up to four integer arguments, the thread it ran on and its begin and end times into a buffer of that
// thread (no lock on the hot path; a lock only when a thread records its first span). Off, a Span is one
// relaxed atomic load and a branch: nothing is allocated, nothing is timed.
//
// Two kinds of span:
//   - phases, opened by the algorithms on the calling thread (Algorithm 1's prefilter and updates, a
//     replan and its targets and pipeline, a FIRM roadmap's edges, a particle update, ...);
//   - tasks, opened by the executors (common/executor.hpp, parallel/) around every piece of work they
//     run on a worker: named after the innermost phase of the thread that handed the work out (a
//     thread's phase stack), with the piece's range or item as arguments, category "task". An
//     executor call made inside a task (a nested loop) records no task of its own: it is part of the
//     task that made it.
// So a trace shows each phase on the calling thread and its tasks on the threads that ran them.
//
// Tracing never changes a result: spans only read clocks and write their own buffers (tested:
// tests/trace_test.cpp runs the same episode with and without a trace).
//
// Thread safety: spans may be opened on any thread while recording; Start and Stop are called by one
// thread while no other thread is inside a span (between episodes).

#include <cstdint>
#include <string>
#include <vector>

namespace m3p::trace {

struct Event {
  const char* name = "";      ///< a string literal (spans name themselves with literals)
  const char* category = "";  ///< "phase" or "task"
  int thread = 0;             ///< the recording thread's number (in order of its first span, from 0)
  double begin_us = 0.0;      ///< microseconds since Start
  double end_us = 0.0;
  int nargs = 0;
  const char* arg_names[4] = {nullptr, nullptr, nullptr, nullptr};
  long long arg_values[4] = {0, 0, 0, 0};
  double duration_us() const { return end_us - begin_us; }
};

/// Clears what was recorded and starts recording.
void Start();
/// Stops recording and returns the events, sorted by (begin, thread, end descending).
std::vector<Event> Stop();
/// Recording now.
bool Enabled();

/// The name of the innermost phase open on this thread ("" when none): what the executors name the
/// tasks this thread hands out.
const char* CurrentPhase();

class Span {
 public:
  /// A phase (category "phase"), pushed on this thread's phase stack while it lasts.
  explicit Span(const char* name) : Span(name, "phase") {}
  Span(const char* name, const char* category);
  ~Span();
  Span(const Span&) = delete;
  Span& operator=(const Span&) = delete;

  /// An integer argument (at most four; more are ignored). `key` must be a string literal.
  Span& Arg(const char* key, long long value);

 private:
  bool on_ = false;
  bool phase_ = false;
  Event e_;
};

/// The events as a Chrome trace-event JSON document ("X" complete events, microseconds, one process;
/// thread-name metadata "thread N"); `metadata` (a JSON object's text, or empty) goes into
/// "otherData".
std::string ToChromeJson(const std::vector<Event>& events, const std::string& metadata = "");

}  // namespace m3p::trace
