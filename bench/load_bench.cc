// Load benchmark of covplan-server with a C++ gRPC client: starts the server as a child process
// (its own RSS and CPU are read from /proc), then
//   watch   W concurrent watchers spread over M sessions at R Hz: frames per second, p50/p99
//           frame latency (publish time to client receipt), skipped frames (tick gaps)
//   drive   M sessions of N agents at R Hz, each driven by one fleet stream that reports all N
//           positions every frame it receives
//   cache   GetMap on a cached map: p50/p99 of the unary call
//   replicas  the watch scenario again on K replicas sharing a real PostgreSQL and a real Redis
//           (started here, as the tests start them): sessions created round-robin over the
//           replicas (each runs a share), watchers spread round-robin too, so most watch a
//           session another replica runs and receive its frames relayed over Redis. Rows for
//           the watchers on the session's own replica, for the relayed ones, and for all; CPU
//           and RSS are the replicas' and Redis's together. The relay's overhead is the relayed
//           row's latency beside the local one's, and the CPU beside the one-server watch row.
// and prints one table. Latencies are medians and 99th percentiles over the measured window.
//
//   load_bench [--watchers 1000] [--sessions 10] [--agents 8] [--rate 10] [--seconds 10]
//              [--drive-agents 64] [--drive-rate 20] [--vertices 20000] [--replicas 3]
//              [--channels 8] [--scenarios watch,drive,replicas] [--settle 0]
// --settle S: the watch scenario's sessions run S seconds first, and a row of their CPU alone
// comes before the watchers', so the watchers' row less it is the fan-out's own cost.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "covplan/v1/covplan.grpc.pb.h"
#ifdef COVPLAN_BENCH_REPLICAS
#include "testing/postgres_server.h"
#include "testing/redis_server.h"
#endif

namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = covplan::v1;

struct Options {
  int watchers = 1000, sessions = 10, agents = 8, seconds = 10, vertices = 20000;
  double rate = 10;
  int drive_agents = 64;
  double drive_rate = 20;
  int channels = 8;
  int replicas = 3;
  int settle_s = 0;                                // watch: seconds the sessions run before the watchers attach
  std::string scenarios = "watch,drive,replicas";  // which to run, comma-separated
  bool Runs(const char* scenario) const {
    return ("," + scenarios + ",").find(std::string(",") + scenario + ",") != std::string::npos;
  }
};

// --- the server as a child process --------------------------------------------------------------

struct Child {
  pid_t pid = -1;
  std::string address;
};

Child StartServer(const std::string& data_dir, int vertices, std::vector<std::string> extra = {}) {
  int out[2];
  if (pipe(out) != 0) std::abort();
  Child child;
  child.pid = fork();
  if (child.pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    std::vector<std::string> args = {COVPLAN_SERVER_PATH,
                                     "--grpc-port",
                                     "0",
                                     "--http-port",
                                     "-1",
                                     "--data-dir",
                                     data_dir,
                                     "--log-level",
                                     "warn",
                                     "--default-vertices",
                                     std::to_string(vertices),
                                     "--max-streams",
                                     "20000",
                                     "--no-restore-sessions"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(COVPLAN_SERVER_PATH, argv.data());
    std::perror("exec covplan-server");
    _exit(127);
  }
  close(out[1]);
  FILE* in = fdopen(out[0], "r");
  char line[512];
  while (std::fgets(line, sizeof line, in)) {
    const char* at = std::strstr(line, "gRPC on ");
    if (!at) continue;
    std::string rest(at + 8);
    child.address = rest.substr(0, rest.find_first_of(",\n"));
    break;
  }
  if (child.address.empty()) {
    std::fprintf(stderr, "load_bench: the server did not start\n");
    std::exit(1);
  }
  return child;
}

struct ProcessUsage {
  double cpu_seconds = 0;  // user + system
  double rss_mib = 0, peak_rss_mib = 0;
};

ProcessUsage Usage(pid_t pid) {
  ProcessUsage u;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), {});
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string f;
  long long utime = 0, stime = 0;
  for (int k = 3; k <= 15 && fields >> f; ++k) {
    if (k == 14) utime = std::stoll(f);
    if (k == 15) stime = std::stoll(f);
  }
  u.cpu_seconds = static_cast<double>(utime + stime) / sysconf(_SC_CLK_TCK);
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) u.rss_mib = std::stod(line.substr(6)) / 1024;
    if (line.rfind("VmHWM:", 0) == 0) u.peak_rss_mib = std::stod(line.substr(6)) / 1024;
  }
  return u;
}

