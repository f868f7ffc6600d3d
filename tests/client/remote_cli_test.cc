// The CLI against a real in-process server: every server subcommand, exit codes, JSON output,
// and the progress bar on a terminal (a pseudo-terminal) and not otherwise.
#include <pty.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

struct Result {
  int code;
  std::string out, err;
};

class RemoteCliTest : public ServerTest {
 protected:
  void SetUp() override { StartServer("remote_cli"); }
  Result Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"covplan", "--server", server_->grpc_address()});
    std::ostringstream out, err;
    const int code = RunCli(args, out, err);
    return {code, out.str(), err.str()};
  }
  static std::string Example(const char* name) { return std::string(COVPLAN_SOURCE_DIR) + "/examples/" + name; }
};

TEST_F(RemoteCliTest, RegionsAndDensities) {
  Result up = Run({"region", "upload", Example("yard.geojson")});
  ASSERT_EQ(up.code, 0) << up.err;
  const std::string id = up.out.substr(0, up.out.find('\n'));
  EXPECT_EQ(id.rfind("rgn_", 0), 0u);
  Result again = Run({"region", "upload", Example("yard.geojson"), "--json"});
  ASSERT_EQ(again.code, 0);
  EXPECT_EQ(json::parse(again.out)["id"], id);
  EXPECT_FALSE(json::parse(again.out)["created"].get<bool>());

  Result list = Run({"region", "list", "--json"});
  ASSERT_EQ(list.code, 0) << list.err;
  ASSERT_EQ(json::parse(list.out).size(), 1u);
  EXPECT_NE(Run({"region", "list"}).out.find(id), std::string::npos);
  Result show = Run({"region", "show", id});
  EXPECT_NE(show.out.find("\"Polygon\""), std::string::npos);

  Result map = Run({"map", id, "--json"});
  ASSERT_EQ(map.code, 0) << map.err;
  const json summary = json::parse(map.out);
  EXPECT_GT(summary["modulus"].get<double>(), 0);
  EXPECT_EQ(summary["targetVertices"], 3000);  // the server's default, not the local one
  EXPECT_TRUE(map.err.empty()) << "no progress bar when stderr is not a terminal: " << map.err;

  const std::string points = ::testing::TempDir() + "/covplan_points.json";
  std::ofstream(points) << "[[10, 10], [100, 60]]";
  Result annulus = Run({"region", "points", id, points});
  ASSERT_EQ(annulus.code, 0) << annulus.err;
  const json w = json::parse(annulus.out);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_LE(std::hypot(w[0][0].get<double>(), w[0][1].get<double>()), 1 + 1e-12);
  std::ofstream(points) << w.dump();
  Result back = Run({"region", "points", id, points, "--to-world"});
  ASSERT_EQ(back.code, 0) << back.err;
  EXPECT_NEAR(json::parse(back.out)[1][0].get<double>(), 100, 1e-6);
  Result full = Run({"region", "points", id, points, "--to-world", "--json"});
  ASSERT_EQ(full.code, 0) << full.err;
  const json response = json::parse(full.out);
  EXPECT_NEAR(response["points"][1]["x"].get<double>(), 100, 1e-6);
  EXPECT_GT(response["innerRadius"].get<double>(), 0);
  EXPECT_EQ(Run({"region", "points", id, points, "--to-world", "--to-input"}).code, 2);

  Result density = Run({"density", "upload", Example("case_study_density.json")});
  ASSERT_EQ(density.code, 0) << density.err;
  const std::string density_id = density.out.substr(0, density.out.find('\n'));
  EXPECT_EQ(density_id.rfind("dns_", 0), 0u);
  EXPECT_NE(Run({"density", "list"}).out.find(density_id), std::string::npos);
  EXPECT_EQ(Run({"density", "delete", density_id}).code, 0);
  EXPECT_EQ(Run({"region", "delete", id}).code, 0);

  Result gone = Run({"region", "show", id});
  EXPECT_EQ(gone.code, 2);
  EXPECT_NE(gone.err.find(id + " not found"), std::string::npos) << gone.err;
  Result bad = Run({"region", "upload", Example("case_study_density.json")});
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("case_study_density.json"), std::string::npos) << bad.err;
}

