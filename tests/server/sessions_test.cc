// End-to-end tests of live sessions over gRPC: watch and drive streams, reported positions
// steering the setpoints, agent loss and rejoin, a density update re-balancing the bars, limits,
// and the drain on shutdown.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include <sqlite3.h>
#include "absl/strings/str_cat.h"

#include "covplan/geometry/polygon_paths.h"
#include "server/test_server.h"
#include "testing/regions.h"

namespace covplan::testing {
namespace {

class SessionsTest : public ServerTest {
 protected:
  v1::Session StartSession(const std::string& region, int agents, double rate_hz = 20, double time_scale = 1,
                           double lost_after_s = 0) {
    v1::CreateSessionRequest request;
    request.set_region_id(region);
    for (int i = 0; i < agents; ++i) request.add_agents()->set_id(std::string(1, static_cast<char>('a' + i)));
    request.set_rate_hz(rate_hz);
    request.set_time_scale(time_scale);
    request.set_lost_after_s(lost_after_s);
    v1::Session session;
    grpc::Status s = client_->sessions->CreateSession(Deadline().get(), request, &session);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return session;
  }

  // Reads frames until `done` says so (or max_frames frames, or deadline_s seconds); returns the last one.
  template <typename Done>
  v1::Frame WatchUntil(const std::string& id, Done done, std::vector<v1::Frame>* all = nullptr, int max_frames = 400,
                       int deadline_s = 30) {
    auto ctx = Deadline(deadline_s);
    v1::WatchSessionRequest request;
    request.set_id(id);
    auto reader = client_->sessions->WatchSession(ctx.get(), request);
    v1::Frame frame;
    for (int k = 0; k < max_frames && reader->Read(&frame); ++k) {
      if (all) all->push_back(frame);
      if (done(frame)) break;
    }
    ctx->TryCancel();
    reader->Finish().IgnoreError();
    return frame;
  }

  // Whether the frame has `agents` agents, each setpoint within 5 cm of its target, balanced to 1e-3.
  static bool AllAtTargets(const v1::Frame& f, int agents) {
    if (f.agents_size() != agents) return false;
    for (const v1::AgentState& a : f.agents()) {
      if (std::hypot(a.position().x() - a.target().x(), a.position().y() - a.target().y()) > 0.05) return false;
    }
    return f.imbalance() < 1e-3;
  }
  static const v1::AgentState* Agent(const v1::Frame& f, const std::string& id) {
    for (const v1::AgentState& a : f.agents()) {
      if (a.id() == id) return &a;
    }
    return nullptr;
  }
  static int Active(const v1::Frame& f) {
    int n = 0;
    for (const v1::AgentState& a : f.agents()) n += a.mode() == v1::AGENT_ACTIVE;
    return n;
  }
};

TEST_F(SessionsTest, WatchStreamsNumberedFullStateFramesAtTheRate) {
  StartServer("watch");
  const v1::Session session = StartSession(UploadYard(), 3, 20);
  EXPECT_EQ(session.id().rfind("ses_", 0), 0u);
  std::vector<v1::Frame> frames;
  const auto start = std::chrono::steady_clock::now();
  WatchUntil(
      session.id(), [](const v1::Frame& f) { return f.seq() == 20; }, &frames);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(frames.size(), 20u);
  for (size_t i = 0; i < frames.size(); ++i) {
    const v1::Frame& f = frames[i];
    EXPECT_EQ(f.seq(), static_cast<int64_t>(i + 1));
    EXPECT_EQ(f.session_id(), session.id());
    EXPECT_TRUE(f.full_state());
    EXPECT_EQ(f.bars_size(), 3);
    EXPECT_EQ(Active(f), 3);
    EXPECT_GE(f.bars(0).polyline_size(), 2);
    EXPECT_GT(f.total_mass(), 0);
    EXPECT_GT(f.time().seconds(), 1700000000);
    for (const v1::BarState& b : f.bars()) {
      EXPECT_GE(b.angle(), 0);
      EXPECT_LT(b.angle(), 2 * M_PI);
    }
    if (i > 0) {
      EXPECT_GT(f.tick(), frames[i - 1].tick());
      EXPECT_GE(f.sim_time(), frames[i - 1].sim_time());
    }
  }
  // 19 periods of 50 ms, give or take the scheduling of a loaded 2-core machine.
  EXPECT_GT(seconds, 0.6);
  EXPECT_LT(seconds, 3.0);
  // The dynamics run: the workloads move toward equal.
  EXPECT_LT(frames.back().imbalance(), frames.front().imbalance());
  // A watcher that comes back gets the full state at once, numbered from 1 again.
  std::vector<v1::Frame> again;
  WatchUntil(
      session.id(), [](const v1::Frame&) { return true; }, &again);
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].seq(), 1);
  EXPECT_EQ(again[0].bars_size(), 3);
  EXPECT_GE(again[0].tick(), frames.back().tick());
}

TEST_F(SessionsTest, ASlowWatcherSkipsStaleFramesInsteadOfQueueing) {
  StartServer("slow_watcher");
  const v1::Session session = StartSession(UploadYard(), 8, 50);
  // A reader with a small receive window: the server cannot park frames in transport buffers.
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 8192);
  auto channel = grpc::CreateCustomChannel(server_->grpc_address(), grpc::InsecureChannelCredentials(), args);
  auto stub = v1::Sessions::NewStub(channel);
  auto ctx = Deadline(30);
  v1::WatchSessionRequest request;
  request.set_id(session.id());
  auto reader = stub->WatchSession(ctx.get(), request);
  v1::Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  // Not reading while the session publishes: wait until 60 frames were replaced in the stream's
  // mailbox (the event itself; 1.2 s at 50 Hz once the transport's small window is full).
  const auto paused = std::chrono::steady_clock::now();
  while (server_->metrics().frames_skipped.load() < 60 &&
         std::chrono::steady_clock::now() - paused < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polling the event, not a delay
  }
  ASSERT_GE(server_->metrics().frames_skipped.load(), 60) << "no frame was replaced in 30 s";
  std::vector<v1::Frame> after;
  for (int k = 0; k < 40 && reader->Read(&frame); ++k) after.push_back(frame);
  ctx->TryCancel();
  reader->Finish().IgnoreError();
  ASSERT_EQ(after.size(), 40u);
  // The stream's own numbering has no gap; the session's ticks jump over what was skipped, and
  // the frames read soon after the pause are recent ones, not a backlog of two seconds.
  for (size_t i = 1; i < after.size(); ++i) EXPECT_EQ(after[i].seq(), after[i - 1].seq() + 1);
  const int64_t span = after.back().tick() - after.front().tick();
  EXPECT_GT(span, static_cast<int64_t>(after.size()));
}

