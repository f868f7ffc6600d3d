// What can be checked of the container files without a container engine: the scripts and paths
// the Dockerfile names exist, and the ports and environment variables it, the compose file and
// the Kubernetes manifest set are the server's own.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "covplan/server/server_flags.h"

namespace covplan {
namespace {

const std::string kSource = COVPLAN_SOURCE_DIR;

std::string Read(const std::string& relative) {
  std::ifstream in(kSource + "/" + relative);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::smatch> All(const std::string& text, const std::regex& pattern) {
  std::vector<std::smatch> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), pattern); it != std::sregex_iterator(); ++it) {
    out.push_back(*it);
  }
  return out;
}

// A shell command's output.
std::string Output(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return out;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  ::pclose(pipe);
  return out;
}

// The Debian packages an installed package depends on (names only, alternatives included).
std::set<std::string> Depends(const std::string& package) {
  std::set<std::string> out;
  const std::string line = Output("dpkg-query -W -f='${Depends},${Pre-Depends}' " + package + " 2>/dev/null");
  for (const auto& m : All(line, std::regex(R"(([a-z0-9][a-z0-9.+-]+)(:any)?( \([^)]*\))?)"))) out.insert(m[1]);
  return out;
}

// The Dockerfile's ENV block as name -> value.
std::map<std::string, std::string> DockerEnv(const std::string& dockerfile) {
  std::map<std::string, std::string> env;
  for (const auto& m : All(dockerfile, std::regex(R"((COVPLAN_[A-Z_]+)=(\S+))"))) env[m[1]] = m[2];
  return env;
}

TEST(ContainerFilesTest, TheDockerfileBuildsWithTheScriptsCiRuns) {
  const std::string dockerfile = Read("docker/Dockerfile");
  ASSERT_FALSE(dockerfile.empty());
  const auto scripts = All(dockerfile, std::regex(R"(bash (scripts/[\w.-]+))"));
  std::set<std::string> named;
  for (const auto& m : scripts) {
    named.insert(m[1]);
    EXPECT_TRUE(std::filesystem::exists(kSource + "/" + m[1].str())) << m[1];
  }
  EXPECT_TRUE(named.count("scripts/install-deps.sh"));
  EXPECT_TRUE(named.count("scripts/build.sh"));
  // CI runs the same build script (through scripts/test.sh).
  EXPECT_NE(Read("scripts/test.sh").find("bash scripts/build.sh"), std::string::npos);
  // What the runtime stage copies out of the build exists where build.sh puts it.
  for (const auto& m : All(dockerfile, std::regex(R"(COPY --from=build /src/(\S+))"))) {
    const std::string target = m[1];
    EXPECT_TRUE(target == "build/server/covplan-server" || target == "build/client/covplan") << target;
  }
  EXPECT_NE(std::string(COVPLAN_SERVER_PATH).find("/server/covplan-server"), std::string::npos);
  for (const auto& m : All(dockerfile, std::regex(R"(\nCOPY (?!--)(\S+) )"))) {
    if (m[1] == ".") continue;
    EXPECT_TRUE(std::filesystem::exists(kSource + "/" + m[1].str())) << m[1];
  }
  EXPECT_NE(dockerfile.find("USER covplan"), std::string::npos);
  EXPECT_NE(dockerfile.find("VOLUME [\"/var/lib/covplan\"]"), std::string::npos);
}

// The build stage installs what the build needs and not what only the tests run (a browser, the
// database and Redis servers); CI's full list has those.
TEST(ContainerFilesTest, TheBuildStageInstallsNoTestOnlyPackages) {
  EXPECT_NE(Read("docker/Dockerfile").find("RUN bash scripts/install-deps.sh --build-only &&"), std::string::npos);
  auto list = [](const std::string& flags) {
    std::set<std::string> out;
    std::istringstream lines(Output("bash " + kSource + "/scripts/install-deps.sh " + flags + " --print"));
    for (std::string line; std::getline(lines, line);) out.insert(line);
    return out;
  };
  const std::set<std::string> build = list("--build-only"), all = list("");
  for (const char* p : {"libgrpc++-dev", "libcgal-dev", "libpq-dev", "libgtest-dev", "cmake"}) {
    EXPECT_TRUE(build.count(p)) << p;
  }
  for (const char* p : {"chromium", "postgresql", "redis-server", "clang", "python3-grpcio"}) {
    EXPECT_FALSE(build.count(p)) << p;
    EXPECT_TRUE(all.count(p)) << p;
  }
  for (const std::string& p : build) EXPECT_TRUE(all.count(p)) << p << " is built with but not installed for the tests";
  EXPECT_NE(std::system(("bash " + kSource + "/scripts/install-deps.sh --bogus 2>/dev/null").c_str()), 0);
}

