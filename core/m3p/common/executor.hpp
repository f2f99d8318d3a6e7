#pragma once
// The seam between the single-threaded algorithms of core/ and the TBB executors of parallel/.
//
// Core algorithms that have independent pieces of work (one RRT* per mode, one rollout per
// (candidate, hypothesis), one weight update per sample) describe them as a loop over [0, n) and
// hand it to an Executor. Contract for the body: iteration i writes only to slots it owns (output[i])
// and draws randomness only from streams derived from i, never from shared state. Results are then
// reduced by the caller in index order, which makes every result independent of the thread count.

#include <cstddef>
#include <functional>

namespace m3p {

class Executor {
 public:
  using RangeBody = std::function<void(std::size_t begin, std::size_t end)>;

  virtual ~Executor() = default;

  /// Number of worker threads this executor may use (1 for the serial executor).
  virtual int NumThreads() const = 0;

  /// Calls body on sub-ranges that partition [0, n). `grain` is the smallest sub-range worth
  /// running as a task; implementations run everything on the calling thread when n <= grain.
  virtual void ForRange(std::size_t n, std::size_t grain, const RangeBody& body) const = 0;

  /// Convenience: calls fn(i) for every i in [0, n).
  template <typename Fn>
  void ForEach(std::size_t n, std::size_t grain, Fn&& fn) const {
    ForRange(n, grain, [&fn](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) fn(i);
    });
  }
};

/// The 1-thread reference: runs the whole range on the calling thread, in order.
class SerialExecutor final : public Executor {
 public:
  int NumThreads() const override { return 1; }
  void ForRange(std::size_t n, std::size_t /*grain*/, const RangeBody& body) const override {
    if (n > 0) body(0, n);
  }
};

/// A process-wide serial executor for callers that do not care about parallelism.
inline const Executor& Serial() {
  static const SerialExecutor kSerial;
  return kSerial;
}

}  // namespace m3p
