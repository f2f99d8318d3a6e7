#pragma once
// The TBB implementation of m3p::Executor: the only place in m3p that knows TBB.
//
// A TbbExecutor owns a tbb::task_arena limited to `threads` workers, so concurrency is set per
// executor (RAII) rather than globally. ForRange splits [0, n) with a simple_partitioner at `grain`
// and runs on the calling thread alone when threads == 1 or n <= grain (as Ceres' ParallelFor does),
// so the 1-thread path is exactly the serial loop. Bodies follow Executor's contract (each index
// writes its own slot), which makes results independent of the partitioning.

#include <memory>

#include "m3p/common/executor.hpp"

namespace m3p {

class TbbExecutor final : public Executor {
 public:
  /// threads <= 0: all hardware threads.
  explicit TbbExecutor(int threads);
  ~TbbExecutor() override;
  TbbExecutor(const TbbExecutor&) = delete;
  TbbExecutor& operator=(const TbbExecutor&) = delete;

  int NumThreads() const override { return threads_; }
  void ForRange(std::size_t n, std::size_t grain, const RangeBody& body) const override;
  /// A tbb::task_group in the arena: every item's first stage is a task; when one returns, its
  /// second-stage tasks join the same group, so idle threads take them (or other items' first
  /// stages) at once. One thread: the serial reference.
  void Pipeline(std::size_t n, const FirstStage& first, const SecondStage& second,
                PipelineTimes* times = nullptr) const override;

 private:
  struct Impl;
  int threads_;
  std::unique_ptr<Impl> impl_;
};

/// Hardware threads TBB would use by default.
int DefaultThreadCount();

/// An executor for `threads` (1: the serial executor's behaviour, via TbbExecutor's serial path).
std::unique_ptr<Executor> MakeExecutor(int threads);

}  // namespace m3p