// --- measurement --------------------------------------------------------------------------------

struct Samples {
  std::mutex mu;
  std::vector<double> latency_ms;
  int64_t frames = 0, skipped = 0;
  int64_t silent = 0;                // streams that read no frame in the window
  std::map<std::string, int> ended;  // streams that ended before the stop, by status
  void Add(const std::vector<double>& l, int64_t f, int64_t s) {
    std::lock_guard<std::mutex> lock(mu);
    latency_ms.insert(latency_ms.end(), l.begin(), l.end());
    frames += f;
    skipped += s;
    silent += f == 0;
  }
  void Ended(const grpc::Status& status) {
    std::lock_guard<std::mutex> lock(mu);
    ++ended[std::to_string(status.error_code()) + " " + status.error_message()];
  }
  // What did not reach the table's figures: streams that got nothing, or ended early.
  void PrintTrouble() {
    std::lock_guard<std::mutex> lock(mu);
    if (silent > 0) std::printf("  %lld streams read no frame in the window\n", static_cast<long long>(silent));
    for (const auto& [status, n] : ended) std::printf("  %d streams ended early: %s\n", n, status.c_str());
  }
};

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

double LatencyMs(double published_ms) {
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  return std::chrono::duration<double, std::milli>(now).count() - published_ms;
}

std::atomic<bool> g_measuring{false};

// What one stream saw while measuring: latencies, frames, and skipped frames (tick gaps).
struct StreamStats {
  std::vector<double> latency;
  int64_t frames = 0, skipped = 0, last_tick = 0;
  void Record(int64_t tick, double published_ms) {
    if (g_measuring.load(std::memory_order_relaxed)) {
      latency.push_back(LatencyMs(published_ms));
      ++frames;
      if (last_tick > 0 && tick > last_tick + 1) skipped += tick - last_tick - 1;
    }
    last_tick = tick;
  }
  void Record(const v1::Frame& frame) {
    Record(frame.tick(), frame.time().seconds() * 1e3 + frame.time().nanos() * 1e-6);
  }
  void AddTo(Samples& into) const { into.Add(latency, frames, skipped); }
};

// The frame's tick and publish time, read from its bytes without parsing the rest: the client
// shares the server's cores, and 10,000 watchers parsing every frame whole (bars, agents) would
// spend them on the benchmark's own side.
struct FrameHead {
  int64_t tick = 0;
  double time_ms = 0;
  bool ok = false;
};

bool ReadVarint(const uint8_t*& p, const uint8_t* end, uint64_t* v) {
  *v = 0;
  for (int shift = 0; p < end && shift < 64; shift += 7) {
    const uint8_t b = *p++;
    *v |= static_cast<uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) return true;
  }
  return false;
}

// Walks one message's fields, calling field(number, varint value) for varints and
// nested(number, begin, end) for length-delimited fields; false when the bytes do not decode.
template <typename Varint, typename Nested>
bool WalkFields(const uint8_t* p, const uint8_t* end, Varint&& varint, Nested&& nested) {
  while (p < end) {
    uint64_t key = 0, v = 0;
    if (!ReadVarint(p, end, &key)) return false;
    const uint64_t number = key >> 3;
    switch (key & 7) {
      case 0:
        if (!ReadVarint(p, end, &v)) return false;
        varint(number, v);
        break;
      case 1:
        p += 8;
        break;
      case 2:
        if (!ReadVarint(p, end, &v) || v > static_cast<uint64_t>(end - p)) return false;
        nested(number, p, p + v);
        p += v;
        break;
      case 5:
        p += 4;
        break;
      default:
        return false;
    }
  }
  return p == end;
}