// Writes a report of each (id, x, y) in one message.
void Report(grpc::ClientReaderWriter<v1::DriveRequest, v1::Frame>& stream,
            const std::vector<std::tuple<std::string, double, double>>& reports, const std::string& session = "") {
  v1::DriveRequest request;
  if (!session.empty()) request.set_session_id(session);
  for (const auto& [id, x, y] : reports) {
    v1::AgentReport* r = request.add_reports();
    r->set_agent_id(id);
    r->mutable_position()->set_x(x);
    r->mutable_position()->set_y(y);
  }
  ASSERT_TRUE(stream.Write(request));
}

TEST_F(SessionsTest, ReportsAreCheckedOneByOneAndTheStreamGoesOn) {
  StartServer("reports");
  const v1::Session session = StartSession(UploadYard(), 4, 20);
  auto ctx = Deadline(30);
  auto stream = client_->sessions->Drive(ctx.get());
  Report(*stream, {}, session.id());
  v1::Frame frame;
  ASSERT_TRUE(stream->Read(&frame));
  const v1::AgentState a = *Agent(frame, "a");
  // a where its setpoint is; b 5 cm outside the fence; c 5 cm inside the building's wall (x = 35);
  // an agent the session does not know; d 400 m away.
  Report(
      *stream,
      {{"a", a.position().x(), a.position().y()}, {"b", 60, -0.05}, {"c", 35.05, 30}, {"zz", 10, 10}, {"d", 500, 300}});
  std::vector<v1::ReportResult> results;
  for (int k = 0; k < 20 && results.empty() && stream->Read(&frame); ++k) {
    results.assign(frame.report_results().begin(), frame.report_results().end());
  }
  ASSERT_EQ(results.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(results[i].message(), 2);
    EXPECT_EQ(results[i].index(), i);
  }
  EXPECT_EQ(results[0].outcome(), v1::REPORT_ACCEPTED) << results[0].error();
  EXPECT_EQ(results[1].outcome(), v1::REPORT_PROJECTED) << results[1].error();
  EXPECT_NEAR(results[1].distance(), 0.05, 1e-9);
  EXPECT_NEAR(results[1].position().x(), 60, 1e-9);
  EXPECT_GT(results[1].position().y(), 0);
  EXPECT_LT(results[1].position().y(), 1e-3);
  EXPECT_EQ(results[2].outcome(), v1::REPORT_PROJECTED) << results[2].error();
  EXPECT_NEAR(results[2].distance(), 0.05, 1e-9);
  EXPECT_LT(results[2].position().x(), 35);
  EXPECT_EQ(results[3].outcome(), v1::REPORT_REJECTED);
  EXPECT_NE(results[3].error().find("reports[3].agent_id"), std::string::npos) << results[3].error();
  EXPECT_EQ(results[4].outcome(), v1::REPORT_REJECTED);
  EXPECT_NE(results[4].error().find("reports[4].position"), std::string::npos) << results[4].error();
  EXPECT_NE(results[4].error().find("outside the region"), std::string::npos) << results[4].error();
  // The stream goes on, and the next frames mark b's report as projected.
  bool marked = false;
  for (int k = 0; k < 20 && !marked && stream->Read(&frame); ++k) {
    const v1::AgentState* b = Agent(frame, "b");
    marked = b && b->last_report() == v1::REPORT_PROJECTED && std::abs(b->report_offset() - 0.05) < 1e-9;
  }
  EXPECT_TRUE(marked);
  // A robot far from its setpoint: the setpoint comes back to it, never faster than max_speed.
  const v1::AgentState now = *Agent(frame, "a");
  const double far_x = now.position().x() > 60 ? now.position().x() - 8 : now.position().x() + 8;
  Eigen::Vector2d previous(now.position().x(), now.position().y());
  bool returning = false;
  for (int k = 0; k < 30 && stream->Read(&frame); ++k) {
    Report(*stream, {{"a", far_x, now.position().y()}});
    const v1::AgentState* x = Agent(frame, "a");
    ASSERT_NE(x, nullptr);
    const Eigen::Vector2d p(x->position().x(), x->position().y());
    EXPECT_LE((p - previous).norm(), 2.0 / 20 + 1e-12);
    previous = p;
    returning = returning || x->setpoint_mode() == v1::SETPOINT_RETURNING;
  }
  EXPECT_TRUE(returning);
  EXPECT_LT(std::abs(previous.x() - far_x), 8 - 0.5);
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
  // The same checks without a stream, over gRPC's unary Report.
  v1::DriveRequest unary;
  unary.set_session_id(session.id());
  unary.add_reports()->set_agent_id("nobody");
  v1::ReportResponse response;
  ASSERT_TRUE(client_->sessions->Report(Deadline().get(), unary, &response).ok());
  ASSERT_EQ(response.results_size(), 1);
  EXPECT_EQ(response.results(0).outcome(), v1::REPORT_REJECTED);
}

