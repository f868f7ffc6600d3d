#include "http/route_table.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"

namespace covplan::http_internal {
namespace {

std::vector<std::string> Segments(const std::string& path) {
  std::vector<std::string> out;
  size_t i = 1;
  while (i <= path.size()) {
    const size_t j = std::min(path.find('/', i), path.size());
    out.push_back(path.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

}  // namespace

RouteTable::RouteTable(std::vector<HttpRoute> routes) : routes_(std::move(routes)) {
  for (const HttpRoute& route : routes_) patterns_.push_back(Segments(route.pattern));
}

const HttpRoute* RouteTable::Match(const std::string& method, const std::string& path, std::vector<std::string>* params,
                                   std::string* allow) const {
  const std::vector<std::string> segments = Segments(path);
  allow->clear();
  for (size_t i = 0; i < routes_.size(); ++i) {
    const std::vector<std::string>& p = patterns_[i];
    if (p.size() != segments.size()) continue;
    std::vector<std::string> captured;
    bool match = true;
    for (size_t k = 0; k < p.size() && match; ++k) {
      if (p[k] == "{}") {
        match = !segments[k].empty();
        captured.push_back(segments[k]);
      } else {
        match = p[k] == segments[k];
      }
    }
    if (!match) continue;
    if (routes_[i].method == method) {
      *params = std::move(captured);
      return &routes_[i];
    }
    if (allow->find(routes_[i].method) == std::string::npos) {
      absl::StrAppend(allow, allow->empty() ? "" : ", ", routes_[i].method);
    }
  }
  return nullptr;
}

}  // namespace covplan::http_internal
