#include "covplan/server/backend.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/conformal/beltrami.h"
#include "covplan/geometry/free_space.h"
#include "covplan/geometry/geojson.h"
#include "spdlog/spdlog.h"

namespace covplan {
namespace {

constexpr int kMaxMapPoints = 100000;
// GetMapMesh sends every vertex and triangle (about 150 bytes of JSON a vertex): a picture's worth.
constexpr int kMaxMeshVertices = 250000;

absl::Status CheckId(const std::string& id, const char* field) {
  if (id.empty()) return absl::InvalidArgumentError(absl::StrCat(field, ": missing"));
  if (id.size() > 128) return absl::InvalidArgumentError(absl::StrCat(field, ": longer than 128 bytes"));
  return absl::OkStatus();
}

absl::StatusOr<int> PageSize(const v1::ListRequest& request) {
  if (request.page_size() == 0) return 100;
  if (request.page_size() < 0 || request.page_size() > 1000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be 1 to 1000, got ", request.page_size()));
  }
  return request.page_size();
}

// After a large request or a map build: glibc keeps freed memory in its arenas (six 7.6 MiB
// raster uploads left 6.6 GiB resident); give it back to the system.
constexpr size_t kLargeRequestBytes = 1 << 20;
struct TrimAfter {
  bool large;
  ~TrimAfter() {
    if (large) malloc_trim(0);
  }
};

// A raster density's cells within the server's limit (--max-raster-cells): a model's cost grows
// with them (a 700 x 700 raster's plans held 3 GB each).
absl::Status CheckRasterCells(const DensityModel& model, int64_t max_cells) {
  const auto* raster = std::get_if<RasterDensity>(&model);
  if (raster == nullptr) return absl::OkStatus();
  const int64_t cells = static_cast<int64_t>(raster->width) * raster->height;
  if (cells <= max_cells) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("density: a raster of ", raster->width, " x ", raster->height, " = ",
                                                 cells, " cells, more than the server's ", max_cells,
                                                 " (--max-raster-cells); resample it coarser"));
}

// A record of the caller's tenant; NotFound naming the id as the caller gave it.
absl::StatusOr<StoredRecord> GetScoped(const Store& store, RecordKind kind, const RequestContext& ctx,
                                       const std::string& id, const char* what) {
  absl::StatusOr<StoredRecord> record = store.Get(kind, ctx.Scoped(id));
  if (absl::IsNotFound(record.status())) return absl::NotFoundError(absl::StrCat(what, " ", id, " not found"));
  return record;
}

}  // namespace

std::string MapKey(const std::string& region_id, int target_vertices, double robot_radius) {
  if (robot_radius > 0) return absl::StrCat(region_id, "/v", target_vertices, "/r", robot_radius);
  return absl::StrCat(region_id, "/v", target_vertices);
}

Backend::Backend(Store& store, MapCache& cache, Metrics& metrics, const ServerConfig& config, ThreadPool* background)
    : store_(store),
      cache_(cache),
      metrics_(metrics),
      config_(config),
      quotas_({config.tenant_max_sessions, config.tenant_max_streams, config.tenant_max_plans}),
      background_(background) {}

absl::StatusOr<StoredRecord> Backend::GetOrInsert(RecordKind kind, const std::string& id, const std::string& body,
                                                  bool* created) {
  absl::StatusOr<StoredRecord> existing = store_.Get(kind, id);
  *created = false;
  if (existing.ok() || !absl::IsNotFound(existing.status())) return existing;
  if (absl::Status s = store_.Put(kind, id, body); !s.ok()) return s;
  *created = true;
  return store_.Get(kind, id);
}

absl::StatusOr<int> Backend::Vertices(int requested) const {
  if (requested == 0) return config_.default_vertices;
  if (requested < 100 || requested > 1000000) {
    return absl::InvalidArgumentError(absl::StrCat("target_vertices: must be 100 to 1000000, got ", requested));
  }
  return requested;
}