TEST_F(SessionsTest, StreamsShareEachFramesBytesAndEachReadsItsOwnSeq) {
  // Every stream of a session writes the same serialised frame, made once, and then its own
  // bytes: its seq and, on a Drive stream, its report results. The client parses both as one
  // frame, so what each reads is the frame with its own seq and results.
  StartServer("shared_bytes");
  const v1::Session session = StartSession(UploadYard(), 4, 20);
  WatchUntil(session.id(), [](const v1::Frame&) { return true; });  // the session is running
  const int64_t encodings_before = server_->metrics().frame_encodings.load();
  const int64_t sent_before = server_->metrics().frames_sent.load();
  constexpr int kWatchers = 8, kFrames = 15;
  std::vector<std::vector<v1::Frame>> watched(kWatchers);
  std::vector<std::thread> threads;
  for (int w = 0; w < kWatchers; ++w) {
    threads.emplace_back([&, w] {
      WatchUntil(
          session.id(), [](const v1::Frame& f) { return f.seq() == kFrames; }, &watched[w]);
    });
  }
  // A fleet on the same session whose report of an unknown agent comes back with its frames.
  std::vector<v1::Frame> driven;
  {
    auto ctx = Deadline(30);
    auto stream = client_->sessions->Drive(ctx.get());
    Report(*stream, {{"nobody", 10, 10}}, session.id());
    v1::Frame frame;
    while (driven.size() < kFrames && stream->Read(&frame)) driven.push_back(frame);
    ctx->TryCancel();
    stream->Finish().IgnoreError();
  }
  for (std::thread& t : threads) t.join();
  const int64_t encodings = server_->metrics().frame_encodings.load() - encodings_before;
  const int64_t sent = server_->metrics().frames_sent.load() - sent_before;

  // Each stream numbers its own frames 1, 2, 3, ... whatever the others do.
  std::map<int64_t, v1::Frame> by_tick;  // the first stream's frame of each tick, seq cleared
  for (const std::vector<v1::Frame>& frames : watched) {
    ASSERT_EQ(frames.size(), static_cast<size_t>(kFrames));
    for (size_t i = 0; i < frames.size(); ++i) {
      EXPECT_EQ(frames[i].seq(), static_cast<int64_t>(i + 1));
      EXPECT_EQ(frames[i].report_results_size(), 0);
      v1::Frame bare = frames[i];
      bare.clear_seq();
      // Two streams' frames of one tick are the same bytes apart from their seq.
      auto [at, fresh] = by_tick.emplace(bare.tick(), bare);
      if (!fresh) {
        EXPECT_EQ(at->second.SerializeAsString(), bare.SerializeAsString()) << "tick " << bare.tick();
      }
    }
  }
  ASSERT_EQ(driven.size(), static_cast<size_t>(kFrames));
  bool results = false;
  int compared = 0;
  for (size_t i = 0; i < driven.size(); ++i) {
    EXPECT_EQ(driven[i].seq(), static_cast<int64_t>(i + 1));
    for (const v1::ReportResult& r : driven[i].report_results()) {
      results = true;
      EXPECT_EQ(r.outcome(), v1::REPORT_REJECTED);
      EXPECT_NE(r.error().find("reports[0].agent_id"), std::string::npos) << r.error();
    }
    v1::Frame bare = driven[i];
    bare.clear_seq();
    bare.clear_report_results();
    if (auto at = by_tick.find(bare.tick()); at != by_tick.end()) {
      ++compared;
      EXPECT_EQ(at->second.SerializeAsString(), bare.SerializeAsString()) << "tick " << bare.tick();
    }
  }
  EXPECT_TRUE(results);
  EXPECT_GT(compared, 0);
  // One encoding per frame, not per stream: the 9 streams were sent at least 9 x 15 frames, made
  // from one encoding per tick any of them read, and at most one more a stream (a frame in
  // flight when it was cancelled, or two streams that missed a new frame at the same moment).
  std::set<int64_t> ticks;
  for (const auto& [tick, frame] : by_tick) ticks.insert(tick);
  for (const v1::Frame& f : driven) ticks.insert(f.tick());
  EXPECT_GE(sent, (kWatchers + 1) * kFrames);
  EXPECT_LE(encodings, static_cast<int64_t>(ticks.size()) + kWatchers + 1) << sent << " frames sent";
}

TEST_F(SessionsTest, ANewerDriveStreamTakesOver) {
  StartServer("takeover");
  const v1::Session session = StartSession(UploadYard(), 2, 20);
  auto first_ctx = Deadline(30);
  auto first = client_->sessions->Drive(first_ctx.get());
  Report(*first, {}, session.id());
  v1::Frame frame;
  ASSERT_TRUE(first->Read(&frame));
  auto second_ctx = Deadline(30);
  auto second = client_->sessions->Drive(second_ctx.get());
  Report(*second, {}, session.id());
  ASSERT_TRUE(second->Read(&frame));
  while (first->Read(&frame)) {
  }
  grpc::Status s = first->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_NE(s.error_message().find("newer Drive stream"), std::string::npos) << s.error_message();
  // The newer one drives: its reports are answered.
  Report(*second, {{"a", 10, 10}});
  bool answered = false;
  for (int k = 0; k < 20 && !answered && second->Read(&frame); ++k) answered = frame.report_results_size() == 1;
  EXPECT_TRUE(answered);
  second->WritesDone();
  while (second->Read(&frame)) {
  }
  EXPECT_TRUE(second->Finish().ok());
}

