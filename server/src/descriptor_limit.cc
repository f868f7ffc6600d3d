#include "covplan/server/descriptor_limit.h"

#include <sys/resource.h>

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace covplan {

DescriptorFit FitDescriptors(int wanted, int64_t soft, int64_t hard) {
  const int64_t need = static_cast<int64_t>(wanted) + kDescriptorReserve;
  DescriptorFit fit;
  fit.soft_limit = std::max(soft, std::min(need, hard));
  fit.raised = fit.soft_limit > soft;
  const int64_t reserve = std::min(kDescriptorReserve, fit.soft_limit / 2);
  fit.max_connections = static_cast<int>(std::max<int64_t>(1, std::min<int64_t>(wanted, fit.soft_limit - reserve)));
  if (fit.max_connections < wanted) {
    fit.message =
        absl::StrCat("--max-http-connections ", wanted, " needs ", need, " descriptors with the reserve; the limit is ",
                     fit.soft_limit, " (ulimit -n, hard ", hard, "): REST takes ", fit.max_connections,
                     " connections and answers 503 past them (raise the limit to take more)");
  } else if (fit.raised) {
    fit.message = absl::StrCat("descriptor limit raised from ", soft, " to ", fit.soft_limit,
                               " for --max-http-connections ", wanted);
  }
  return fit;
}

DescriptorFit FitDescriptorLimit(int wanted) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return FitDescriptors(wanted, 1024, 1024);
  const auto soft = static_cast<int64_t>(limit.rlim_cur);
  auto hard = static_cast<int64_t>(limit.rlim_max);
  const int64_t need = static_cast<int64_t>(wanted) + kDescriptorReserve;
  if (need > hard && limit.rlim_max != RLIM_INFINITY) {
    // A privileged process may raise the hard limit too (up to fs.nr_open); others keep theirs.
    rlimit raised = {static_cast<rlim_t>(need), static_cast<rlim_t>(need)};
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) hard = need;
  }
  if (limit.rlim_max == RLIM_INFINITY) hard = std::max(need, soft);
  DescriptorFit fit = FitDescriptors(wanted, soft, hard);
  if (fit.soft_limit != soft || hard != static_cast<int64_t>(limit.rlim_max)) {
    rlimit next = {static_cast<rlim_t>(fit.soft_limit), static_cast<rlim_t>(hard)};
    if (setrlimit(RLIMIT_NOFILE, &next) != 0) fit = FitDescriptors(wanted, soft, soft);
  }
  return fit;
}

}  // namespace covplan