absl::StatusOr<v1::Region> Backend::CreateRegion(const RequestContext& ctx, const v1::CreateRegionRequest& request) {
  TrimAfter trim{request.geojson().size() > kLargeRequestBytes};
  absl::StatusOr<RegionRecord> record = RegionFromRequest(request);
  if (!record.ok()) return record.status();
  const Region& region = record->region;
  const std::string id = RegionRecordId(*record);
  bool created = false;
  absl::StatusOr<StoredRecord> existing =
      GetOrInsert(RecordKind::kRegion, ctx.Scoped(id), RegionRecordBody(*record), &created);
  if (!existing.ok()) return existing.status();
  if (created) {
    spdlog::info("[{}] region {} stored ({} outer vertices, {} obstacles, {})", ctx.request_id, id, region.outer.rows(),
                 ObstacleCount(region), record->frame.crs);
  }
  if (request.build_map()) {
    // The build gets its own context: the uploader leaving does not cancel it.
    auto build = [this, id, tenant = ctx.tenant] {
      RequestContext eager{NewRequestId()};
      eager.tenant = tenant;
      absl::Status s = LoadMap(eager, id, 0).status();
      if (!s.ok())
        spdlog::warn("[{}] eager map build of {} failed: {}", eager.request_id, id, std::string(s.message()));
    };
    if (!background_ || !background_->TrySubmit(build)) build();
  }
  v1::Region out = RegionRecordToProto(id, *record, existing->created_unix_ms);
  out.set_created(created);
  return out;
}

absl::StatusOr<v1::Region> Backend::GetRegion(const RequestContext& ctx, const std::string& id) {
  if (absl::Status s = CheckId(id, "id"); !s.ok()) return s;
  absl::StatusOr<StoredRecord> record = GetScoped(store_, RecordKind::kRegion, ctx, id, "region");
  if (!record.ok()) return record.status();
  absl::StatusOr<RegionRecord> region = ParseRegionRecord(record->body);
  if (!region.ok()) return absl::DataLossError(absl::StrCat("region ", id, ": ", region.status().message()));
  return RegionRecordToProto(id, *region, record->created_unix_ms);
}

absl::StatusOr<v1::ListRegionsResponse> Backend::ListRegions(const RequestContext& ctx,
                                                             const v1::ListRequest& request) {
  absl::StatusOr<int> size = PageSize(request);
  if (!size.ok()) return size.status();
  if (absl::Status s = CheckPageToken(request.page_token(), "rgn_"); !s.ok()) return s;
  absl::StatusOr<StoredPage> page =
      store_.List(RecordKind::kRegion, ctx.Scoped(request.page_token()), *size, ctx.Namespace());
  if (!page.ok()) return page.status();
  v1::ListRegionsResponse out;
  for (const StoredRecord& r : page->records) {
    absl::StatusOr<RegionRecord> region = ParseRegionRecord(r.body);
    if (region.ok()) *out.add_regions() = RegionRecordToProto(ctx.Unscoped(r.id), *region, r.created_unix_ms);
  }
  if (!page->next_after.empty()) out.set_next_page_token(ctx.Unscoped(page->next_after));
  return out;
}

absl::Status Backend::DeleteRegion(const RequestContext& ctx, const std::string& id) {
  if (absl::Status s = CheckId(id, "id"); !s.ok()) return s;
  if (absl::Status s = store_.Delete(RecordKind::kRegion, ctx.Scoped(id)); !s.ok()) {
    return absl::IsNotFound(s) ? absl::NotFoundError(absl::StrCat("region ", id, " not found")) : s;
  }
  cache_.ErasePrefix(ctx.Scoped(id) + "/");
  spdlog::info("[{}] region {} deleted with its maps", ctx.request_id, id);
  return absl::OkStatus();
}

bool Backend::AnyoneWaiting(const std::string& key) const {
  MutexLock lock(&listeners_mu_);
  auto it = listeners_.find(key);
  if (it == listeners_.end()) return true;  // nobody registered: a startup load, not a request
  for (const Listener& l : it->second) {
    if (!l.ctx->ShouldStop()) return true;
  }
  return false;
}

bool Backend::ReportProgress(const std::string& key, std::string_view stage, double fraction) {
  {
    MutexLock lock(&listeners_mu_);
    auto it = listeners_.find(key);
    if (it != listeners_.end()) {
      for (const Listener& l : it->second) {
        if (l.progress && *l.progress) (*l.progress)(stage, fraction);
      }
    }
  }
  return AnyoneWaiting(key);  // the build stops when every caller waiting on it has gone
}

