// Which API methods are heavy work (a map build, a plan, a mesh or raster upload, a session's
// start or its map): they run on the server's bounded worker pool (--workers), every other call
// (store reads and writes, lookups) on the light pool, so a read never waits behind a plan. One
// table for both transports.
//
//   ThreadPool& pool = IsHeavyMethod("CreatePlan") ? workers : light;
#ifndef COVPLAN_SERVER_HEAVY_METHODS_H_
#define COVPLAN_SERVER_HEAVY_METHODS_H_

#include <string_view>

namespace covplan {

// True for CreateRegion, UploadRegion, GetMap, GetMapMesh, MapPoints, WatchMapBuild, CreateDensity,
// UploadDensity, CreatePlan, StreamPlan, CreateSession, UpdateSession (which may map the region
// again).
bool IsHeavyMethod(std::string_view method);

}  // namespace covplan

#endif  // COVPLAN_SERVER_HEAVY_METHODS_H_