TEST_F(RemoteCliTest, PlanMatchesTheLocalPlan) {
  const std::vector<std::string> plan = {
      "plan",  Example("case_study.geojson"), "--agents", "3", "--k-star", "2", "--t-eps", "4", "--vertices", "3000",
      "--json"};
  Result remote = Run(plan);
  ASSERT_EQ(remote.code, 0) << remote.err;
  std::vector<std::string> local_args = plan;
  local_args.insert(local_args.begin(), "covplan");
  std::ostringstream out, err;
  ASSERT_EQ(RunCli(local_args, out, err), 0) << err.str();
  const json a = json::parse(remote.out), b = json::parse(out.str());
  // The same JSON contract, field for field; the same numbers where the mesh is the same.
  for (const auto& [key, value] : b.items()) EXPECT_TRUE(a.contains(key)) << key;
  for (const auto& [key, value] : a.items()) EXPECT_TRUE(b.contains(key)) << key;
  EXPECT_EQ(a["strategy"], b["strategy"]);
  EXPECT_EQ(a["workloads"].size(), 3u);
  EXPECT_NEAR(a["totalMass"].get<double>(), b["totalMass"].get<double>(), 1e-6 * b["totalMass"].get<double>());
  EXPECT_LT(a["imbalance"].get<double>(), 0.01);
}

TEST_F(RemoteCliTest, SessionStartWatchDriveStop) {
  const std::string region = Run({"region", "upload", Example("yard.geojson")}).out.substr(0, 20);
  // Agents driven below are lost after --lost-after seconds of silence, and the render at the end
  // draws the trajectories of active agents: 60 s, not the default 2 s, so that a slow build
  // (ASan, a loaded machine) between the drive and the render loses nobody.
  Result start =
      Run({"session", "start", region, "--agent", "r1=10,10", "--agents", "2", "--rate", "20", "--lost-after", "60"});
  ASSERT_EQ(start.code, 0) << start.err;
  const std::string id = start.out.substr(0, start.out.find('\n'));
  EXPECT_EQ(id.rfind("ses_", 0), 0u);
  EXPECT_NE(Run({"session", "list"}).out.find(id), std::string::npos);

  Result watch = Run({"watch", id, "--frames", "3", "--json"});
  ASSERT_EQ(watch.code, 0) << watch.err;
  std::istringstream lines(watch.out);
  std::string line;
  int frames = 0;
  while (std::getline(lines, line)) {
    const json frame = json::parse(line);
    EXPECT_EQ(frame["sessionId"], id);
    EXPECT_EQ(frame["agents"].size(), 3u);
    ++frames;
  }
  EXPECT_EQ(frames, 3);
  Result view = Run({"watch", id, "--frames", "1"});
  EXPECT_NE(view.out.find("imbalance"), std::string::npos);
  EXPECT_NE(view.out.find("r1"), std::string::npos);

  const std::string positions = ::testing::TempDir() + "/covplan_positions.jsonl";
  std::ofstream(positions) << R"({"reports":[{"agentId":"r1","position":{"x":12,"y":11}}]})"
                           << "\n"
                           << R"({"reports":[{"agentId":"r1","position":{"x":13,"y":11}}]})"
                           << "\n";
  Result drive = Run({"drive", id, "--positions", positions, "--json"});
  ASSERT_EQ(drive.code, 0) << drive.err;
  // The session has taken the fleet's measurements: frames carry what r1 reported.
  EXPECT_NE(drive.out.find("\"reported\":{\"x\":13"), std::string::npos) << drive.out.substr(0, 400);
  std::ofstream(positions) << R"({"reports":[{"agentId":"nobody","position":{"x":1,"y":1}}]})"
                           << "\n";
  Result unknown = Run({"drive", id, "--positions", positions});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.err.find("reports[0].agent_id"), std::string::npos) << unknown.err;

  Result joined = Run({"session", "update", id, "--join", "r9=100,10", "--json"});
  ASSERT_EQ(joined.code, 0) << joined.err;
  EXPECT_EQ(json::parse(joined.out)["spec"]["agents"].size(), 4u);
  EXPECT_EQ(Run({"session", "update", id, "--leave", "r9"}).code, 0);
  Result gains = Run({"session", "update", id, "--k-psi", "0.05", "--json"});
  ASSERT_EQ(gains.code, 0) << gains.err;
  EXPECT_DOUBLE_EQ(json::parse(gains.out)["spec"]["parameters"]["kPsi"].get<double>(), 0.05);
  EXPECT_EQ(Run({"session", "update", id, "--density", Example("case_study_density.json")}).code, 0);
  Result two = Run({"session", "update", id, "--leave", "a1", "--k-p", "0.2"});
  EXPECT_EQ(two.code, 2);
  EXPECT_NE(two.err.find("exactly one"), std::string::npos);
  // Pause one agent, stop every one, resume: each agent's control as asked.
  auto controls = [](const Result& r) {
    std::map<std::string, std::string> out;
    const json session = json::parse(r.out);  // named: a range over a temporary's member dangles
    for (const json& a : session["state"]["agents"]) out[a["id"]] = a.value("control", "");
    return out;
  };
  Result paused = Run({"session", "update", id, "--pause", "--agent-ids", "r1", "--json"});
  ASSERT_EQ(paused.code, 0) << paused.err;
  EXPECT_EQ(controls(paused)["r1"], "CONTROL_PAUSED");
  EXPECT_EQ(controls(paused)["a1"], "CONTROL_RUNNING");
  Result stopped = Run({"session", "update", id, "--emergency-stop", "--json"});
  ASSERT_EQ(stopped.code, 0) << stopped.err;
  for (const auto& [agent, control] : controls(stopped)) EXPECT_EQ(control, "CONTROL_STOPPED") << agent;
  Result resumed = Run({"session", "update", id, "--resume", "--json"});
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  for (const auto& [agent, control] : controls(resumed)) EXPECT_EQ(control, "CONTROL_RUNNING") << agent;
  Result nobody = Run({"session", "update", id, "--pause", "--agent-ids", "r1,zz"});
  EXPECT_EQ(nobody.code, 2) << nobody.err;
  EXPECT_NE(nobody.err.find("pause.agent_ids[1]"), std::string::npos) << nobody.err;

  // A picture of the live partition, with trajectories over 5 frames.
  const std::string svg = ::testing::TempDir() + "/covplan_session.svg";
  Result render = Run({"render", "--session", id, "--frames", "5", "-o", svg});
  ASSERT_EQ(render.code, 0) << render.err;
  std::ifstream in(svg);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  auto count = [&](const std::string& what) {
    int n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("class=\"trajectory\""), 3);
  EXPECT_EQ(count("class=\"bar\""), 6);  // polylines in the region and rays in the annulus
  EXPECT_EQ(Run({"render", "--session", "ses_nope", "-o", svg}).code, 2);

  EXPECT_EQ(Run({"session", "stop", id}).code, 0);
  EXPECT_EQ(Run({"session", "stop", id}).code, 2);
  Result bad_agent = Run({"session", "start", region, "--agent", "r1=ten,10"});
  EXPECT_EQ(bad_agent.code, 2);
  EXPECT_NE(bad_agent.err.find("--agent"), std::string::npos);
}