absl::StatusOr<MapCache::MapPtr> Backend::LoadOrBuild(const std::string& key, const std::string& region_id,
                                                      const Region& region, int vertices) {
  bool unreadable = false;
  auto load_stored = [&]() -> absl::StatusOr<MapCache::MapPtr> {
    absl::StatusOr<std::optional<std::string>> stored = store_.GetMap(key);
    if (!stored.ok()) return stored.status();
    if (!*stored || unreadable) return MapCache::MapPtr();
    absl::StatusOr<AnnulusMap> map = AnnulusMap::Deserialize(**stored);
    if (!map.ok()) {
      spdlog::warn("stored map {} is unreadable ({}); rebuilding", key, std::string(map.status().message()));
      unreadable = true;
      return MapCache::MapPtr();
    }
    ++metrics_.map_loads;
    return std::make_shared<const AnnulusMap>(std::move(*map));
  };
  absl::StatusOr<MapCache::MapPtr> loaded = load_stored();
  if (!loaded.ok() || *loaded) return loaded;
  // Servers sharing the store build each map once: the others wait here, then load its result.
  absl::StatusOr<std::unique_ptr<StoreLock>> build_lock = store_.LockMapBuild(key, [&] { return !AnyoneWaiting(key); });
  if (!build_lock.ok()) {
    if (build_lock.status().code() == absl::StatusCode::kCancelled) return build_lock.status();
    // Without the lock another server may build the same map too: wasted work, not a wrong map.
    spdlog::warn("map {}: no build lock ({}); building anyway", key, std::string(build_lock.status().message()));
  } else {
    loaded = load_stored();
    if (!loaded.ok() || *loaded) return loaded;
  }
  TrimAfter trim{true};  // a build's temporaries (the mesher, the factorisations) are large
  MapOptions options;
  options.mesh.target_vertices = vertices;
  options.progress = [&](std::string_view stage, double fraction) { return ReportProgress(key, stage, fraction); };
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
  if (!map.ok()) {
    const absl::StatusCode code = map.status().code();
    if (code == absl::StatusCode::kCancelled) return absl::CancelledError("map build cancelled: every caller left");
    // The region's fault (a gap too narrow, a mesh past its bound) is the caller's to fix; a
    // solver's failure or a lack of memory is the server's, with its own code.
    const bool regions_fault = code == absl::StatusCode::kInvalidArgument ||
                               code == absl::StatusCode::kFailedPrecondition || code == absl::StatusCode::kOutOfRange;
    return absl::Status(regions_fault ? absl::StatusCode::kInvalidArgument : code,
                        absl::StrCat("region ", region_id, " cannot be mapped: ", map.status().message()));
  }
  ++metrics_.map_builds;
  spdlog::info("map {} built: {} vertices, L* = {:.6f}, {:.3f} s", key, map->stats().vertices, map->modulus(),
               map->stats().seconds);
  if (absl::Status s = store_.PutMap(key, region_id, map->Serialize()); !s.ok()) return s;
  return std::make_shared<const AnnulusMap>(std::move(*map));
}

absl::StatusOr<std::shared_ptr<const SiteFrame>> Backend::RegionFrame(const RequestContext& ctx,
                                                                      const std::string& region_id) {
  absl::StatusOr<StoredRecord> record = GetScoped(store_, RecordKind::kRegion, ctx, region_id, "region");
  if (!record.ok()) return record.status();
  absl::StatusOr<RegionRecord> stored = ParseRegionRecord(record->body);
  if (!stored.ok()) return absl::DataLossError(absl::StrCat("region ", region_id, ": ", stored.status().message()));
  return MakeSiteFrame(stored->frame);
}