FrameHead ReadHead(const grpc::ByteBuffer& wire, std::string* scratch) {
  std::vector<grpc::Slice> slices;
  FrameHead head;
  if (!wire.Dump(&slices).ok()) return head;
  scratch->clear();
  for (const grpc::Slice& s : slices) scratch->append(reinterpret_cast<const char*>(s.begin()), s.size());
  const auto* begin = reinterpret_cast<const uint8_t*>(scratch->data());
  int64_t seconds = 0, nanos = 0;
  head.ok = WalkFields(
      begin, begin + scratch->size(),
      [&](uint64_t number, uint64_t v) {
        if (number == 5) head.tick = static_cast<int64_t>(v);
      },
      [&](uint64_t number, const uint8_t* b, const uint8_t* e) {
        if (number != 2) return;  // Frame.time, a google.protobuf.Timestamp
        WalkFields(
            b, e,
            [&](uint64_t n, uint64_t v) {
              if (n == 1) seconds = static_cast<int64_t>(v);
              if (n == 2) nanos = static_cast<int64_t>(v);
            },
            [](uint64_t, const uint8_t*, const uint8_t*) {});
      });
  head.time_ms = static_cast<double>(seconds) * 1e3 + static_cast<double>(nanos) * 1e-6;
  return head;
}

// A watcher on the raw method: the request's bytes out, the frames' bytes in.
class Watcher final : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  Watcher(grpc::GenericStub* stub, const std::string& session) {
    v1::WatchSessionRequest request;
    request.set_id(session);
    const std::string bytes = request.SerializeAsString();
    grpc::Slice slice(bytes);
    request_ = grpc::ByteBuffer(&slice, 1);
    stub->PrepareBidiStreamingCall(&ctx_, "/covplan.v1.Sessions/WatchSession", grpc::StubOptions(), this);
    StartWriteLast(&request_, grpc::WriteOptions());
    StartRead(&frame_);
    StartCall();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    const FrameHead head = ReadHead(frame_, &scratch_);
    if (head.ok) stats_.Record(head.tick, head.time_ms);
    StartRead(&frame_);
  }
  void OnDone(const grpc::Status& s) override {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    status_ = s;
    cv_.notify_all();
  }
  void Cancel() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ended_early_ = done_;
    }
    ctx_.TryCancel();
  }
  // After Cancel: waits for the stream's end. Cancelling every watcher first and then waiting
  // keeps the stop O(1) in their number (one by one, 10,000 busy streams took minutes).
  void WaitAndCollect(Samples& into) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [this] { return done_; });
    stats_.AddTo(into);
    if (ended_early_) into.Ended(status_);
  }

 private:
  bool ended_early_ = false;  // the stream had ended before Cancel
  grpc::ClientContext ctx_;
  grpc::ByteBuffer request_, frame_;
  std::string scratch_;
  StreamStats stats_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  grpc::Status status_;
};

// A fleet on one session: every frame it reads, it reports the setpoints back as the measured
// positions (robots that follow perfectly), one write in flight.
class Driver final : public grpc::ClientBidiReactor<v1::DriveRequest, v1::Frame> {
 public:
  Driver(v1::Sessions::Stub* stub, const std::string& session) : session_(session) {
    stub->async()->Drive(&ctx_, this);
    first_.set_session_id(session);
    writing_ = true;
    StartWrite(&first_);
    StartRead(&frame_);
    StartCall();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    stats_.Record(frame_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!writing_) {
        report_.Clear();
        for (const v1::AgentState& a : frame_.agents()) {
          if (a.mode() != v1::AGENT_ACTIVE) continue;
          v1::AgentReport* r = report_.add_reports();
          r->set_agent_id(a.id());
          *r->mutable_position() = a.position();
        }
        writing_ = true;
        ++reports_;
        StartWrite(&report_);
      }
    }
    StartRead(&frame_);
  }
  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    writing_ = false;
  }
  void OnDone(const grpc::Status& s) override {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    status_ = s;
    cv_.notify_all();
  }
  int64_t StopAndCollect(Samples& into) {
    ctx_.TryCancel();
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [this] { return done_; });
    stats_.AddTo(into);
    return reports_;
  }

 private:
  std::string session_;
  grpc::ClientContext ctx_;
  v1::DriveRequest first_, report_;
  v1::Frame frame_;
  StreamStats stats_;
  int64_t reports_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool writing_ = false, done_ = false;
  grpc::Status status_;
};

