// What the server does, whatever transport asked: regions, maps, densities and plans on the
// embedded store and the map cache, in the API's messages. gRPC and REST handlers are thin
// layers over this class; errors are absl::Status with messages naming the request's field.
// Calls block (a map build takes seconds): run them off gRPC's reaction threads.
//
//   Backend backend(store, cache, metrics, config);
//   absl::StatusOr<v1::Region> region = backend.CreateRegion(ctx, request);
#ifndef COVPLAN_SERVER_BACKEND_H_
#define COVPLAN_SERVER_BACKEND_H_

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/api/region_record.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/planner.h"
#include "covplan/crs/site_frame.h"
#include "covplan/density/density.h"
#include "covplan/server/config.h"
#include "covplan/server/map_cache.h"
#include "covplan/server/metrics.h"
#include "covplan/server/request_context.h"
#include "covplan/server/store.h"
#include "covplan/server/tenant_quotas.h"
#include "covplan/server/thread_pool.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class Backend {
 public:
  using Progress = std::function<void(std::string_view stage, double fraction)>;

  // All must outlive the backend; `background` runs eager map builds (CreateRegion with
  // build_map) and may be null (then build_map builds before CreateRegion returns).
  Backend(Store& store, MapCache& cache, Metrics& metrics, const ServerConfig& config, ThreadPool* background);

  absl::StatusOr<v1::Region> CreateRegion(const RequestContext& ctx, const v1::CreateRegionRequest& request);
  absl::StatusOr<v1::Region> GetRegion(const RequestContext& ctx, const std::string& id);
  absl::StatusOr<v1::ListRegionsResponse> ListRegions(const RequestContext& ctx, const v1::ListRequest& request);
  absl::Status DeleteRegion(const RequestContext& ctx, const std::string& id);

  // The map summary; builds (reporting to `progress`) or loads the map when it is not cached.
  // The map's mesh, its annulus image and |mu| per triangle (for pictures).
  absl::StatusOr<v1::MapMesh> GetMapMesh(const RequestContext& ctx, const v1::GetMapRequest& request);
  absl::StatusOr<v1::MapSummary> GetMap(const RequestContext& ctx, const v1::GetMapRequest& request,
                                        const Progress& progress = {});
  absl::StatusOr<v1::MapPointsResponse> MapPoints(const RequestContext& ctx, const v1::MapPointsRequest& request);

  absl::StatusOr<v1::Density> CreateDensity(const RequestContext& ctx, const v1::CreateDensityRequest& request);
  // The same from a density file's text, as `covplan plan --density` reads it.
  absl::StatusOr<v1::Density> CreateDensityFromFile(const RequestContext& ctx, const std::string& text);
  absl::StatusOr<v1::Density> GetDensity(const RequestContext& ctx, const std::string& id);
  absl::StatusOr<v1::ListDensitiesResponse> ListDensities(const RequestContext& ctx, const v1::ListRequest& request);
  absl::Status DeleteDensity(const RequestContext& ctx, const std::string& id);

  absl::StatusOr<v1::Plan> CreatePlan(const RequestContext& ctx, const v1::CreatePlanRequest& request,
                                      const Progress& progress = {});

  // For sessions: a region's geometry and map.
  struct RegionMap {
    Region region;    // local metres (the free space when a robot radius was given)
    FrameSpec frame;  // the region's input CRS and local frame
    std::shared_ptr<const AnnulusMap> map;
    std::string key;   // MapKey
    int vertices = 0;  // the mesh size asked for (the default resolved)
    bool cache_hit = false;
  };
  // robot_radius > 0: the map of the region's free space for a round robot of that radius
  // (FreeSpace); RegionMap.region is then the free space.
  absl::StatusOr<RegionMap> LoadMap(const RequestContext& ctx, const std::string& region_id, int target_vertices,
                                    const Progress& progress = {}, double robot_radius = 0);
  // The input CRS and local frame of a region, without its map (a relayed stream's input
  // coordinates).
  absl::StatusOr<std::shared_ptr<const SiteFrame>> RegionFrame(const RequestContext& ctx, const std::string& region_id);
  // The density named by id, or given inline (when not null and set), or uniform when neither.
  absl::StatusOr<DensityModel> ResolveDensity(const RequestContext& ctx, const std::string& density_id,
                                              const v1::DensitySpec* inline_spec);
  // A CoverageModel for (map, density), cached for the sessions and plans that share it.
  absl::StatusOr<std::shared_ptr<const CoverageModel>> Model(const RegionMap& map, const DensityModel& density);

  const ServerConfig& config() const { return config_; }
  // The tenants' quotas (plans counted here, sessions and streams by the session manager).
  TenantQuotas& quotas() { return quotas_; }

 private:
  struct Listener {
    const RequestContext* ctx;
    const Progress* progress;
  };
  absl::StatusOr<MapCache::MapPtr> LoadOrBuild(const std::string& key, const std::string& region_id,
                                               const Region& region, int vertices);
  bool ReportProgress(const std::string& key, std::string_view stage, double fraction);
  // Whether some caller still waits for map `key` (a build with none left stops).
  bool AnyoneWaiting(const std::string& key) const;
  absl::StatusOr<int> Vertices(int requested) const;
  // The record stored under a content id, storing `body` there first when there is none.
  absl::StatusOr<StoredRecord> GetOrInsert(RecordKind kind, const std::string& id, const std::string& body,
                                           bool* created);

  Store& store_;
  MapCache& cache_;
  Metrics& metrics_;
  const ServerConfig& config_;
  TenantQuotas quotas_;
  ThreadPool* background_;
  mutable Mutex listeners_mu_;
  std::map<std::string, std::vector<Listener>> listeners_
      ABSL_GUARDED_BY(listeners_mu_);  // map key -> callers waiting on its build
  Mutex models_mu_;
  std::map<std::string, std::weak_ptr<const CoverageModel>> models_
      ABSL_GUARDED_BY(models_mu_);  // (map key, density id) -> model
  std::map<std::string, std::shared_ptr<Mutex>> model_builds_
      ABSL_GUARDED_BY(models_mu_);  // the same key -> held while one builds it
};

// The cache and store key of a region's map at a mesh size (region_id in its tenant's namespace).
std::string MapKey(const std::string& region_id, int target_vertices, double robot_radius = 0);

}  // namespace covplan

#endif  // COVPLAN_SERVER_BACKEND_H_
