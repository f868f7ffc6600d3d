#include "rpc/densities_service.h"

#include <string>

#include <google/protobuf/empty.pb.h>

#include "covplan/v1/covplan.grpc.pb.h"
#include "rpc/offload.h"
#include "rpc/upload_reactor.h"

namespace covplan::rpc {
namespace {

// The generated CallbackService with the upload served raw (see UploadReactor).
using DensitiesBase =
    v1::Densities::WithCallbackMethod_CreateDensity<v1::Densities::WithRawCallbackMethod_UploadDensity<
        v1::Densities::WithCallbackMethod_GetDensity<v1::Densities::WithCallbackMethod_ListDensities<
            v1::Densities::WithCallbackMethod_DeleteDensity<v1::Densities::Service>>>>>;

class DensitiesService final : public DensitiesBase {
 public:
  explicit DensitiesService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateDensity(grpc::CallbackServerContext* ctx, const v1::CreateDensityRequest* req,
                                          v1::Density* resp) override {
    return Offload(env_, ctx, "CreateDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreateDensity(rc, *req); });
  }
  grpc::ServerReadReactor<grpc::ByteBuffer>* UploadDensity(grpc::CallbackServerContext* ctx,
                                                           grpc::ByteBuffer* resp) override {
    return new UploadReactor<v1::Density>(env_, ctx, resp, "UploadDensity",
                                          [this](const RequestContext& rc, const std::string& body, bool) {
                                            return env_.backend.CreateDensityFromFile(rc, body);
                                          });
  }
  grpc::ServerUnaryReactor* GetDensity(grpc::CallbackServerContext* ctx, const v1::GetDensityRequest* req,
                                       v1::Density* resp) override {
    return Offload(env_, ctx, "GetDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetDensity(rc, req->id()); });
  }
  grpc::ServerUnaryReactor* ListDensities(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                          v1::ListDensitiesResponse* resp) override {
    return Offload(env_, ctx, "ListDensities", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.ListDensities(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteDensity(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                          google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.DeleteDensity(rc, req->id()); });
  }

 private:
  Env& env_;
};

}  // namespace

std::unique_ptr<grpc::Service> NewDensitiesService(Env& env) { return std::make_unique<DensitiesService>(env); }

}  // namespace covplan::rpc