// One connection's stubs: the typed one the fleets drive with, the raw one the watchers read.
struct Stubs {
  std::unique_ptr<v1::Sessions::Stub> typed;
  std::unique_ptr<grpc::GenericStub> raw;
};

std::vector<Stubs> Channels(const std::string& address, int n) {
  std::vector<Stubs> stubs;
  for (int c = 0; c < n; ++c) {
    grpc::ChannelArguments args;
    args.SetInt("covplan.bench.channel", c);  // distinct arguments: distinct connections
    auto channel = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
    stubs.push_back({v1::Sessions::NewStub(channel), std::make_unique<grpc::GenericStub>(channel)});
  }
  return stubs;
}

// Watchers arrive 50 at a time, 20 ms apart: thousands opened in one instant would be refused in
// part (RESOURCE_EXHAUSTED: more opens than --max-inflight wait for the server's pool) and would
// have to retry with backoff.
void Arrive(int w) {
  if (w > 0 && w % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

std::string Must(const grpc::Status& s, const char* what) {
  if (!s.ok()) {
    std::fprintf(stderr, "load_bench: %s: %s\n", what, s.error_message().c_str());
    std::exit(1);
  }
  return "";
}

std::vector<std::string> StartSessions(v1::Sessions::Stub* stub, const std::string& region, int sessions, int agents,
                                       double rate) {
  std::vector<std::string> ids;
  for (int s = 0; s < sessions; ++s) {
    v1::CreateSessionRequest request;
    request.set_region_id(region);
    for (int a = 0; a < agents; ++a) request.add_agents()->set_id("robot-" + std::to_string(a));
    request.set_rate_hz(rate);
    v1::Session session;
    grpc::ClientContext ctx;
    Must(stub->CreateSession(&ctx, request, &session), "CreateSession");
    ids.push_back(session.id());
  }
  return ids;
}

void StopSessions(v1::Sessions::Stub* stub, const std::vector<std::string>& ids) {
  for (const std::string& id : ids) {
    v1::DeleteRequest del;
    del.set_id(id);
    google::protobuf::Empty empty;
    grpc::ClientContext ctx;
    stub->DeleteSession(&ctx, del, &empty).ok();
  }
}

struct Row {
  std::string scenario;
  int streams = 0;
  double fps = 0, expected_fps = 0, p50 = 0, p99 = 0;
  int64_t skipped = 0;
  double rss = 0, cpu = 0, client_cpu = 0;
};

Row RowOf(const Samples& all, double wall) {
  Row r;
  r.fps = all.frames / wall;
  r.p50 = Percentile(all.latency_ms, 0.5);
  r.p99 = Percentile(all.latency_ms, 0.99);
  r.skipped = all.skipped;
  return r;
}

void PrintHeader() {
  std::printf("| %-34s | %7s | %9s | %9s | %8s | %8s | %8s | %8s | %5s | %6s |\n", "scenario", "streams", "frames/s",
              "expected", "p50 ms", "p99 ms", "skipped", "RSS MiB", "CPU", "client");
  std::printf("|%s|%s|%s|%s|%s|%s|%s|%s|%s|%s|\n", std::string(36, '-').c_str(), std::string(9, '-').c_str(),
              std::string(11, '-').c_str(), std::string(11, '-').c_str(), std::string(10, '-').c_str(),
              std::string(10, '-').c_str(), std::string(10, '-').c_str(), std::string(10, '-').c_str(),
              std::string(7, '-').c_str(), std::string(8, '-').c_str());
}

void PrintRow(const Row& r) {
  std::printf("| %-34s | %7d | %9.0f | %9.0f | %8.2f | %8.2f | %8lld | %8.0f | %5.2f | %6.2f |\n", r.scenario.c_str(),
              r.streams, r.fps, r.expected_fps, r.p50, r.p99, static_cast<long long>(r.skipped), r.rss, r.cpu,
              r.client_cpu);
  std::fflush(stdout);
}

// The processes' usage together.
ProcessUsage Usage(const std::vector<pid_t>& pids) {
  ProcessUsage all;
  for (pid_t p : pids) {
    const ProcessUsage u = Usage(p);
    all.cpu_seconds += u.cpu_seconds;
    all.rss_mib += u.rss_mib;
    all.peak_rss_mib += u.peak_rss_mib;
  }
  return all;
}

// CPU is that of `servers` together over the window, RSS their largest sum; the client's (this
// process, every watcher and fleet) beside it.
template <typename Run>
Row Measure(const std::vector<pid_t>& servers, int seconds, Run&& collect) {
  std::this_thread::sleep_for(std::chrono::seconds(2));  // warm-up: every stream has its first frame
  const ProcessUsage before = Usage(servers), client_before = Usage(getpid());
  g_measuring = true;
  const auto start = Clock::now();
  double rss = 0;
  for (int s = 0; s < seconds; ++s) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    rss = std::max(rss, Usage(servers).rss_mib);
  }
  g_measuring = false;
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const ProcessUsage after = Usage(servers), client_after = Usage(getpid());
  Row row = collect(wall);
  row.client_cpu = (client_after.cpu_seconds - client_before.cpu_seconds) / wall;
  row.rss = rss;
  row.cpu = (after.cpu_seconds - before.cpu_seconds) / wall;
  return row;
}

void StopServer(pid_t pid) {
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
}

#ifdef COVPLAN_BENCH_REPLICAS
// The watch scenario on `k` replicas of one PostgreSQL store relaying over one Redis.
void RunReplicas(const Options& o, const std::string& geojson, const std::string& data_dir) {
  absl::StatusOr<std::unique_ptr<covplan::testing::PostgresServer>> pg = covplan::testing::PostgresServer::Start();
  absl::StatusOr<std::unique_ptr<covplan::testing::RedisServer>> redis = covplan::testing::RedisServer::Start();
  if (!pg.ok() || !redis.ok()) {
    std::fprintf(stderr, "load_bench: replicas: %s %s\n", std::string(pg.status().message()).c_str(),
                 std::string(redis.status().message()).c_str());
    return;
  }
  absl::StatusOr<std::string> url = (*pg)->Database("load_bench");
  if (!url.ok()) return;
  std::vector<Child> replicas;
  std::vector<pid_t> pids;
  std::vector<std::unique_ptr<v1::Sessions::Stub>> control;
  for (int i = 0; i < o.replicas; ++i) {
    replicas.push_back(StartServer(data_dir + "_r" + std::to_string(i), o.vertices,
                                   {"--store", *url, "--redis", (*redis)->address()}));
    pids.push_back(replicas.back().pid);
    control.push_back(
        v1::Sessions::NewStub(grpc::CreateChannel(replicas.back().address, grpc::InsecureChannelCredentials())));
  }
  pids.push_back((*redis)->pid());
  auto regions = v1::Regions::NewStub(grpc::CreateChannel(replicas[0].address, grpc::InsecureChannelCredentials()));
  v1::CreateRegionRequest upload;
  upload.set_geojson(geojson);
  v1::Region region;
  {
    grpc::ClientContext ctx;
    Must(regions->CreateRegion(&ctx, upload, &region), "CreateRegion (replicas)");
  }
  {
    v1::GetMapRequest request;
    request.set_region_id(region.id());
    v1::MapSummary summary;
    grpc::ClientContext ctx;
    Must(regions->GetMap(&ctx, request, &summary), "GetMap (replicas)");
  }
  // Session s is created through (and run by) replica s % k.
  std::vector<std::string> ids;
  for (int s = 0; s < o.sessions; ++s) {
    ids.push_back(StartSessions(control[s % o.replicas].get(), region.id(), 1, o.agents, o.rate)[0]);
  }
  std::vector<std::vector<Stubs>> stubs;
  for (const Child& r : replicas) stubs.push_back(Channels(r.address, std::max(1, o.channels / o.replicas)));
  std::vector<std::unique_ptr<Watcher>> watchers;
  std::vector<bool> relayed;
  for (int w = 0; w < o.watchers; ++w) {
    // Replica and session independent of each other: about (k-1)/k of the watchers are relayed.
    const int at = w % o.replicas, session = (w / o.replicas) % o.sessions;
    auto& pool = stubs[at];
    Arrive(w);
    watchers.push_back(std::make_unique<Watcher>(pool[(w / o.replicas) % pool.size()].raw.get(), ids[session]));
    relayed.push_back(session % o.replicas != at);
  }
  Samples local, relay;
  double wall = 1;
  Row all = Measure(pids, o.seconds, [&](double measured) {
    wall = measured;
    Samples every;
    for (auto& w : watchers) w->Cancel();
    for (size_t w = 0; w < watchers.size(); ++w) {
      watchers[w]->WaitAndCollect(relayed[w] ? relay : local);
    }
    for (Samples* s : {&local, &relay}) every.Add(s->latency_ms, s->frames, s->skipped);
    return RowOf(every, wall);
  });
  const int n_relayed = static_cast<int>(std::count(relayed.begin(), relayed.end(), true));
  for (auto [samples, name, streams] : {std::tuple{&local, "on the session's replica", o.watchers - n_relayed},
                                        std::tuple{&relay, "relayed over Redis", n_relayed}}) {
    Row r = RowOf(*samples, wall);
    r.scenario = std::string("  ") + name;
    r.streams = streams;
    r.expected_fps = streams * o.rate;
    PrintRow(r);
  }
  char name[80];
  std::snprintf(name, sizeof name, "watch, %d replicas + Redis: all", o.replicas);
  all.scenario = name;
  all.streams = o.watchers;
  all.expected_fps = o.watchers * o.rate;
  PrintRow(all);
  for (int s = 0; s < o.sessions; ++s) StopSessions(control[s % o.replicas].get(), {ids[s]});
  for (const Child& r : replicas) StopServer(r.pid);
  for (int i = 0; i < o.replicas; ++i) std::filesystem::remove_all(data_dir + "_r" + std::to_string(i));
}
#endif

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--scenarios") {
      o.scenarios = argv[i + 1];
      continue;
    }
    const double v = std::stod(argv[i + 1]);
    if (flag == "--watchers")
      o.watchers = static_cast<int>(v);
    else if (flag == "--sessions")
      o.sessions = static_cast<int>(v);
    else if (flag == "--agents")
      o.agents = static_cast<int>(v);
    else if (flag == "--rate")
      o.rate = v;
    else if (flag == "--seconds")
      o.seconds = static_cast<int>(v);
    else if (flag == "--drive-agents")
      o.drive_agents = static_cast<int>(v);
    else if (flag == "--drive-rate")
      o.drive_rate = v;
    else if (flag == "--vertices")
      o.vertices = static_cast<int>(v);
    else if (flag == "--channels")
      o.channels = static_cast<int>(v);
    else if (flag == "--replicas")
      o.replicas = static_cast<int>(v);
    else if (flag == "--settle")
      o.settle_s = static_cast<int>(v);
    else {
      std::fprintf(stderr, "load_bench: unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  const std::string data_dir =
      std::filesystem::temp_directory_path() / ("covplan_load_bench_" + std::to_string(getpid()));
  std::filesystem::remove_all(data_dir);
  Child server = StartServer(data_dir, o.vertices);
  auto channel = grpc::CreateChannel(server.address, grpc::InsecureChannelCredentials());
  auto regions = v1::Regions::NewStub(channel);
  auto sessions = v1::Sessions::NewStub(channel);

  std::ifstream in(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  const std::string geojson((std::istreambuf_iterator<char>(in)), {});
  v1::CreateRegionRequest upload;
  upload.set_geojson(geojson);
  v1::Region region;
  {
    grpc::ClientContext ctx;
    Must(regions->CreateRegion(&ctx, upload, &region), "CreateRegion");
  }
  // The first GetMap builds the map; the rest are cache hits.
  std::vector<double> hits;
  v1::MapSummary summary;
  for (int k = 0; k < 201; ++k) {
    v1::GetMapRequest request;
    request.set_region_id(region.id());
    grpc::ClientContext ctx;
    const auto t0 = Clock::now();
    Must(regions->GetMap(&ctx, request, &summary), "GetMap");
    if (k > 0) hits.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::printf("covplan-server load benchmark: yard region, %d-vertex map (%d built), server pid %d\n\n", o.vertices,
              summary.vertices(), server.pid);
  PrintHeader();
  {
    Row r;
    r.scenario = "GetMap, cached (unary)";
    r.streams = 1;
    r.p50 = Percentile(hits, 0.5);
    r.p99 = Percentile(hits, 0.99);
    const ProcessUsage u = Usage(server.pid);
    r.rss = u.rss_mib;
    PrintRow(r);
  }

  // Watchers of M sessions.
  if (o.Runs("watch")) {
    const std::vector<std::string> ids = StartSessions(sessions.get(), region.id(), o.sessions, o.agents, o.rate);
    if (o.settle_s > 0) {
      // The sessions' own work apart: once settled from the depot their bars stop and their
      // targets are kept, so what the watchers add is the fan-out alone.
      std::this_thread::sleep_for(std::chrono::seconds(o.settle_s));
      Row alone = Measure({server.pid}, o.seconds, [](double) { return Row(); });
      alone.scenario = "  the sessions alone, no stream";
      PrintRow(alone);
    }
    auto stubs = Channels(server.address, o.channels);
    std::vector<std::unique_ptr<Watcher>> watchers;
    for (int w = 0; w < o.watchers; ++w) {
      Arrive(w);
      watchers.push_back(std::make_unique<Watcher>(stubs[w % stubs.size()].raw.get(), ids[w % ids.size()]));
    }
    Samples all;
    Row row = Measure({server.pid}, o.seconds, [&](double wall) {
      for (auto& w : watchers) w->Cancel();
      for (auto& w : watchers) w->WaitAndCollect(all);
      return RowOf(all, wall);
    });
    char name[64];
    std::snprintf(name, sizeof name, "watch: %d sessions x %d agents, %g Hz", o.sessions, o.agents, o.rate);
    row.scenario = name;
    row.streams = o.watchers;
    row.expected_fps = o.watchers * o.rate;
    PrintRow(row);
    all.PrintTrouble();
    StopSessions(sessions.get(), ids);
  }

  // Fleets driving M sessions of N agents.
  if (o.Runs("drive")) {
    const std::vector<std::string> ids =
        StartSessions(sessions.get(), region.id(), o.sessions, o.drive_agents, o.drive_rate);
    auto stubs = Channels(server.address, std::min<int>(o.channels, o.sessions));
    std::vector<std::unique_ptr<Driver>> drivers;
    for (size_t s = 0; s < ids.size(); ++s)
      drivers.push_back(std::make_unique<Driver>(stubs[s % stubs.size()].typed.get(), ids[s]));
    int64_t reports = 0;
    Row row = Measure({server.pid}, o.seconds, [&](double wall) {
      Samples all;
      for (auto& d : drivers) reports += d->StopAndCollect(all);
      return RowOf(all, wall);
    });
    char name[64];
    std::snprintf(name, sizeof name, "drive: %d sessions x %d agents, %g Hz", o.sessions, o.drive_agents, o.drive_rate);
    row.scenario = name;
    row.streams = o.sessions;
    row.expected_fps = o.sessions * o.drive_rate;
    PrintRow(row);
    std::printf("\ndrive reports sent: %lld (%.0f per second, each with every agent's position)\n",
                static_cast<long long>(reports), reports / static_cast<double>(o.seconds + 2));
    StopSessions(sessions.get(), ids);
  }
  const ProcessUsage end = Usage(server.pid);
  std::printf("server peak RSS over the run: %.0f MiB\n", end.peak_rss_mib);
  StopServer(server.pid);
  std::filesystem::remove_all(data_dir);
#ifdef COVPLAN_BENCH_REPLICAS
  if (o.replicas > 0 && o.Runs("replicas")) {
    std::printf(
        "\nthe watch scenario again on %d replicas of one PostgreSQL store, relaying over Redis "
        "(CPU and RSS: the replicas' and Redis's together)\n\n",
        o.replicas);
    PrintHeader();
    RunReplicas(o, geojson, data_dir);
  }
#endif
  return 0;
}