// Streams open their session on the pool while the call may end on gRPC's threads: streams
// cancelled at once, before or while they open, and streams for a session nobody has, all end,
// each gives its slot back, and the session serves the next watcher and driver as before.
TEST_F(SessionsTest, StreamsCancelledWhileTheyOpenEndAndGiveTheirSlotsBack) {
  StartServer("open_cancel");
  const v1::Session session = StartSession(UploadYard(), 2, 20);
  for (int k = 0; k < 60; ++k) {
    auto watch_ctx = Deadline(10);
    v1::WatchSessionRequest watch;
    watch.set_id(k % 3 == 2 ? "ses_nobody" : session.id());
    auto watcher = client_->sessions->WatchSession(watch_ctx.get(), watch);
    auto drive_ctx = Deadline(10);
    auto driver = client_->sessions->Drive(drive_ctx.get());
    Report(*driver, {{"a", 10, 10}}, k % 3 == 2 ? "ses_nobody" : session.id());
    if (k % 2 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(k % 5));
    watch_ctx->TryCancel();
    drive_ctx->TryCancel();
    v1::Frame frame;
    while (watcher->Read(&frame)) {
    }
    while (driver->Read(&frame)) {
    }
    const grpc::Status w = watcher->Finish(), d = driver->Finish();
    if (k % 3 == 2) {  // unless the cancel came first, the session's absence is the answer
      EXPECT_TRUE(w.error_code() == grpc::StatusCode::NOT_FOUND || w.error_code() == grpc::StatusCode::CANCELLED)
          << w.error_message();
      EXPECT_TRUE(d.error_code() == grpc::StatusCode::NOT_FOUND || d.error_code() == grpc::StatusCode::CANCELLED)
          << d.error_message();
    } else {
      EXPECT_TRUE(w.error_code() == grpc::StatusCode::CANCELLED) << w.error_message();
      EXPECT_TRUE(d.error_code() == grpc::StatusCode::CANCELLED || d.error_code() == grpc::StatusCode::ABORTED)
          << d.error_message();
    }
  }
  // Every stream's slot is back (OnDone ran for each; the count is the server's own).
  const auto waited = std::chrono::steady_clock::now();
  while (server_->metrics().streams_open.load() != 0 &&
         std::chrono::steady_clock::now() - waited < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(server_->metrics().streams_open.load(), 0);
  // A session nobody has: NOT_FOUND, named.
  {
    auto ctx = Deadline(10);
    auto driver = client_->sessions->Drive(ctx.get());
    Report(*driver, {}, "ses_nobody");
    v1::Frame frame;
    EXPECT_FALSE(driver->Read(&frame));
    const grpc::Status s = driver->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_NE(s.error_message().find("ses_nobody"), std::string::npos) << s.error_message();
  }
  // The session drives and streams as before: the report of the first message is answered.
  auto ctx = Deadline(30);
  auto driver = client_->sessions->Drive(ctx.get());
  Report(*driver, {{"a", 10, 10}}, session.id());
  v1::Frame frame;
  bool answered = false;
  for (int k = 0; k < 20 && !answered && driver->Read(&frame); ++k) answered = frame.report_results_size() == 1;
  ASSERT_TRUE(answered);
  EXPECT_EQ(frame.report_results(0).outcome(), v1::REPORT_ACCEPTED) << frame.report_results(0).error();
  driver->WritesDone();
  while (driver->Read(&frame)) {
  }
  EXPECT_TRUE(driver->Finish().ok());
  std::vector<v1::Frame> frames;
  WatchUntil(
      session.id(), [&](const v1::Frame&) { return frames.size() >= 5; }, &frames);
  EXPECT_EQ(frames.size(), 5u);
}

TEST_F(SessionsTest, SilentAgentIsLostAndRejoins) {
  StartServer("lost");
  const v1::Session session = StartSession(UploadYard(), 4, 20, 1, 0.3);
  auto ctx = Deadline(30);
  auto stream = client_->sessions->Drive(ctx.get());
  Report(*stream, {{"b", 10, 60}}, session.id());
  // b reported once and falls silent: after 0.3 s it is lost, its sector shared by the others,
  // which report where their setpoints are every frame.
  v1::Frame frame;
  int64_t revision = 0;
  bool lost = false;
  auto report_others = [&](const v1::Frame& f) {
    std::vector<std::tuple<std::string, double, double>> r;
    for (const v1::AgentState& a : f.agents()) {
      if (a.id() != "b" && a.mode() == v1::AGENT_ACTIVE) r.emplace_back(a.id(), a.position().x(), a.position().y());
    }
    Report(*stream, r);
  };
  for (int k = 0; k < 60 && stream->Read(&frame); ++k) {
    if (!revision) revision = frame.revision();
    report_others(frame);
    const v1::AgentState* b = Agent(frame, "b");
    if (b && b->mode() == v1::AGENT_LOST) {
      lost = true;
      break;
    }
  }
  ASSERT_TRUE(lost);
  EXPECT_EQ(frame.bars_size(), 3);
  EXPECT_EQ(Active(frame), 3);
  EXPECT_GT(frame.revision(), revision);
  for (const v1::BarState& bar : frame.bars()) EXPECT_NE(bar.agent_id(), "b");
  // The others' workloads still add up to everything.
  double sum = 0;
  for (const v1::AgentState& a : frame.agents()) sum += a.workload();
  EXPECT_NEAR(sum, frame.total_mass(), 1e-6 * frame.total_mass());
  // b reports again: it is back in the partition, its setpoint where it is.
  const int64_t lost_revision = frame.revision();
  Report(*stream, {{"b", 10, 60}});
  bool back = false;
  for (int k = 0; k < 20 && stream->Read(&frame); ++k) {
    report_others(frame);
    const v1::AgentState* b = Agent(frame, "b");
    if (b && b->mode() == v1::AGENT_ACTIVE) {
      back = true;
      EXPECT_LT(std::hypot(b->position().x() - 10, b->position().y() - 60), 2.0 / 20 + 1e-9);
      break;
    }
  }
  ASSERT_TRUE(back);
  EXPECT_EQ(frame.bars_size(), 4);
  EXPECT_GT(frame.revision(), lost_revision);
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(SessionsTest, EveryAgentCanBeLostIncludingOneThatNeverReported) {
  StartServer("all_lost");
  const v1::Session session = StartSession(UploadYard(), 2, 20, 1, 0.3);
  // Before any report the session simulates its agents: nobody is lost however long it runs.
  const v1::Frame simulated = WatchUntil(session.id(), [](const v1::Frame& f) { return f.seq() == 12; });
  EXPECT_EQ(Active(simulated), 2);
  EXPECT_EQ(Agent(simulated, "a")->setpoint_mode(), v1::SETPOINT_SIMULATED);
  auto ctx = Deadline(30);
  auto stream = client_->sessions->Drive(ctx.get());
  Report(*stream, {{"a", 10, 10}}, session.id());
  // a falls silent, b never reported: both are lost, the last one too.
  v1::Frame frame;
  bool none = false;
  for (int k = 0; k < 60 && !none && stream->Read(&frame); ++k) none = Active(frame) == 0;
  ASSERT_TRUE(none);
  EXPECT_EQ(frame.bars_size(), 0);
  EXPECT_EQ(frame.agents_size(), 2);
  // b reports for the first time: it takes the whole region.
  Report(*stream, {{"b", 100, 60}});
  bool back = false;
  for (int k = 0; k < 20 && !back && stream->Read(&frame); ++k) back = Active(frame) == 1;
  ASSERT_TRUE(back);
  EXPECT_EQ(frame.bars_size(), 1);
  EXPECT_EQ(frame.bars(0).agent_id(), "b");
  EXPECT_NEAR(Agent(frame, "b")->workload(), frame.total_mass(), 1e-9 * frame.total_mass());
  EXPECT_EQ(Agent(frame, "a")->mode(), v1::AGENT_LOST);
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(SessionsTest, SettingsUpdatesChangeTheMutableFields) {
  StartServer("settings");
  const v1::Session session = StartSession(UploadYard(), 3, 20);
  v1::UpdateSessionRequest update;
  update.set_id(session.id());
  v1::SessionSettings* s = update.mutable_settings();
  s->set_rate_hz(10);
  s->set_max_speed(0.8);
  s->set_lost_after_s(5);
  s->set_report_tolerance(1.5);
  s->set_hold_after_s(1);
  s->set_track_tolerance(3);
  s->set_filter_time_s(0.5);
  s->set_time_scale(2);
  v1::AgentSpeed* speed = s->add_agent_speeds();
  speed->set_agent_id("b");
  speed->set_max_speed(0.3);
  speed->set_max_acceleration(0.7);  // its own kinematic limits too
  speed->set_max_turn_rate(2);
  s->mutable_parameters()->set_k_psi(0.02);
  s->mutable_parameters()->set_dt(0.1);
  v1::Session updated;
  grpc::Status status = client_->sessions->UpdateSession(Deadline().get(), update, &updated);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(updated.spec().rate_hz(), 10);
  EXPECT_EQ(updated.spec().max_speed(), 0.8);
  EXPECT_EQ(updated.spec().lost_after_s(), 5);
  EXPECT_EQ(updated.spec().report_tolerance(), 1.5);
  EXPECT_EQ(updated.spec().agents(1).max_speed(), 0.3);
  EXPECT_EQ(updated.spec().agents(1).max_acceleration(), 0.7);
  EXPECT_EQ(updated.spec().agents(1).max_turn_rate(), 2);
  EXPECT_EQ(updated.spec().agents(0).max_acceleration(), 0);
  EXPECT_EQ(updated.spec().parameters().k_psi(), 0.02);
  EXPECT_EQ(updated.spec().parameters().dt(), 0.1);
  EXPECT_EQ(updated.revision(), session.revision() + 1);
  // The frames follow: 10 Hz, the new limits on every step. A step that was
  // running when the update came still publishes under the old revision, so
  // the watch may open on such frames; they come first, never after a new one.
  std::vector<v1::Frame> all;
  int updated_frames = 0;
  const int64_t revision = updated.revision();
  const auto start = std::chrono::steady_clock::now();
  WatchUntil(
      session.id(), [&](const v1::Frame& f) { return (updated_frames += f.revision() >= revision) == 11; }, &all);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(updated_frames, 11);
  EXPECT_GT(seconds, 0.8);  // 10 periods of 100 ms
  std::vector<v1::Frame> frames;
  for (const v1::Frame& f : all) {
    if (f.revision() >= revision) {
      frames.push_back(f);
    } else {
      EXPECT_TRUE(frames.empty()) << "a frame of revision " << f.revision() << " after one of " << revision;
    }
  }
  EXPECT_LE(all.size() - frames.size(), 2u) << "frames of the old settings";
  for (size_t i = 1; i < frames.size(); ++i) {
    for (const v1::AgentState& a : frames[i].agents()) {
      const v1::AgentState* before = Agent(frames[i - 1], a.id());
      const double limit = a.id() == "b" ? 0.3 : 0.8;
      EXPECT_EQ(a.max_speed(), limit);
      const double steps = static_cast<double>(frames[i].tick() - frames[i - 1].tick());
      EXPECT_LE(std::hypot(a.position().x() - before->position().x(), a.position().y() - before->position().y()),
                limit / 10 * steps)
          << a.id();
    }
  }
  // Out of range and unknown agents name the field.
  v1::UpdateSessionRequest bad;
  bad.set_id(session.id());
  bad.mutable_settings()->set_rate_hz(500);
  status = client_->sessions->UpdateSession(Deadline().get(), bad, &updated);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("settings.rate_hz"), std::string::npos) << status.error_message();
  bad.mutable_settings()->clear_rate_hz();
  bad.mutable_settings()->mutable_parameters()->set_dt(-1);
  status = client_->sessions->UpdateSession(Deadline().get(), bad, &updated);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("settings.parameters.dt"), std::string::npos) << status.error_message();
  bad.mutable_settings()->clear_parameters();
  bad.mutable_settings()->add_agent_speeds()->set_agent_id("zz");
  status = client_->sessions->UpdateSession(Deadline().get(), bad, &updated);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(status.error_message().find("settings.agent_speeds[0].agent_id"), std::string::npos);
}

TEST_F(SessionsTest, ACreationRetriedWithItsRequestIdIsOneSession) {
  const std::string dir = FreshDataDir("idempotent");
  StartServer(TestConfig(dir));
  v1::CreateSessionRequest request;
  request.set_region_id(UploadYard());
  request.add_agents()->set_id("a");
  request.set_request_id("fleet-7-start-0001");
  v1::Session first, second;
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), request, &first).ok());
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), request, &second).ok());
  EXPECT_EQ(second.id(), first.id());
  v1::ListRequest list;
  v1::ListSessionsResponse all;
  ASSERT_TRUE(client_->sessions->ListSessions(Deadline().get(), list, &all).ok());
  EXPECT_EQ(all.sessions_size(), 1);
  // After a restart too.
  client_.reset();
  server_.reset();
  StartServer(TestConfig(dir));
  v1::Session third;
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), request, &third).ok());
  EXPECT_EQ(third.id(), first.id());
  // Another key is another session.
  request.set_request_id("fleet-7-start-0002");
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), request, &third).ok());
  EXPECT_NE(third.id(), first.id());
  // Without the field, the x-request-id the client chose is the key.
  request.clear_request_id();
  v1::Session by_header[2];
  for (v1::Session& out : by_header) {
    auto ctx = Deadline();
    ctx->AddMetadata("x-request-id", "retry-of-create-42");
    ASSERT_TRUE(client_->sessions->CreateSession(ctx.get(), request, &out).ok());
  }
  EXPECT_EQ(by_header[0].id(), by_header[1].id());
  EXPECT_NE(by_header[0].id(), first.id());
}

