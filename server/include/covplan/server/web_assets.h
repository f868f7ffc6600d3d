// The web view's files (web/), built into the binary by cmake/EmbedFiles.cmake: covplan-server
// serves them under /ui/ with no network and nothing installed beside it. The page uses only the
// public REST API, so what it shows is what any client gets.
//
//   for (const WebAsset& a : WebAssets()) Serve("/ui/" + std::string(a.name), a.content_type, a.body);
#ifndef COVPLAN_SERVER_WEB_ASSETS_H_
#define COVPLAN_SERVER_WEB_ASSETS_H_

#include <string_view>
#include <vector>

namespace covplan {

struct WebAsset {
  std::string_view name;          // "index.html", "live.js": the path under /ui/
  std::string_view content_type;  // "text/javascript; charset=utf-8"
  std::string_view body;          // the file's bytes, static
};

// Every file of the web view, in web/'s order; index.html among them.
const std::vector<WebAsset>& WebAssets();

}  // namespace covplan

#endif  // COVPLAN_SERVER_WEB_ASSETS_H_