// The runtime stage installs every library the server binary needs: the package of each of its
// DT_NEEDED libraries is named there, or is a dependency (to three levels) of one named there.
// (Caught: libpq5, when the PostgreSQL store came, and the image would not have started.)
TEST(ContainerFilesTest, TheRuntimeImageHasEveryLibraryTheServerLinks) {
  const std::string dockerfile = Read("docker/Dockerfile");
  const size_t runtime = dockerfile.find("FROM debian:bookworm-slim");
  ASSERT_NE(runtime, std::string::npos);
  const size_t install = dockerfile.find("apt-get install", runtime);
  ASSERT_NE(install, std::string::npos);
  const std::string list = dockerfile.substr(install, dockerfile.find("rm -rf", install) - install);
  std::set<std::string> provided = {"libc6", "libgcc-s1", "libstdc++6"};  // in every Debian image
  for (const auto& m : All(list, std::regex(R"(\b(lib[a-z0-9.+-]+|proj-data))"))) provided.insert(m[1]);
  std::set<std::string> frontier = provided;
  for (int level = 0; level < 3; ++level) {
    std::set<std::string> next;
    for (const std::string& p : frontier) {
      for (const std::string& d : Depends(p)) {
        if (provided.insert(d).second) next.insert(d);
      }
    }
    frontier = next;
  }
  // Each library as "<name> <resolved path>", then one dpkg -S for all of them (with and without
  // the /usr prefix: dpkg names a merged-/usr system's /lib files without it).
  const std::string resolved =
      Output(std::string("objdump -p ") + COVPLAN_SERVER_PATH +
             " | awk '/NEEDED/{print $2}' | while read l; do p=$(ldconfig -p | awk -v l=$l '$1==l{print $NF; exit}'); "
             "echo \"$l $(readlink -f \"$p\")\"; done");
  std::map<std::string, std::string> path_of;
  std::string query = "dpkg -S";
  std::istringstream lines(resolved);
  for (std::string lib, path; lines >> lib >> path;) {
    path_of[lib] = path;
    query += " " + path + (path.rfind("/usr/", 0) == 0 ? " " + path.substr(4) : "");
  }
  std::map<std::string, std::string> owner_of;  // path -> package
  std::istringstream owners(Output(query + " 2>/dev/null"));
  for (std::string line; std::getline(owners, line);) {
    const size_t colon = line.find(':'), sep = line.find(": ");
    if (colon == std::string::npos || sep == std::string::npos) continue;
    std::string path = line.substr(sep + 2);
    if (path.rfind("/usr/", 0) != 0) path = "/usr" + path;
    owner_of[path] = line.substr(0, colon);
  }
  int checked = 0;
  for (const auto& [lib, path] : path_of) {
    const std::string usr_path = path.rfind("/usr/", 0) == 0 ? path : "/usr" + path;
    ASSERT_TRUE(owner_of.count(usr_path)) << lib << " (" << path << ") belongs to no package";
    const std::string& owner = owner_of[usr_path];
    EXPECT_TRUE(provided.count(owner)) << lib << " needs package " << owner
                                       << ", which the Dockerfile's runtime stage does not install";
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(ContainerFilesTest, PortsAndVariablesAreTheServers) {
  const std::string dockerfile = Read("docker/Dockerfile");
  const auto env = DockerEnv(dockerfile);
  ASSERT_TRUE(env.count("COVPLAN_GRPC_PORT") && env.count("COVPLAN_HTTP_PORT") && env.count("COVPLAN_DATA_DIR"));
  // The server reads every variable the image sets, with the value the image means.
  for (const auto& [name, value] : env) setenv(name.c_str(), value.c_str(), 1);
  const char* argv[] = {"covplan-server"};
  std::ostringstream out;
  absl::StatusOr<std::optional<ServerConfig>> config = ParseServerConfig(1, argv, out);
  for (const auto& [name, value] : env) unsetenv(name.c_str());
  ASSERT_TRUE(config.ok()) << config.status();
  ASSERT_TRUE(config->has_value());
  const ServerConfig& c = **config;
  EXPECT_EQ(c.host, env.at("COVPLAN_HOST"));
  EXPECT_EQ(std::to_string(c.grpc_port), env.at("COVPLAN_GRPC_PORT"));
  EXPECT_EQ(std::to_string(c.http_port), env.at("COVPLAN_HTTP_PORT"));
  EXPECT_EQ(c.data_dir, env.at("COVPLAN_DATA_DIR"));
  EXPECT_EQ(c.load_region, env.at("COVPLAN_LOAD_REGION"));
  EXPECT_EQ(c.grpc_port, ServerConfig().grpc_port) << "the image keeps the server's default ports";
  EXPECT_EQ(c.http_port, ServerConfig().http_port);

  const std::string exposed = "EXPOSE " + env.at("COVPLAN_GRPC_PORT") + " " + env.at("COVPLAN_HTTP_PORT");
  EXPECT_NE(dockerfile.find(exposed), std::string::npos) << exposed;
  EXPECT_NE(dockerfile.find("http://127.0.0.1:" + env.at("COVPLAN_HTTP_PORT") + "/healthz"), std::string::npos);

  const std::string compose = Read("docker/compose.yaml");
  for (const std::string& port : {env.at("COVPLAN_GRPC_PORT"), env.at("COVPLAN_HTTP_PORT")}) {
    EXPECT_NE(compose.find("\"" + port + ":" + port + "\""), std::string::npos) << port;
  }
  EXPECT_NE(compose.find("covplan-data:" + env.at("COVPLAN_DATA_DIR")), std::string::npos);
  for (const auto& m : All(compose, std::regex(R"((COVPLAN_[A-Z_]+):)"))) {
    EXPECT_NE(Read("server/src/server_flags.cc").find("\"" + m[1].str() + "\""), std::string::npos) << m[1];
  }

  // One replica on the embedded store (a volume), and three on PostgreSQL and Redis.
  const std::string embedded = Read("docker/kubernetes-embedded.yaml");
  const std::string replicas = Read("docker/kubernetes.yaml");
  for (const std::string* k8s : {&embedded, &replicas}) {
    EXPECT_NE(k8s->find("containerPort: " + env.at("COVPLAN_GRPC_PORT")), std::string::npos);
    EXPECT_NE(k8s->find("containerPort: " + env.at("COVPLAN_HTTP_PORT")), std::string::npos);
    EXPECT_NE(k8s->find("path: /healthz"), std::string::npos);
    EXPECT_NE(k8s->find("path: /readyz"), std::string::npos);
    EXPECT_NE(k8s->find("mountPath: " + env.at("COVPLAN_DATA_DIR")), std::string::npos);
    for (const auto& m : All(*k8s, std::regex(R"(name: (COVPLAN_[A-Z_]+))"))) {
      EXPECT_NE(Read("server/src/server_flags.cc").find("\"" + m[1].str() + "\""), std::string::npos) << m[1];
    }
  }
  EXPECT_NE(embedded.find("kind: PersistentVolumeClaim"), std::string::npos);
  EXPECT_NE(embedded.find("replicas: 1"), std::string::npos);
  EXPECT_NE(replicas.find("replicas: 3"), std::string::npos);
  // The store's URL (with its password) from a Secret, Redis's address from a ConfigMap.
  EXPECT_NE(replicas.find("- name: COVPLAN_STORE\n              valueFrom:\n                secretKeyRef:"),
            std::string::npos);
  EXPECT_NE(replicas.find("- name: COVPLAN_REDIS\n              valueFrom:\n                configMapKeyRef:"),
            std::string::npos);
  // compose: the replicas' profile has the database, Redis and three servers using both.
  for (const char* service : {"\n  postgres:", "\n  redis:", "\n  covplan-1:", "\n  covplan-2:", "\n  covplan-3:"}) {
    EXPECT_NE(compose.find(service), std::string::npos) << service;
  }
  EXPECT_NE(compose.find("COVPLAN_STORE: postgresql://"), std::string::npos);
  EXPECT_NE(compose.find("COVPLAN_REDIS: redis:6379"), std::string::npos);
  EXPECT_NE(compose.find("profiles: [replicas]"), std::string::npos);
}

}  // namespace
}  // namespace covplan