TEST_F(SessionsTest, DensityUpdateRebalancesTheBars) {
  StartServer("density_update");
  // Fast dynamics (20 time units a second) so that the partition settles in a few seconds.
  const v1::Session session = StartSession(UploadYard(), 4, 20, 20);
  const v1::Frame uniform = WatchUntil(session.id(), [](const v1::Frame& f) { return f.imbalance() < 1e-3; });
  ASSERT_LT(uniform.imbalance(), 1e-3);

  v1::UpdateSessionRequest update;
  update.set_id(session.id());
  v1::GaussianMixture* m = update.mutable_density()->mutable_gaussian_mixture();
  m->set_floor(0.05);
  v1::GaussianComponent* c = m->add_components();
  c->set_weight(5000);
  c->mutable_mean()->set_x(100), c->mutable_mean()->set_y(55);
  for (double v : {60.0, 0.0, 0.0, 60.0}) c->add_covariance(v);
  v1::Session updated;
  grpc::Status s = client_->sessions->UpdateSession(Deadline().get(), update, &updated);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(updated.revision(), session.revision() + 1);
  EXPECT_TRUE(updated.spec().density().has_gaussian_mixture());

  // Right after the update the old bars are unbalanced under the new density ...
  const v1::Frame right_after =
      WatchUntil(session.id(), [&](const v1::Frame& f) { return f.revision() == updated.revision(); });
  EXPECT_GT(right_after.imbalance(), 0.1);
  // ... and the dynamics balance them again, with the bars in new places.
  const v1::Frame settled = WatchUntil(
      session.id(), [&](const v1::Frame& f) { return f.revision() == updated.revision() && f.imbalance() < 1e-3; });
  EXPECT_LT(settled.imbalance(), 1e-3);
  double moved = 0;
  for (const v1::BarState& b : settled.bars()) {
    double nearest = 10;
    for (const v1::BarState& u : uniform.bars())
      nearest = std::min(nearest, std::abs(std::remainder(b.angle() - u.angle(), 2 * M_PI)));
    moved = std::max(moved, nearest);
  }
  EXPECT_GT(moved, 0.1);
}

