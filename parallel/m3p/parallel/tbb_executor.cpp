#include "m3p/parallel/tbb_executor.hpp"

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>
#include <algorithm>
#include <chrono>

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
  if (threads_ == 1 || n <= grain) {
    body(0, n);
    return;
  }
  impl_->arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, grain),
        [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); }, tbb::simple_partitioner());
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
  using Clock = std::chrono::steady_clock;
  impl_->arena.execute([&] {
    tbb::task_group group;
    for (std::size_t j = 0; j < n; ++j) {
      group.run([&, j] {
        const Clock::time_point t0 = Clock::now();
        const std::size_t tasks = first(j);
        if (times) {
          times->first_s[j] = std::chrono::duration<double>(Clock::now() - t0).count();
          times->second_s[j].assign(tasks, 0.0);  // item j's own slots, before its tasks exist
        }
        for (std::size_t t = 0; t < tasks; ++t) {
          group.run([&, j, t] {
            const Clock::time_point t1 = Clock::now();
            second(j, t);
            if (times) times->second_s[j][t] = std::chrono::duration<double>(Clock::now() - t1).count();
          });
        }
      });
    }
    group.wait();
  });
}

std::unique_ptr<Executor> MakeExecutor(int threads) { return std::make_unique<TbbExecutor>(threads); }

}  // namespace m3p
