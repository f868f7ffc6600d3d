#include "covplan/server/heavy_methods.h"

#include <array>

namespace covplan {

bool IsHeavyMethod(std::string_view method) {
  static constexpr std::array<std::string_view, 12> kHeavy = {
      "CreateRegion",  "UploadRegion",  "GetMap",     "GetMapMesh", "MapPoints",     "WatchMapBuild",
      "CreateDensity", "UploadDensity", "CreatePlan", "StreamPlan", "CreateSession", "UpdateSession"};
  for (std::string_view heavy : kHeavy) {
    if (method == heavy) return true;
  }
  return false;
}

}  // namespace covplan