// Issue 24's driveway through the server: a yard with a 4 m x 40 m driveway and the work piled
// at its far end. The live targets are the sectors' minimisers in the site, and the owner's
// setpoint drives into the driveway along the free space (the paper's annulus centroids stop
// at its mouth, 28 m short); no two setpoints come closer than 2 x radius + separation.
TEST_F(SessionsTest, AgentsDriveIntoADrivewayToTheWorkAtItsEnd) {
  StartServer("driveway");
  v1::CreateRegionRequest region;
  region.set_geojson(R"({"type": "Polygon", "coordinates": [
      [[0, 0], [100, 0], [100, 60], [52, 60], [52, 100], [48, 100], [48, 60], [0, 60], [0, 0]],
      [[30, 20], [30, 40], [70, 40], [70, 20], [30, 20]]]})");
  v1::Region created;
  grpc::Status s = client_->regions->CreateRegion(Deadline().get(), region, &created);
  ASSERT_TRUE(s.ok()) << s.error_message();
  v1::CreateSessionRequest request;
  request.set_region_id(created.id());
  for (const char* id : {"a", "b", "c", "d"}) request.add_agents()->set_id(id);
  request.set_rate_hz(20);
  request.set_time_scale(5);
  request.set_max_speed(20);
  request.set_robot_radius(0.3);
  request.set_target_vertices(6000);  // world placement: the default
  v1::GaussianMixture* m = request.mutable_density()->mutable_gaussian_mixture();
  m->set_floor(0.1);
  v1::GaussianComponent* c = m->add_components();
  c->set_weight(300);
  c->mutable_mean()->set_x(50), c->mutable_mean()->set_y(98);
  for (double v : {0.5, 0.0, 0.0, 0.5}) c->add_covariance(v);
  v1::Session session;
  s = client_->sessions->CreateSession(Deadline(120).get(), request, &session);
  ASSERT_TRUE(s.ok()) << s.error_message();
  double closest = 1e9;
  auto deepest = [](const v1::Frame& f) {
    double y = 0;
    for (const v1::AgentState& a : f.agents()) y = std::max(y, a.position().y());
    return y;
  };
  auto arrived = [](const v1::Frame& f) { return AllAtTargets(f, 4); };
  // Watched until every setpoint is at its target (a sanitized build's frames come late: 85 s under
  // ASan against 4 s in release, so the bound is frames, and the deadline the test's own limit).
  const v1::Frame last = WatchUntil(
      session.id(),
      [&](const v1::Frame& f) {
        for (int i = 0; i < f.agents_size(); ++i) {
          for (int j = 0; j < i; ++j) {
            closest = std::min(closest, std::hypot(f.agents(i).position().x() - f.agents(j).position().x(),
                                                   f.agents(i).position().y() - f.agents(j).position().y()));
          }
        }
        return arrived(f);
      },
      nullptr, 2000, 280);
  std::string where;
  for (const v1::AgentState& a : last.agents()) {
    where += absl::StrCat(" ", a.id(), " at (", a.position().x(), ", ", a.position().y(), ") target (", a.target().x(),
                          ", ", a.target().y(), ") mode ", a.setpoint_mode(), ";");
  }
  EXPECT_TRUE(arrived(last)) << "imbalance " << last.imbalance() << ", deepest setpoint y " << deepest(last) << where;
  // The far end's owner stands in the driveway near the work, its target there too.
  const v1::AgentState* owner = nullptr;
  for (const v1::AgentState& a : last.agents()) {
    if (!owner || a.target().y() > owner->target().y()) owner = &a;
  }
  ASSERT_NE(owner, nullptr);
  EXPECT_GT(owner->target().y(), 95.0) << owner->id();
  EXPECT_GT(owner->position().y(), 95.0) << owner->id();
  EXPECT_NEAR(owner->position().x(), 50, 1.7) << owner->id();  // inside the 4 m driveway's free space
  EXPECT_GE(closest, 2 * 0.3 + 0.1 - 1e-9);
}

// The paper's annulus placement on a site with three buildings: the dynamics' agents step across
// slits in Xi, and the setpoints follow them by the site's shortest paths; no setpoint step passes
// through a building, and the fleet ends balanced at its targets.
TEST_F(SessionsTest, TheAnnulusPlacementOnASiteWithSeveralBuildingsGoesRoundThem) {
  StartServer("annulus_slits");
  const std::vector<testing::Points> rings = {testing::BoxPoints(0, 0, 80, 50), testing::BoxPoints(30, 15, 50, 35),
                                              testing::BoxPoints(8, 20, 14, 40), testing::BoxPoints(62, 8, 70, 30)};
  std::string geojson = R"({"type": "Polygon", "coordinates": [)";
  for (size_t r = 0; r < rings.size(); ++r) {
    geojson += r ? ",[" : "[";
    for (size_t i = 0; i <= rings[r].size(); ++i) {
      const Eigen::Vector2d& p = rings[r][i % rings[r].size()];
      absl::StrAppend(&geojson, i ? "," : "", "[", p.x(), ",", p.y(), "]");
    }
    geojson += "]";
  }
  geojson += "]}";
  v1::CreateRegionRequest region;
  region.set_geojson(geojson);
  v1::Region created;
  grpc::Status s = client_->regions->CreateRegion(Deadline().get(), region, &created);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(created.obstacles(), 3);
  v1::CreateSessionRequest request;
  request.set_region_id(created.id());
  for (const char* id : {"a", "b", "c", "d", "e"}) request.add_agents()->set_id(id);
  request.set_rate_hz(20);
  request.set_time_scale(5);
  request.set_max_speed(10);
  request.set_target_vertices(5000);
  request.mutable_parameters()->set_placement("annulus");
  v1::Session session;
  s = client_->sessions->CreateSession(Deadline(120).get(), request, &session);
  ASSERT_TRUE(s.ok()) << s.error_message();
  const PolygonPaths site(testing::MustRegion(rings));
  std::map<std::string, Eigen::Vector2d> last_at;
  int through = 0, steps = 0;
  const v1::Frame last = WatchUntil(
      session.id(),
      [&](const v1::Frame& f) {
        for (const v1::AgentState& a : f.agents()) {
          const Eigen::Vector2d p(a.position().x(), a.position().y());
          if (auto it = last_at.find(a.id()); it != last_at.end() && (p - it->second).norm() > 0) {
            ++steps;
            through += !site.Visible(it->second, p);
          }
          last_at[a.id()] = p;
        }
        return AllAtTargets(f, 5);
      },
      nullptr, 3000, 280);
  EXPECT_GT(steps, 0);
  EXPECT_EQ(through, 0) << "of " << steps << " setpoint steps";
  EXPECT_TRUE(AllAtTargets(last, 5)) << "imbalance " << last.imbalance();
}

