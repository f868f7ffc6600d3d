// Fits the REST connection cap to the process's descriptor limit, so that the cap, not the
// kernel, refuses connections: past RLIMIT_NOFILE accept fails with EMFILE, which no client is
// answered for, while past the cap a client gets 503. The soft limit is raised to what the cap
// needs (the cap plus a reserve for gRPC's connections, the store, Redis and the pollers), the
// hard one too where the process may (root); where it cannot be, the cap is lowered to fit, and
// the answer says which happened for the log.
//
//   DescriptorFit fit = FitDescriptorLimit(config.max_http_connections);
//   spdlog::warn("{}", fit.message);   // when !fit.message.empty()
//   config.max_http_connections = fit.max_connections;
#ifndef COVPLAN_SERVER_DESCRIPTOR_LIMIT_H_
#define COVPLAN_SERVER_DESCRIPTOR_LIMIT_H_

#include <cstdint>
#include <string>

namespace covplan {

// Descriptors kept beside the REST connections (gRPC's clients, the store's and Redis's
// connections, files, the event loops' and pollers' descriptors), and never more than half of
// the limit.
inline constexpr int64_t kDescriptorReserve = 1024;

struct DescriptorFit {
  int max_connections = 0;  // the cap to use: `wanted`, or lower where the limit cannot hold it
  int64_t soft_limit = 0;   // RLIMIT_NOFILE's soft limit afterwards
  bool raised = false;      // the limit was raised
  std::string message;      // what was changed, for the log; empty when nothing was
};

// Raises RLIMIT_NOFILE to hold `wanted` connections and the reserve where it can, else lowers
// the cap. `wanted` >= 1.
DescriptorFit FitDescriptorLimit(int wanted);

// The same on given limits, changing nothing: the cap for `wanted` under a soft limit `soft`
// that could be raised to at most `hard`.
DescriptorFit FitDescriptors(int wanted, int64_t soft, int64_t hard);

}  // namespace covplan

#endif  // COVPLAN_SERVER_DESCRIPTOR_LIMIT_H_