absl::StatusOr<Backend::RegionMap> Backend::LoadMap(const RequestContext& ctx, const std::string& region_id,
                                                    int target_vertices, const Progress& progress,
                                                    double robot_radius) {
  if (absl::Status s = CheckId(region_id, "region_id"); !s.ok()) return s;
  absl::StatusOr<int> vertices = Vertices(target_vertices);
  if (!vertices.ok()) return vertices.status();
  absl::StatusOr<StoredRecord> record = GetScoped(store_, RecordKind::kRegion, ctx, region_id, "region");
  if (!record.ok()) return record.status();
  absl::StatusOr<RegionRecord> stored = ParseRegionRecord(record->body);
  if (!stored.ok()) return absl::DataLossError(absl::StrCat("region ", region_id, ": ", stored.status().message()));
  absl::StatusOr<Region> region = stored->region;
  if (robot_radius != 0) {
    absl::StatusOr<Region> free = FreeSpace(*region, robot_radius);
    if (!free.ok())
      return absl::InvalidArgumentError(absl::StrCat(free.status().message(), " (region ", region_id, ")"));
    region = std::move(free);
  }
  const std::string key = MapKey(ctx.Scoped(region_id), *vertices, robot_radius);
  {
    MutexLock lock(&listeners_mu_);
    listeners_[key].push_back({&ctx, &progress});
  }
  RegionMap out;
  absl::StatusOr<MapCache::MapPtr> map = cache_.GetOrLoad(
      key, [&] { return LoadOrBuild(key, ctx.Scoped(region_id), *region, *vertices); }, &out.cache_hit);
  {
    MutexLock lock(&listeners_mu_);
    std::vector<Listener>& list = listeners_[key];
    list.erase(std::find_if(list.begin(), list.end(), [&](const Listener& l) { return l.ctx == &ctx; }));
    if (list.empty()) listeners_.erase(key);
  }
  if (!map.ok()) return map.status();
  out.region = std::move(*region);
  out.frame = stored->frame;
  out.map = std::move(*map);
  out.key = key;
  out.vertices = *vertices;
  return out;
}

absl::StatusOr<v1::MapSummary> Backend::GetMap(const RequestContext& ctx, const v1::GetMapRequest& request,
                                               const Progress& progress) {
  if (!(request.robot_radius() >= 0 && request.robot_radius() <= 50)) {
    return absl::InvalidArgumentError(absl::StrCat("robot_radius: must be 0 to 50 m, got ", request.robot_radius()));
  }
  absl::StatusOr<RegionMap> map =
      LoadMap(ctx, request.region_id(), request.target_vertices(), progress, request.robot_radius());
  if (!map.ok()) return map.status();
  v1::MapSummary summary = MapSummaryToProto(request.region_id(), map->vertices, *map->map);
  summary.set_cache_hit(map->cache_hit);
  return summary;
}

absl::StatusOr<v1::MapMesh> Backend::GetMapMesh(const RequestContext& ctx, const v1::GetMapRequest& request) {
  absl::StatusOr<int> vertices = Vertices(request.target_vertices());
  if (!vertices.ok()) return vertices.status();
  if (*vertices > kMaxMeshVertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("target_vertices: the mesh is sent for maps of at most ", kMaxMeshVertices, " vertices, got ",
                     *vertices, request.target_vertices() == 0 ? " (the server's --default-vertices)" : ""));
  }
  if (!(request.robot_radius() >= 0 && request.robot_radius() <= 50)) {
    return absl::InvalidArgumentError(absl::StrCat("robot_radius: must be 0 to 50 m, got ", request.robot_radius()));
  }
  absl::StatusOr<RegionMap> map =
      LoadMap(ctx, request.region_id(), request.target_vertices(), {}, request.robot_radius());
  if (!map.ok()) return map.status();
  const TriMesh world = map->map->WorldMesh();
  const Eigen::MatrixX2d& annulus = map->map->AnnulusVertices();
  const Eigen::VectorXcd mu = BeltramiCoefficients(world.V, annulus, world.F);
  v1::MapMesh mesh;
  mesh.set_region_id(request.region_id());
  mesh.mutable_world()->Reserve(static_cast<int>(2 * world.V.rows()));
  mesh.mutable_annulus()->Reserve(static_cast<int>(2 * world.V.rows()));
  for (Eigen::Index v = 0; v < world.V.rows(); ++v) {
    mesh.add_world(world.V(v, 0));
    mesh.add_world(world.V(v, 1));
    mesh.add_annulus(annulus(v, 0));
    mesh.add_annulus(annulus(v, 1));
  }
  mesh.mutable_triangles()->Reserve(static_cast<int>(3 * world.F.rows()));
  for (Eigen::Index f = 0; f < world.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) mesh.add_triangles(world.F(f, k));
    // A collapsed triangle's |mu| is infinite, which JSON cannot carry: report it as flipped.
    const double m = std::abs(mu(f));
    mesh.add_mu(std::isfinite(m) ? m : 1.0);
  }
  mesh.set_main_faces(map->map->main_faces());
  mesh.set_inner_radius(map->map->inner_radius());
  mesh.set_modulus(map->map->modulus());
  return mesh;
}