std::string StderrOf(const std::vector<std::string>& args, bool terminal);

TEST_F(RemoteCliTest, RemoteMapAndPlanShowTheServersProgressOnATerminal) {
  const std::vector<std::string> plan = {COVPLAN_CLI_PATH,
                                         "--server",
                                         server_->grpc_address(),
                                         "plan",
                                         Example("yard.geojson"),
                                         "--agents",
                                         "3",
                                         "--k-star",
                                         "3",
                                         "--t-eps",
                                         "3",
                                         "--max-time",
                                         "300"};
  const std::string shown = StderrOf(plan, true);
  EXPECT_NE(shown.find("search"), std::string::npos) << shown;
  EXPECT_NE(shown.find("100%"), std::string::npos) << shown;
  EXPECT_EQ(StderrOf(plan, false), "");
  // A large upload (a 400 x 400 raster, about 1.5 MB) shows its bytes going out.
  const std::string raster = ::testing::TempDir() + "/covplan_raster.json";
  {
    std::ofstream file(raster);
    file << R"({"type": "raster", "bounds": [0, 0, 120, 70], "width": 400, "height": 400, "values": [)";
    for (int k = 0; k < 400 * 400; ++k) file << (k ? "," : "") << 1.0 + (k % 97) * 0.01;
    file << "]}";
  }
  const std::string uploading =
      StderrOf({COVPLAN_CLI_PATH, "--server", server_->grpc_address(), "density", "upload", raster}, true);
  EXPECT_NE(uploading.find("upload"), std::string::npos) << uploading;
  EXPECT_NE(uploading.find("100%"), std::string::npos) << uploading;
  const std::vector<std::string> map = {
      COVPLAN_CLI_PATH, "--server", server_->grpc_address(), "map", Example("case_study.geojson"),
      "--vertices",     "4000"};
  const std::string building = StderrOf(map, true);
  EXPECT_NE(building.find("\r["), std::string::npos) << building;
}

TEST(CliServerTest, ServerCommandsNeedAServerAndAnUnreachableOneIsARuntimeFailure) {
  std::ostringstream out, err;
  unsetenv("COVPLAN_SERVER");
  EXPECT_EQ(RunCli({"covplan", "region", "list"}, out, err), 2);
  EXPECT_NE(err.str().find("--server"), std::string::npos);
  std::ostringstream out2, err2;
  EXPECT_EQ(RunCli({"covplan", "--server", "127.0.0.1:1", "region", "list"}, out2, err2), 1);
  EXPECT_NE(err2.str().find("unavailable"), std::string::npos) << err2.str();
  const std::vector<std::vector<std::string>> commands = {{"map"},
                                                          {"plan"},
                                                          {"render"},
                                                          {"watch"},
                                                          {"drive"},
                                                          {"region"},
                                                          {"region", "upload"},
                                                          {"region", "list"},
                                                          {"region", "show"},
                                                          {"region", "delete"},
                                                          {"density"},
                                                          {"density", "upload"},
                                                          {"density", "list"},
                                                          {"density", "delete"},
                                                          {"session"},
                                                          {"session", "start"},
                                                          {"session", "list"},
                                                          {"session", "stop"},
                                                          {"session", "update"},
                                                          {"region", "points"}};
  for (std::vector<std::string> command : commands) {
    command.insert(command.begin(), "covplan");
    command.push_back("--help");
    std::ostringstream o, e;
    EXPECT_EQ(RunCli(command, o, e), 0) << command[1];
    EXPECT_NE(o.str().find("Usage"), std::string::npos) << command[1] << ": " << o.str();
  }
}

