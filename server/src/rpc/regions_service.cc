#include "rpc/regions_service.h"

#include <string>

#include <google/protobuf/empty.pb.h>

#include "absl/status/statusor.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "rpc/offload.h"
#include "rpc/progress_reactor.h"
#include "rpc/upload_reactor.h"

namespace covplan::rpc {
namespace {

// The generated CallbackService with the upload served raw (see UploadReactor).
using RegionsBase = v1::Regions::WithCallbackMethod_CreateRegion<v1::Regions::WithRawCallbackMethod_UploadRegion<
    v1::Regions::WithCallbackMethod_GetRegion<v1::Regions::WithCallbackMethod_ListRegions<
        v1::Regions::WithCallbackMethod_DeleteRegion<v1::Regions::WithCallbackMethod_GetMap<
            v1::Regions::WithCallbackMethod_WatchMapBuild<v1::Regions::WithCallbackMethod_MapPoints<
                v1::Regions::WithCallbackMethod_GetMapMesh<v1::Regions::Service>>>>>>>>>;

class RegionsService final : public RegionsBase {
 public:
  explicit RegionsService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateRegion(grpc::CallbackServerContext* ctx, const v1::CreateRegionRequest* req,
                                         v1::Region* resp) override {
    return Offload(env_, ctx, "CreateRegion", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreateRegion(rc, *req); });
  }
  grpc::ServerReadReactor<grpc::ByteBuffer>* UploadRegion(grpc::CallbackServerContext* ctx,
                                                          grpc::ByteBuffer* resp) override {
    return new UploadReactor<v1::Region>(env_, ctx, resp, "UploadRegion",
                                         [this](const RequestContext& rc, const std::string& body, bool build_map) {
                                           v1::CreateRegionRequest request;
                                           request.set_geojson(body);
                                           request.set_build_map(build_map);
                                           return env_.backend.CreateRegion(rc, request);
                                         });
  }
  grpc::ServerUnaryReactor* GetRegion(grpc::CallbackServerContext* ctx, const v1::GetRegionRequest* req,
                                      v1::Region* resp) override {
    return Offload(env_, ctx, "GetRegion", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetRegion(rc, req->id()); });
  }
  grpc::ServerUnaryReactor* ListRegions(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                        v1::ListRegionsResponse* resp) override {
    return Offload(env_, ctx, "ListRegions", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.ListRegions(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteRegion(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                         google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteRegion", resp, [this, req](const RequestContext& rc) {
      return env_.sessions.DeleteRegion(rc, req->id(), req->force());
    });
  }
  grpc::ServerUnaryReactor* GetMap(grpc::CallbackServerContext* ctx, const v1::GetMapRequest* req,
                                   v1::MapSummary* resp) override {
    return Offload(env_, ctx, "GetMap", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetMap(rc, *req); });
  }
  grpc::ServerWriteReactor<v1::MapBuildProgress>* WatchMapBuild(grpc::CallbackServerContext* ctx,
                                                                const v1::GetMapRequest* req) override {
    return new ProgressReactor<v1::MapBuildProgress>(
        env_, ctx, "BuildMap",
        [this, request = *req](const RequestContext& rc, const auto& report) -> absl::StatusOr<v1::MapBuildProgress> {
          absl::StatusOr<v1::MapSummary> summary = env_.backend.GetMap(rc, request, report);
          if (!summary.ok()) return summary.status();
          v1::MapBuildProgress last;
          last.set_stage("done");
          last.set_fraction(1);
          *last.mutable_summary() = std::move(*summary);
          return last;
        });
  }
  grpc::ServerUnaryReactor* GetMapMesh(grpc::CallbackServerContext* ctx, const v1::GetMapRequest* req,
                                       v1::MapMesh* resp) override {
    return Offload(env_, ctx, "GetMapMesh", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetMapMesh(rc, *req); });
  }
  grpc::ServerUnaryReactor* MapPoints(grpc::CallbackServerContext* ctx, const v1::MapPointsRequest* req,
                                      v1::MapPointsResponse* resp) override {
    return Offload(env_, ctx, "MapPoints", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.MapPoints(rc, *req); });
  }

 private:
  Env& env_;
};

}  // namespace

std::unique_ptr<grpc::Service> NewRegionsService(Env& env) { return std::make_unique<RegionsService>(env); }

}  // namespace covplan::rpc
