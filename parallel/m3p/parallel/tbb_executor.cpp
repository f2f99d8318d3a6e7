#include "m3p/parallel/tbb_executor.hpp"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#include <algorithm>
#include <atomic>
#include <chrono>

#include "m3p/common/trace.hpp"

namespace m3p {

struct TbbExecutor::Impl {
  // TBB caps its worker pool at the hardware concurrency; asking for more threads (to test
  // determinism at 8 threads on a 2-core machine) raises the cap while this executor lives.
  explicit Impl(int threads)
      : oversubscribe(threads > DefaultThreadCount()
                          ? std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads)
                          : nullptr),
        arena(threads) {}
  std::unique_ptr<tbb::global_control> oversubscribe;
  mutable tbb::task_arena arena;
};

int DefaultThreadCount() { return std::max(1, tbb::info::default_concurrency()); }

TbbExecutor::TbbExecutor(int threads)
    : threads_(threads <= 0 ? DefaultThreadCount() : threads), impl_(std::make_unique<Impl>(threads_)) {}

TbbExecutor::~TbbExecutor() = default;

void TbbExecutor::ForRange(std::size_t n, std::size_t grain, const RangeBody& body) const {
  if (n == 0) return;
  grain = std::max<std::size_t>(1, grain);
  const char* phase = trace::Enabled() ? trace::CurrentPhase() : "";
  if (threads_ == 1 || n <= grain) {
    trace::Span span(phase, "task");
    span.Arg("begin", 0).Arg("end", static_cast<long long>(n));
    body(0, n);
    return;
  }
  impl_->arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, grain),
        [&](const tbb::blocked_range<std::size_t>& r) {
          trace::Span span(phase, "task");
          span.Arg("begin", static_cast<long long>(r.begin())).Arg("end", static_cast<long long>(r.end()));
          body(r.begin(), r.end());
        },
        tbb::simple_partitioner());
  });
}

void TbbExecutor::Pipeline(std::size_t n, const FirstStage& first, const SecondStage& second,
                           PipelineTimes* times) const {
  if (threads_ == 1 || n == 0) {
    Executor::Pipeline(n, first, second, times);
    return;
  }
  if (times) {
    times->first_s.assign(n, 0.0);
    times->second_s.assign(n, {});
  }
  const char* phase = trace::Enabled() ? trace::CurrentPhase() : "";
  // First stages first: `threads_` loops take the items in order from one counter, each running an
  // item's first stage, handing its second-stage tasks to the group, and taking the next item; a
  // thread with no item left takes the tasks (the oldest first: TBB steals from the cold end). So every
  // first stage (an RRT*, the long pieces) starts as early as the threads allow and the short rollouts
  // fill the end. (Spawning every first stage as a task instead lets a thread run its item's rollouts
  // before it starts another first stage.)
  impl_->arena.execute([&] {
    tbb::task_group group;
    std::atomic<std::size_t> next{0};
    auto item = [&](std::size_t j) {
      const std::size_t tasks = RunFirstStage(phase, j, first, times);
      for (std::size_t t = 0; t < tasks; ++t)
        group.run([&, j, t] { RunSecondStage(phase, j, t, second, times); });
    };
    const std::size_t loops = std::min<std::size_t>(static_cast<std::size_t>(threads_), n);
    for (std::size_t w = 0; w < loops; ++w)
      group.run([&] {
        for (std::size_t j = next.fetch_add(1); j < n; j = next.fetch_add(1)) item(j);
      });
    group.wait();
  });
}

std::unique_ptr<Executor> MakeExecutor(int threads) { return std::make_unique<TbbExecutor>(threads); }

}  // namespace m3p
