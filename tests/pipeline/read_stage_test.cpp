// Stage read: every sample of a written file comes back in its stream, the metadata with it;
// without keeping samples, the running statistics equal those computed here from the samples.
#include <gtest/gtest.h>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

TEST(ReadStage, StreamsOfACsvAreTheSamplesWritten) {
  const Streams s = course_session(sim::example_truth());
  const std::string path = write_csv("read_stage.csv", s);
  Registry reg = Registry::with_builtins();
  PipelineRun run;
  run.registry = &reg;
  ASSERT_TRUE(stages::read(run, path));
  EXPECT_EQ(run.result.format, "csv");
  EXPECT_EQ(run.recording.path, path);
  EXPECT_EQ(run.recording.sample_count, 3 * s.acc.size());
  const std::vector<Sample>& acc = run.recording.stream(SensorId{SensorKind::kAccel, 0});
  const std::vector<Sample>& mag = run.recording.stream(SensorId{SensorKind::kMag, 0});
  ASSERT_EQ(acc.size(), s.acc.size());
  ASSERT_EQ(mag.size(), s.mag.size());
  for (std::size_t i = 0; i < acc.size(); i += 97) {
    EXPECT_EQ(acc[i].t_us, s.acc[i].t_us);
    EXPECT_LT((acc[i].value - s.acc[i].value).norm(), 1e-12);
    EXPECT_LT((mag[i].value - s.mag[i].value).norm(), 1e-12);
  }
}

TEST(ReadStage, WithoutSamplesKeepsTheirStatistics) {
  const Streams s = course_session(sim::example_truth(), 3);
  const std::string path = write_csv("read_stage_stats.csv", s);
  Registry reg = Registry::with_builtins();
  PipelineRun run;
  run.registry = &reg;
  run.options.keep_samples = false;
  ASSERT_TRUE(stages::read(run, path));
  EXPECT_TRUE(run.recording.streams.empty());
  const StreamSummary& st = run.recording.summaries.at(stream_key(SensorId{SensorKind::kAccel, 0}));
  Vec3 mean = Vec3::Zero();
  for (const Sample& x : s.acc) mean += x.value / static_cast<double>(s.acc.size());
  Vec3 var = Vec3::Zero();
  for (const Sample& x : s.acc) var += (x.value - mean).cwiseProduct(x.value - mean) / static_cast<double>(s.acc.size() - 1);
  EXPECT_EQ(st.count, s.acc.size());
  EXPECT_LT((st.mean() - mean).norm(), 1e-9);
  EXPECT_LT((st.sd() - var.cwiseSqrt()).norm(), 1e-9);
  EXPECT_NEAR(st.rate_hz(), 100.0, 1e-6);
}

TEST(ReadStage, AnUnreadableInputIsAnErrorNamingIt) {
  Registry reg = Registry::with_builtins();
  PipelineRun run;
  run.registry = &reg;
  const std::string path = tmp_path("read_stage_missing.csv");
  auto r = stages::read(run, path);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
  write_text(tmp_path("read_stage_other.csv"), "t,ax,ay,az\n0,0,0,9.8\n");
  run.options.reader.mat_variable = "AccRaw";
  auto o = stages::read(run, tmp_path("read_stage_other.csv"));
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().message.find("--var AccRaw applies to MATLAB"), std::string::npos) << o.error().message;
}

}  // namespace
}  // namespace imucal::test