TEST_F(SessionsTest, JoinLeaveAndGainsUpdates) {
  StartServer("join_leave");
  const v1::Session session = StartSession(UploadYard(), 2, 20);
  v1::UpdateSessionRequest join;
  join.set_id(session.id());
  join.mutable_join()->set_id("c");
  join.mutable_join()->mutable_position()->set_x(100), join.mutable_join()->mutable_position()->set_y(10);
  v1::Session s1;
  ASSERT_TRUE(client_->sessions->UpdateSession(Deadline().get(), join, &s1).ok());
  EXPECT_EQ(s1.spec().agents_size(), 3);
  const v1::Frame three = WatchUntil(session.id(), [&](const v1::Frame& f) { return f.revision() == s1.revision(); });
  EXPECT_EQ(three.bars_size(), 3);
  EXPECT_EQ(client_->sessions->UpdateSession(Deadline().get(), join, &s1).error_code(),
            grpc::StatusCode::ALREADY_EXISTS);

  v1::UpdateSessionRequest gains;
  gains.set_id(session.id());
  gains.mutable_gains()->set_k_psi(0.05);
  v1::Session s2;
  ASSERT_TRUE(client_->sessions->UpdateSession(Deadline().get(), gains, &s2).ok());
  EXPECT_DOUBLE_EQ(s2.spec().parameters().k_psi(), 0.05);
  gains.mutable_gains()->set_k_p(-1);
  grpc::Status bad = client_->sessions->UpdateSession(Deadline().get(), gains, &s2);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("gains.k_p"), std::string::npos) << bad.error_message();

  v1::UpdateSessionRequest leave;
  leave.set_id(session.id());
  leave.set_leave("a");
  v1::Session s3;
  ASSERT_TRUE(client_->sessions->UpdateSession(Deadline().get(), leave, &s3).ok());
  EXPECT_EQ(s3.spec().agents_size(), 2);
  const v1::Frame two = WatchUntil(session.id(), [&](const v1::Frame& f) { return f.revision() == s3.revision(); });
  EXPECT_EQ(two.bars_size(), 2);
  EXPECT_EQ(Agent(two, "a"), nullptr);
}

TEST_F(SessionsTest, SessionAndStreamCapsAnswerResourceExhausted) {
  ServerConfig config = TestConfig(FreshDataDir("caps"));
  config.max_sessions = 1;
  config.max_streams = 1;
  StartServer(config);
  const std::string yard = UploadYard();
  const v1::Session session = StartSession(yard, 2);
  v1::CreateSessionRequest second;
  second.set_region_id(yard);
  second.add_agents()->set_id("x");
  v1::Session out;
  grpc::Status s = client_->sessions->CreateSession(Deadline().get(), second, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(s.error_message().find("sessions"), std::string::npos);

  auto ctx1 = Deadline(10);
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  auto one = client_->sessions->WatchSession(ctx1.get(), watch);
  v1::Frame frame;
  ASSERT_TRUE(one->Read(&frame));
  auto ctx2 = Deadline(10);
  auto two = client_->sessions->WatchSession(ctx2.get(), watch);
  EXPECT_FALSE(two->Read(&frame));
  EXPECT_EQ(two->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  ctx1->TryCancel();
  one->Finish().IgnoreError();
}

TEST_F(SessionsTest, StopEndsStreamsWithALastFrameAndDrainEndsThemUnavailable) {
  StartServer("stop_drain");
  const std::string yard = UploadYard();
  const v1::Session stopped = StartSession(yard, 2);
  const v1::Session running = StartSession(yard, 2);

  auto ctx1 = Deadline(10);
  v1::WatchSessionRequest watch;
  watch.set_id(stopped.id());
  auto reader = client_->sessions->WatchSession(ctx1.get(), watch);
  v1::Frame frame;
  ASSERT_TRUE(reader->Read(&frame));
  v1::DeleteRequest del;
  del.set_id(stopped.id());
  google::protobuf::Empty empty;
  ASSERT_TRUE(client_->sessions->DeleteSession(Deadline().get(), del, &empty).ok());
  v1::Frame last;
  while (reader->Read(&frame)) last = frame;
  EXPECT_TRUE(last.stopped());
  EXPECT_TRUE(reader->Finish().ok());
  v1::GetSessionRequest get;
  get.set_id(stopped.id());
  v1::Session out;
  EXPECT_EQ(client_->sessions->GetSession(Deadline().get(), get, &out).error_code(), grpc::StatusCode::NOT_FOUND);

  auto ctx2 = Deadline(10);
  watch.set_id(running.id());
  auto live = client_->sessions->WatchSession(ctx2.get(), watch);
  ASSERT_TRUE(live->Read(&frame));
  std::thread drain([&] { server_->Drain(); });
  while (live->Read(&frame)) {
  }
  grpc::Status s = live->Finish();
  drain.join();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
}

TEST_F(SessionsTest, SessionsSurviveARestart) {
  const std::string dir = FreshDataDir("session_restart");
  StartServer(TestConfig(dir));
  const v1::Session session = StartSession(UploadYard(), 3);
  v1::UpdateSessionRequest join;
  join.set_id(session.id());
  join.mutable_join()->set_id("late");
  v1::Session updated;
  ASSERT_TRUE(client_->sessions->UpdateSession(Deadline().get(), join, &updated).ok());
  client_.reset();
  server_.reset();

  StartServer(TestConfig(dir));
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session restored;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &restored).ok());
  EXPECT_EQ(restored.spec().agents_size(), 4);
  EXPECT_EQ(restored.revision(), updated.revision());
  const v1::Frame frame = WatchUntil(session.id(), [](const v1::Frame&) { return true; });
  EXPECT_EQ(frame.bars_size(), 4);
}