// Runs the covplan binary with stderr on a pseudo-terminal (or a pipe) and returns what it wrote.
std::string StderrOf(const std::vector<std::string>& args, bool terminal) {
  int fds[2] = {-1, -1};
  if (terminal) {
    if (openpty(&fds[0], &fds[1], nullptr, nullptr, nullptr) != 0) return "openpty failed";
  } else if (pipe(fds) != 0) {
    return "pipe failed";
  }
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], STDERR_FILENO);
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, STDOUT_FILENO);
    close(fds[0]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(COVPLAN_CLI_PATH, argv.data());
    _exit(127);
  }
  close(fds[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t n; (n = read(fds[0], buffer, sizeof buffer)) > 0;) text.append(buffer, n);
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return text;
}

TEST(CliProgressTest, ABarOnATerminalAndNothingOtherwise) {
  const std::vector<std::string> map = {
      COVPLAN_CLI_PATH, "map", std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson", "--vertices", "3000"};
  const std::string tty = StderrOf(map, true);
  EXPECT_NE(tty.find("\r["), std::string::npos) << tty;
  EXPECT_NE(tty.find("100%"), std::string::npos) << tty;
  EXPECT_EQ(StderrOf(map, false), "");
  std::vector<std::string> quiet = map;
  quiet.push_back("--quiet");
  EXPECT_EQ(StderrOf(quiet, true), "");

  // The plan search reports its rotations.
  const std::vector<std::string> plan = {COVPLAN_CLI_PATH,
                                         "plan",
                                         std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson",
                                         "--agents",
                                         "3",
                                         "--vertices",
                                         "3000",
                                         "--k-star",
                                         "4",
                                         "--t-eps",
                                         "3",
                                         "--max-time",
                                         "300"};
  const std::string searching = StderrOf(plan, true);
  EXPECT_NE(searching.find("search"), std::string::npos) << searching;
  EXPECT_NE(searching.find("100%"), std::string::npos) << searching;
  EXPECT_EQ(StderrOf(plan, false), "");
}

}  // namespace
}  // namespace covplan::testing

namespace covplan::testing {
namespace {

// The CLI over TLS with an API key: --ca and --api-key (or COVPLAN_API_KEY), and the errors a
// user sees without them.
TEST(RemoteCliTls, TlsAndApiKeys) {
  const std::string tls = std::string(COVPLAN_SOURCE_DIR) + "/tests/data/tls/";
  const ServerConfig c = TlsConfigWithKey("cli_tls", "cli-key-123", "fleet");
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
  ASSERT_TRUE(server.ok()) << server.status();
  ASSERT_TRUE((*server)->WaitUntilReady(60));
  const std::string address = "localhost:" + std::to_string((*server)->grpc_port());
  auto run = [&](std::vector<std::string> args) {
    std::ostringstream out, err;
    const int code = RunCli(args, out, err);
    return Result{code, out.str(), err.str()};
  };
  const std::string yard = std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson";
  Result ok = run(
      {"covplan", "--server", address, "--ca", tls + "ca.pem", "--api-key", "cli-key-123", "region", "upload", yard});
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("rgn_"), std::string::npos) << ok.out;
  setenv("COVPLAN_API_KEY", "cli-key-123", 1);
  Result env = run({"covplan", "--server", address, "--ca", tls + "ca.pem", "region", "list"});
  unsetenv("COVPLAN_API_KEY");
  EXPECT_EQ(env.code, 0) << env.err;
  Result no_key = run({"covplan", "--server", address, "--ca", tls + "ca.pem", "region", "list"});
  EXPECT_NE(no_key.code, 0);
  EXPECT_NE(no_key.err.find("authorization"), std::string::npos) << no_key.err;
  Result plaintext = run({"covplan", "--server", address, "--api-key", "cli-key-123", "region", "list"});
  EXPECT_NE(plaintext.code, 0);
  EXPECT_NE(plaintext.err.find("unavailable"), std::string::npos) << plaintext.err;
}

}  // namespace
}  // namespace covplan::testing
