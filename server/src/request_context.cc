#include "covplan/server/request_context.h"

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <random>

namespace covplan {

std::string NewRequestId() {
  static const uint64_t process_salt = std::random_device{}();
  static std::atomic<uint64_t> counter{0};
  const uint64_t n = counter.fetch_add(1) + 1;
  char id[32];
  std::snprintf(id, sizeof id, "req-%08llx%08llx", static_cast<unsigned long long>(process_salt & 0xffffffffu),
                static_cast<unsigned long long>(n & 0xffffffffu));
  return id;
}

}  // namespace covplan
