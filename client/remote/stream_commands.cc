// `covplan watch` and `covplan drive`: a live session's frames followed, or driven from a file.
#include "remote_commands.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/api/convert.h"
#include "covplan/mesh/mesh_io.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "progress.h"
#include "remote/remote_call.h"

namespace covplan {

using remote::Json;
using remote::ReadInput;
using remote::Remote;

namespace {

void PrintFrameSummary(std::ostream& out, const v1::Frame& f, double fps, bool terminal) {
  if (terminal) out << "\x1b[H\x1b[2J";  // home and clear: a refreshing view
  char line[256];
  std::snprintf(line, sizeof line, "session %s  revision %lld  tick %lld  t = %.2f  %.1f frames/s\n",
                f.session_id().c_str(), static_cast<long long>(f.revision()), static_cast<long long>(f.tick()),
                f.sim_time(), fps);
  out << line;
  std::snprintf(line, sizeof line, "imbalance %.3g   cost %.4g   total workload %.6g\n", f.imbalance(), f.cost(),
                f.total_mass());
  out << line;
  std::snprintf(line, sizeof line, "%-16s %-7s %10s %10s %10s %10s %10s\n", "agent", "state", "x", "y", "target x",
                "target y", "workload %");
  out << line;
  for (const v1::AgentState& a : f.agents()) {
    const bool active = a.mode() == v1::AGENT_ACTIVE;
    std::snprintf(line, sizeof line, "%-16s %-7s %10.2f %10.2f %10.2f %10.2f %10.2f\n", a.id().c_str(),
                  active ? "active" : "lost", active ? a.position().x() : a.reported().x(),
                  active ? a.position().y() : a.reported().y(), a.target().x(), a.target().y(),
                  f.total_mass() > 0 ? 100 * a.workload() / f.total_mass() : 0.0);
    out << line;
  }
  out << std::flush;
}

}  // namespace

int RunWatch(const RemoteContext& context, const std::string& id, int frames, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  v1::WatchSessionRequest request;
  request.set_id(id);
  auto ctx = remote.Context(true);
  auto reader = remote.sessions->WatchSession(ctx.get(), request);
  const bool terminal = !context.json && &out == &std::cout && isatty(STDOUT_FILENO);
  v1::Frame frame;
  int seen = 0;
  auto window_start = std::chrono::steady_clock::now();
  int in_window = 0;
  double fps = 0;
  while (reader->Read(&frame)) {
    ++seen;
    ++in_window;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - window_start).count();
    if (elapsed >= 1) {
      fps = in_window / elapsed;
      in_window = 0;
      window_start = std::chrono::steady_clock::now();
    }
    if (context.json) {
      out << Json(frame) << "\n" << std::flush;
    } else {
      PrintFrameSummary(out, frame, fps, terminal);
    }
    if (frames > 0 && seen >= frames) {
      ctx->TryCancel();
      break;
    }
  }
  grpc::Status s = reader->Finish();
  if (frames > 0 && seen >= frames) return kExitOk;
  if (s.ok()) return kExitOk;  // the session stopped
  return Fail(err, remote.Check(s));
}

int RunDrive(const RemoteContext& context, const std::string& id, const std::string& positions, std::ostream& out,
             std::ostream& err) {
  absl::StatusOr<std::string> text = ReadInput(positions);
  if (!text.ok()) return Fail(err, text.status());
  std::vector<v1::DriveRequest> batches;
  auto add = [&](const std::string& json, const std::string& where) -> absl::Status {
    v1::DriveRequest r;
    auto s = google::protobuf::util::JsonStringToMessage(json, &r);
    if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", std::string(s.message())));
    batches.push_back(std::move(r));
    return absl::OkStatus();
  };
  nlohmann::json whole = nlohmann::json::parse(*text, nullptr, false);
  if (whole.is_array()) {
    for (size_t i = 0; i < whole.size(); ++i) {
      if (absl::Status s = add(whole[i].dump(), absl::StrCat(positions, "[", i, "]")); !s.ok()) return Fail(err, s);
    }
  } else {
    std::istringstream lines(*text);
    std::string line;
    for (int n = 1; std::getline(lines, line); ++n) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      if (absl::Status s = add(line, absl::StrCat(positions, ":", n)); !s.ok()) return Fail(err, s);
    }
  }
  Remote remote(context);
  auto ctx = remote.Context(true);
  auto stream = remote.sessions->Drive(ctx.get());
  v1::DriveRequest first;
  first.set_session_id(id);
  stream->Write(first);
  v1::Frame frame;
  // Message 1 names the session; batch i goes as message i + 2. Results come with later frames.
  std::vector<std::string> rejected;
  int projected = 0;
  int64_t answered = 1;
  int64_t answered_tick = 0;  // of the frame that brought the newest result
  auto take = [&](const v1::Frame& f) {
    for (const v1::ReportResult& r : f.report_results()) {
      if (r.message() > answered) answered_tick = f.tick();
      answered = std::max(answered, r.message());
      const size_t batch = static_cast<size_t>(r.message() - 2);
      const std::string where = batch < batches.size() ? absl::StrCat(positions, " batch ", batch + 1, ": ") : "";
      if (r.outcome() == v1::REPORT_REJECTED) rejected.push_back(where + r.error());
      if (r.outcome() == v1::REPORT_PROJECTED) ++projected;
    }
    if (context.json) out << Json(f) << "\n";
  };
  // One batch per frame received: the fleet reports at the session's rate.
  size_t sent = 0;
  while (sent < batches.size() && stream->Read(&frame)) {
    if (!stream->Write(batches[sent++])) break;
    take(frame);
  }
  // The results of the last batches ride on the next frames. The frame that brings a result (tick
  // T) was planned before the report arrived, and so may the next (the step after T can have
  // started before it): the frames go on to step T + 2, which shows it (`reported`).
  const int64_t last = static_cast<int64_t>(sent) + 1;
  int64_t tick = frame.tick();
  for (int k = 0; k < 100 && (answered < last || tick < answered_tick + 2) && stream->Read(&frame); ++k) {
    take(frame);
    tick = frame.tick();
  }
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  if (absl::Status s = remote.Check(stream->Finish()); !s.ok()) return Fail(err, s);
  for (const std::string& r : rejected) err << "covplan: report refused: " << r << "\n";
  if (!rejected.empty()) {
    return Fail(err, absl::InvalidArgumentError(absl::StrCat(rejected.size(), " of the reports were refused")));
  }
  if (projected > 0 && !context.quiet) {
    err << "covplan: " << projected << " reports were outside the region and moved to the nearest point inside\n";
  }
  if (!context.json && !context.quiet) out << "sent " << sent << " position reports to " << id << "\n";
  return kExitOk;
}

}  // namespace covplan
