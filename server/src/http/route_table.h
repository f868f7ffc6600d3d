// The HTTP server's routes matched by method and path: a pattern's {} matches one non-empty
// segment and is captured; a path some route has under another method gives the methods it has
// (for 405's Allow header).
//
//   RouteTable table(routes);
//   const HttpRoute* route = table.Match("GET", "/v1/regions/abc", &params, &allow);
#ifndef COVPLAN_SERVER_HTTP_ROUTE_TABLE_H_
#define COVPLAN_SERVER_HTTP_ROUTE_TABLE_H_

#include <string>
#include <vector>

#include "covplan/server/http_server.h"

namespace covplan::http_internal {

class RouteTable {
 public:
  explicit RouteTable(std::vector<HttpRoute> routes);

  // The route for (method, path), with its {} segments in *params; or nullptr with *allow listing
  // the methods the path has (empty: no such path).
  const HttpRoute* Match(const std::string& method, const std::string& path, std::vector<std::string>* params,
                         std::string* allow) const;

 private:
  const std::vector<HttpRoute> routes_;
  std::vector<std::vector<std::string>> patterns_;  // routes_[i]'s segments
};

}  // namespace covplan::http_internal

#endif  // COVPLAN_SERVER_HTTP_ROUTE_TABLE_H_