absl::StatusOr<v1::MapPointsResponse> Backend::MapPoints(const RequestContext& ctx,
                                                         const v1::MapPointsRequest& request) {
  using D = v1::MapPointsRequest;
  if (request.direction() == D::DIRECTION_UNSPECIFIED) {
    return absl::InvalidArgumentError("direction: missing (TO_ANNULUS, TO_WORLD, TO_INPUT or FROM_INPUT)");
  }
  if (!D::Direction_IsValid(request.direction())) {
    return absl::InvalidArgumentError(absl::StrCat("direction: unknown value ", request.direction()));
  }
  if (request.points_size() > kMaxMapPoints) {
    return absl::InvalidArgumentError(absl::StrCat("points: at most ", kMaxMapPoints, ", got ", request.points_size()));
  }
  absl::StatusOr<RegionMap> map = LoadMap(ctx, request.region_id(), request.target_vertices());
  if (!map.ok()) return map.status();
  const Eigen::MatrixX2d points = FromPoints(request.points());
  absl::StatusOr<Eigen::MatrixX2d> mapped;
  if (request.direction() == D::TO_INPUT || request.direction() == D::FROM_INPUT) {
    absl::StatusOr<std::shared_ptr<const SiteFrame>> frame = MakeSiteFrame(map->frame);
    if (!frame.ok()) return frame.status();
    mapped = request.direction() == D::TO_INPUT ? (*frame)->ToInput(points) : (*frame)->ToLocal(points);
  } else {
    mapped = request.direction() == D::TO_ANNULUS ? map->map->ToAnnulus(points) : map->map->ToWorld(points);
  }
  if (!mapped.ok()) return absl::InvalidArgumentError(mapped.status().message());
  v1::MapPointsResponse out;
  for (Eigen::Index i = 0; i < mapped->rows(); ++i) *out.add_points() = ToPoint(mapped->row(i).transpose());
  out.set_inner_radius(map->map->inner_radius());
  return out;
}

absl::StatusOr<v1::Density> Backend::CreateDensity(const RequestContext& ctx, const v1::CreateDensityRequest& request) {
  TrimAfter trim{request.ByteSizeLong() > kLargeRequestBytes};
  absl::StatusOr<DensityModel> model = DensityFromProto(request.density());
  if (!model.ok()) return model.status();
  if (absl::Status s = CheckRasterCells(*model, config_.max_raster_cells); !s.ok()) return s;
  const std::string id = DensityId(*model);
  bool created = false;
  absl::StatusOr<StoredRecord> existing =
      GetOrInsert(RecordKind::kDensity, ctx.Scoped(id), DensityToJson(*model), &created);
  if (!existing.ok()) return existing.status();
  v1::Density out;
  out.set_id(id);
  *out.mutable_density() = DensityToProto(*model);
  SetTimestamp(existing->created_unix_ms, out.mutable_create_time());
  out.set_created(created);
  return out;
}

absl::StatusOr<v1::Density> Backend::CreateDensityFromFile(const RequestContext& ctx, const std::string& text) {
  TrimAfter trim{text.size() > kLargeRequestBytes};
  absl::StatusOr<DensityModel> model = ReadDensityJson(text);
  if (!model.ok()) return model.status();
  v1::CreateDensityRequest request;
  *request.mutable_density() = DensityToProto(*model);
  return CreateDensity(ctx, request);
}

absl::StatusOr<v1::Density> Backend::GetDensity(const RequestContext& ctx, const std::string& id) {
  if (absl::Status s = CheckId(id, "id"); !s.ok()) return s;
  absl::StatusOr<StoredRecord> record = GetScoped(store_, RecordKind::kDensity, ctx, id, "density");
  if (!record.ok()) return record.status();
  absl::StatusOr<DensityModel> model = ParseDensityJson(record->body);
  if (!model.ok()) return absl::DataLossError(absl::StrCat("density ", id, " is stored unreadable"));
  v1::Density out;
  out.set_id(id);
  *out.mutable_density() = DensityToProto(*model);
  SetTimestamp(record->created_unix_ms, out.mutable_create_time());
  return out;
}

