// Task traces (common/trace.hpp, issue 18): a trace changes no result, is valid Chrome trace-event
// JSON, names each phase and puts its tasks on the threads that ran them; nothing is recorded while
// tracing is off.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "m3p/common/trace.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "record_support.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

using Json = nlohmann::json;

using test::TimingFree;

std::string Episode(const Executor& ex) {
  const PlannerConfig config;
  const RecoveryWorld world(test::SixCorridor(), config, 3);
  return EpisodeResultToJson(RunEpisode(world, config, MissionKind::kRecover, 3, ex), -1);
}

TEST(Trace, ChangesNoResultAndRecordsThePhasesAndTheirTasks) {
  const TbbExecutor two(2);
  const std::string plain = Episode(two);
  trace::Start();
  const std::string traced = Episode(two);
  const std::vector<trace::Event> events = trace::Stop();
  EXPECT_EQ(TimingFree(plain), TimingFree(traced));

  std::map<std::string, int> phases, tasks;
  for (const trace::Event& e : events) {
    EXPECT_LE(e.begin_us, e.end_us);
    (std::string(e.category) == "phase" ? phases : tasks)[e.name]++;
  }
  EXPECT_EQ(phases["episode"], 1);
  EXPECT_EQ(phases["belief.generate"], 1);
  EXPECT_GE(phases["replan"], 1);
  EXPECT_EQ(phases["nbm3p.candidates_and_rollouts"], phases["replan"]);  // the paper pose plans every replan
  EXPECT_GT(tasks["nbm3p.candidates_and_rollouts"], phases["replan"]);   // one RRT* per mode and its rollouts
  EXPECT_GT(tasks["algorithm1.prefilter"], 0);
  // Phases on one thread nest: two of them either do not overlap or one contains the other.
  std::map<int, std::vector<const trace::Event*>> by_thread;
  for (const trace::Event& e : events)
    if (std::string(e.category) == "phase") by_thread[e.thread].push_back(&e);
  for (const auto& [thread, es] : by_thread)
    for (std::size_t a = 0; a < es.size(); ++a)
      for (std::size_t b = a + 1; b < es.size() && es[b]->begin_us < es[a]->end_us; ++b)
        EXPECT_LE(es[b]->end_us, es[a]->end_us + 1e-3) << es[a]->name << " and " << es[b]->name << " overlap";

  // The Chrome trace-event document: metadata for every thread, one complete event per span.
  const Json doc = Json::parse(trace::ToChromeJson(events, "{\"seed\":3}"));
  EXPECT_EQ(doc["otherData"]["seed"], 3);
  std::set<int> named, used;
  std::size_t complete = 0;
  for (const Json& e : doc["traceEvents"]) {
    if (e["ph"] == "M") {
      named.insert(e["tid"].get<int>());
      continue;
    }
    ASSERT_EQ(e["ph"], "X");
    EXPECT_GE(e["dur"].get<double>(), 0.0);
    used.insert(e["tid"].get<int>());
    ++complete;
  }
  EXPECT_EQ(complete, events.size());
  for (int t : used) EXPECT_TRUE(named.count(t)) << "thread " << t << " has no name";
}

TEST(Trace, RecordsNothingWhileOff) {
  trace::Start();
  (void)trace::Stop();
  {
    trace::Span s("not recorded");
    s.Arg("x", 1);
    EXPECT_STREQ(trace::CurrentPhase(), "");  // an unrecorded phase is not on the stack
  }
  Episode(Serial());
  trace::Start();
  { trace::Span s("recorded"); }
  const std::vector<trace::Event> events = trace::Stop();
  ASSERT_EQ(events.size(), 1u);
  EXPECT_STREQ(events[0].name, "recorded");
}

}  // namespace
}  // namespace m3p
