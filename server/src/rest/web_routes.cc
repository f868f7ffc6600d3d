#include "rest/routes.h"

#include <string>

#include "covplan/server/web_assets.h"
#include "rest/json_route.h"

namespace covplan::rest {

void AddWebRoutes(std::vector<HttpRoute>* routes) {
  // The web view (web/, built in). Its files hold no data, so they need no key: the page sends the
  // key its operator gives it with each API call, like any other client.
  for (const WebAsset& asset : WebAssets()) {
    HttpResponse file;
    file.content_type = std::string(asset.content_type);
    file.body = std::string(asset.body);
    // Nothing but this server: the page works with no other network, and injected markup could
    // not load or send anything elsewhere.
    file.headers = {{"Content-Security-Policy",
                     "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; frame-ancestors 'none'"},
                    {"X-Content-Type-Options", "nosniff"},
                    {"Cache-Control", "no-cache"}};
    const auto serve = [file](HttpRequest&) { return file; };
    routes->push_back(InlineRoute("GET", ("/ui/" + std::string(asset.name)).c_str(), serve));
    if (asset.name == "index.html") routes->push_back(InlineRoute("GET", "/ui/", serve));
  }
  for (const char* bare : {"/", "/ui"}) {
    routes->push_back(InlineRoute("GET", bare, [](HttpRequest&) {
      HttpResponse moved;
      moved.status = 302;
      moved.content_type = "text/plain";
      moved.headers.emplace_back("Location", "/ui/");
      return moved;
    }));
  }
}

}  // namespace covplan::rest