// A session whose planning step fails (a fault injected at its 10th step) ends itself through one
// path: its watch and drive streams end with INTERNAL naming the cause, it reads as not running
// with the failure, updates and reports are refused FAILED_PRECONDITION naming it, a new stream
// is refused with the failure, and a restart does not resume it (it answers with its failure
// until it is deleted).
TEST_F(SessionsTest, AFailingStepEndsTheSessionThroughOnePath) {
  const std::string dir = FreshDataDir("session_failure");
  ServerConfig config = TestConfig(dir);
  std::atomic<bool> armed{true};
  config.step_fault = [&armed](const std::string&, int64_t tick) {
    if (armed && tick == 10) throw std::runtime_error("injected fault at step 10");
  };
  StartServer(config);
  const v1::Session session = StartSession(UploadYard(), 3);
  // A watcher opened before the failure: its stream ends with the failure.
  {
    auto ctx = Deadline(30);
    v1::WatchSessionRequest request;
    request.set_id(session.id());
    auto reader = client_->sessions->WatchSession(ctx.get(), request);
    v1::Frame frame;
    int frames = 0;
    while (reader->Read(&frame)) ++frames;
    const grpc::Status end = reader->Finish();
    EXPECT_EQ(end.error_code(), grpc::StatusCode::INTERNAL) << end.error_message();
    EXPECT_NE(end.error_message().find("injected fault at step 10"), std::string::npos) << end.error_message();
    EXPECT_LE(frames, 10);
  }
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session failed;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &failed).ok());
  EXPECT_FALSE(failed.running());
  EXPECT_NE(failed.failure().find("injected fault at step 10"), std::string::npos) << failed.failure();
  // No update is acknowledged, no report taken, no new stream opened.
  v1::UpdateSessionRequest join;
  join.set_id(session.id());
  join.mutable_join()->set_id("late");
  v1::Session ignored;
  grpc::Status refused = client_->sessions->UpdateSession(Deadline().get(), join, &ignored);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << refused.error_message();
  EXPECT_NE(refused.error_message().find("injected fault"), std::string::npos) << refused.error_message();
  v1::DriveRequest report;
  report.set_session_id(session.id());
  v1::AgentReport* r = report.add_reports();
  r->set_agent_id("a");
  r->mutable_position()->set_x(5), r->mutable_position()->set_y(5);
  v1::ReportResponse reported;
  refused = client_->sessions->Report(Deadline().get(), report, &reported);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << refused.error_message();
  {
    auto ctx = Deadline(10);
    v1::WatchSessionRequest request;
    request.set_id(session.id());
    auto reader = client_->sessions->WatchSession(ctx.get(), request);
    v1::Frame frame;
    EXPECT_FALSE(reader->Read(&frame));
    EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::INTERNAL);
  }
  // A restart does not bring it back: it answers with its failure until deleted.
  armed = false;
  client_.reset();
  server_.reset();
  StartServer(TestConfig(dir));
  v1::Session after;
  grpc::Status again = client_->sessions->GetSession(Deadline().get(), get, &after);
  EXPECT_EQ(again.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << again.error_message();
  EXPECT_NE(again.error_message().find("injected fault at step 10"), std::string::npos) << again.error_message();
  v1::DeleteRequest del;
  del.set_id(session.id());
  google::protobuf::Empty empty;
  grpc::Status deleted = client_->sessions->DeleteSession(Deadline().get(), del, &empty);
  EXPECT_TRUE(deleted.ok()) << deleted.error_message();
  EXPECT_EQ(client_->sessions->GetSession(Deadline().get(), get, &after).error_code(), grpc::StatusCode::NOT_FOUND);
}

// Acknowledged means stored, and an update the store refuses changes nothing: while another
// writer holds the database (an operator's sqlite3 shell, a backup), a join and a leave answer
// UNAVAILABLE, the session keeps its agents, bars and revision, the stored definition is the old
// one; once the database is free the same join is applied.
TEST_F(SessionsTest, AnUpdateTheStoreRefusesChangesNothing) {
  const std::string dir = FreshDataDir("store_refuses");
  StartServer(TestConfig(dir));
  const v1::Session session = StartSession(UploadYard(), 3);
  const v1::Frame before = WatchUntil(session.id(), [](const v1::Frame&) { return true; });
  ASSERT_EQ(before.bars_size(), 3);

  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir + "/covplan.sqlite3").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  // The state saved every second cannot be stored now (each try waits out the store's 5 s busy
  // timeout), and no frame waits for it: over 60 frames at 20 Hz (3 s, at least two saves tried)
  // no two frames are published 2 s or more apart. (With the save on the frame loop, 20 frames
  // could slip in before the first save; 60 cannot.)
  std::vector<v1::Frame> locked;
  WatchUntil(
      session.id(), [](const v1::Frame& f) { return f.seq() == 60; }, &locked);
  ASSERT_EQ(locked.size(), 60u);
  auto seconds = [](const v1::Frame& f) { return f.time().seconds() + 1e-9 * f.time().nanos(); };
  double gap = 0;
  for (size_t i = 1; i < locked.size(); ++i) gap = std::max(gap, seconds(locked[i]) - seconds(locked[i - 1]));
  EXPECT_LT(gap, 2.0);

  v1::UpdateSessionRequest join;
  join.set_id(session.id());
  join.mutable_join()->set_id("late");
  v1::UpdateSessionRequest leave;
  leave.set_id(session.id());
  leave.set_leave("a");
  for (const v1::UpdateSessionRequest* update : {&join, &leave}) {
    v1::Session ignored;
    const grpc::Status s = client_->sessions->UpdateSession(Deadline().get(), *update, &ignored);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
    EXPECT_NE(s.error_message().find("nothing changed"), std::string::npos) << s.error_message();
  }
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session now;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &now).ok());
  EXPECT_EQ(now.revision(), session.revision());
  ASSERT_EQ(now.spec().agents_size(), 3);
  EXPECT_EQ(now.spec().agents(0).id(), "a");
  // The fifth frame of a new stream, planned after both refusals: still a, b and c, three bars.
  const v1::Frame during = WatchUntil(session.id(), [](const v1::Frame& f) { return f.seq() >= 5; });
  EXPECT_EQ(during.bars_size(), 3);
  EXPECT_NE(Agent(during, "a"), nullptr);
  EXPECT_EQ(Agent(during, "late"), nullptr);
  EXPECT_EQ(during.revision(), session.revision());

  ASSERT_EQ(sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  v1::Session joined;
  const grpc::Status s = client_->sessions->UpdateSession(Deadline().get(), join, &joined);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(joined.revision(), session.revision() + 1);
  EXPECT_EQ(joined.spec().agents_size(), 4);
  const v1::Frame after =
      WatchUntil(session.id(), [&](const v1::Frame& f) { return f.revision() == joined.revision(); });
  EXPECT_EQ(after.bars_size(), 4);

  // What a restart finds is what was acknowledged.
  client_.reset();
  server_.reset();
  StartServer(TestConfig(dir));
  v1::Session restored;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &restored).ok());
  EXPECT_EQ(restored.revision(), joined.revision());
  EXPECT_EQ(restored.spec().agents_size(), 4);
}

}  // namespace
}  // namespace covplan::testing