absl::StatusOr<v1::ListDensitiesResponse> Backend::ListDensities(const RequestContext& ctx,
                                                                 const v1::ListRequest& request) {
  absl::StatusOr<int> size = PageSize(request);
  if (!size.ok()) return size.status();
  if (absl::Status s = CheckPageToken(request.page_token(), "dns_"); !s.ok()) return s;
  absl::StatusOr<StoredPage> page =
      store_.List(RecordKind::kDensity, ctx.Scoped(request.page_token()), *size, ctx.Namespace());
  if (!page.ok()) return page.status();
  v1::ListDensitiesResponse out;
  for (const StoredRecord& r : page->records) {
    absl::StatusOr<DensityModel> model = ParseDensityJson(r.body);
    if (!model.ok()) continue;
    v1::Density* d = out.add_densities();
    d->set_id(ctx.Unscoped(r.id));
    *d->mutable_density() = DensityToProto(*model);
    SetTimestamp(r.created_unix_ms, d->mutable_create_time());
  }
  if (!page->next_after.empty()) out.set_next_page_token(ctx.Unscoped(page->next_after));
  return out;
}

absl::Status Backend::DeleteDensity(const RequestContext& ctx, const std::string& id) {
  if (absl::Status s = CheckId(id, "id"); !s.ok()) return s;
  absl::Status s = store_.Delete(RecordKind::kDensity, ctx.Scoped(id));
  return absl::IsNotFound(s) ? absl::NotFoundError(absl::StrCat("density ", id, " not found")) : s;
}

absl::StatusOr<DensityModel> Backend::ResolveDensity(const RequestContext& ctx, const std::string& density_id,
                                                     const v1::DensitySpec* inline_spec) {
  const bool has_inline = inline_spec && inline_spec->model_case() != v1::DensitySpec::MODEL_NOT_SET;
  if (!density_id.empty() && has_inline) {
    return absl::InvalidArgumentError("density_id: give density_id or density, not both");
  }
  if (!density_id.empty()) {
    absl::StatusOr<StoredRecord> record = GetScoped(store_, RecordKind::kDensity, ctx, density_id, "density");
    if (!record.ok()) return record.status();
    return ParseDensityJson(record->body);
  }
  if (has_inline) {
    absl::StatusOr<DensityModel> model = DensityFromProto(*inline_spec);
    if (!model.ok()) return model.status();
    if (absl::Status s = CheckRasterCells(*model, config_.max_raster_cells); !s.ok()) return s;
    return model;
  }
  return DensityModel(UniformDensity{});
}

absl::StatusOr<std::shared_ptr<const CoverageModel>> Backend::Model(const RegionMap& map, const DensityModel& model) {
  const std::string key = map.key + "|" + DensityId(model);
  // One build per key at a time: concurrent plans of one (map, density) wait for the first
  // build and share it (four plans of a large raster each built their own, 12 GB together).
  std::shared_ptr<Mutex> gate;
  {
    MutexLock lock(&models_mu_);
    if (auto it = models_.find(key); it != models_.end()) {
      if (std::shared_ptr<const CoverageModel> held = it->second.lock()) return held;
    }
    std::shared_ptr<Mutex>& slot = model_builds_[key];
    if (!slot) slot = std::make_shared<Mutex>();
    gate = slot;
  }
  // Every way out gives the gate up and drops the key's entry once nobody else holds it, so the
  // map keeps only builds in progress (failed builds and their waiters included).
  struct GateRelease {
    Backend& backend;
    const std::string& key;
    std::shared_ptr<Mutex>& gate;
    ~GateRelease() {
      MutexLock lock(&backend.models_mu_);
      gate.reset();
      auto it = backend.model_builds_.find(key);
      if (it != backend.model_builds_.end() && it->second.use_count() == 1) backend.model_builds_.erase(it);
    }
  } release{*this, key, gate};
  MutexLock building(gate.get());
  {
    MutexLock lock(&models_mu_);
    if (auto it = models_.find(key); it != models_.end()) {
      if (std::shared_ptr<const CoverageModel> held = it->second.lock()) return held;
    }
  }
  TrimAfter trim{true};  // the elements' refinement leaves large temporaries
  absl::StatusOr<Density> density = Density::Create(model);
  if (!density.ok()) return density.status();
  CoverageModelOptions options;
  // The budget bounds the refinement past one element a mesh triangle (a finer mesh has that many).
  options.elements.max_elements = std::max(config_.max_mass_elements, static_cast<int>(map.map->WorldMesh().F.rows()));
  absl::StatusOr<CoverageModel> built = CoverageModel::Create(map.map, map.region, *density, options);
  if (!built.ok()) return built.status();
  auto shared = std::make_shared<const CoverageModel>(std::move(*built));
  MutexLock lock(&models_mu_);
  for (auto it = models_.begin(); it != models_.end();) it = it->second.expired() ? models_.erase(it) : std::next(it);
  models_[key] = shared;
  return shared;
}

absl::StatusOr<v1::Plan> Backend::CreatePlan(const RequestContext& ctx, const v1::CreatePlanRequest& given,
                                             const Progress& progress) {
  // Inputs in the region's input CRS are made metric first (a copy: the caller's is left as sent).
  std::optional<v1::CreatePlanRequest> metric;
  if (given.input_coordinates()) {
    absl::StatusOr<std::shared_ptr<const SiteFrame>> frame = RegionFrame(ctx, given.region_id());
    if (!frame.ok()) return frame.status();
    metric = given;
    if (absl::Status s = PlanRequestFromInput(**frame, &*metric, config_.max_raster_cells); !s.ok()) return s;
  }
  const v1::CreatePlanRequest& request = metric ? *metric : given;
  absl::StatusOr<PlanOptions> options = PlanOptionsFromProto(request.strategy(), request.parameters());
  if (!options.ok()) return options.status();
  if (absl::Status quota = quotas_.Acquire(QuotaKind::kPlans, ctx.tenant); !quota.ok()) {
    ++metrics_.rejected;
    return quota;
  }
  struct PlanHold {
    TenantQuotas& quotas;
    const std::string& tenant;
    ~PlanHold() { quotas.Release(QuotaKind::kPlans, tenant); }
  } hold{quotas_, ctx.tenant};
  // Declared before the model: a raster's model, gone with the plan, is given back to the system.
  TrimAfter trim{false};
  if (request.start_size() > 0) {
    if (request.agents() != 0 && request.agents() != request.start_size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("agents: ", request.agents(), " agents but ", request.start_size(), " start positions"));
    }
    options->agents = request.start_size();
    options->start = FromPoints(request.start());
  } else if (request.agents() != 0) {
    options->agents = request.agents();
  }
  absl::StatusOr<DensityModel> density = ResolveDensity(ctx, request.density_id(), &request.density());
  if (!density.ok()) return density.status();
  trim.large = std::holds_alternative<RasterDensity>(*density);
  absl::StatusOr<RegionMap> map =
      LoadMap(ctx, request.region_id(), request.target_vertices(), progress, request.robot_radius());
  if (!map.ok()) return map.status();
  // The plan stops when its caller has gone or its deadline passed: a worker is never held by
  // a call nobody waits for.
  options->progress = [&](std::string_view stage, double fraction) {
    if (progress) progress(stage, fraction);
    return !ctx.ShouldStop();
  };
  if (ctx.ShouldStop()) return absl::DeadlineExceededError("plan: the deadline passed before planning began");
  absl::StatusOr<std::shared_ptr<const CoverageModel>> model = Model(*map, *density);
  if (!model.ok()) return model.status();
  options->robot_radius = request.robot_radius();  // the separation keeps bodies apart too
  absl::StatusOr<CoveragePlan> plan = PlanCoverage(**model, *options);
  if (!plan.ok()) {
    if (absl::IsCancelled(plan.status()) && ctx.Expired()) {
      return absl::DeadlineExceededError("plan: the deadline passed; the plan was stopped");
    }
    if (absl::IsCancelled(plan.status())) return absl::CancelledError("plan: the caller left; the plan was stopped");
    return plan.status();
  }
  v1::Plan out = PlanToProto(*plan);
  if (request.input_coordinates()) {
    absl::StatusOr<std::shared_ptr<const SiteFrame>> frame = MakeSiteFrame(map->frame);
    if (!frame.ok()) return frame.status();
    if (absl::Status s = PlanToInput(**frame, &out); !s.ok()) return s;
  }
  return out;
}

}  // namespace covplan
