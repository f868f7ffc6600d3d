#include "covplan/server/grpc_services.h"

#include <memory>
#include <utility>
#include <vector>

#include "rpc/call_env.h"
#include "rpc/densities_service.h"
#include "rpc/plans_service.h"
#include "rpc/regions_service.h"
#include "rpc/sessions_service.h"
#include "rpc/undecodable_request_interceptor.h"

namespace covplan {

// The services, one file each under rpc/ with the reactors and sinks they share.
struct GrpcServices::Impl {
  explicit Impl(Env& env)
      : regions(rpc::NewRegionsService(env)),
        densities(rpc::NewDensitiesService(env)),
        plans(rpc::NewPlansService(env)),
        sessions(rpc::NewSessionsService(env)) {}
  std::unique_ptr<grpc::Service> regions;
  std::unique_ptr<grpc::Service> densities;
  std::unique_ptr<grpc::Service> plans;
  std::unique_ptr<grpc::Service> sessions;
};

GrpcServices::GrpcServices(Backend& backend, SessionManager& sessions, ThreadPool& heavy, ThreadPool& light,
                           Metrics& metrics, ApiKeys* keys, ByteBudget* buffered)
    : env_(new Env{
          backend, sessions, heavy, light, metrics, keys, buffered, {0}, rpc::FrameWireCache(metrics.frame_encodings)}),
      impl_(std::make_unique<Impl>(*env_)) {}
GrpcServices::~GrpcServices() = default;

int GrpcServices::uploads_open() const { return env_->uploads.load(); }

void GrpcServices::Register(grpc::ServerBuilder& builder) {
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(rpc::NewUndecodableRequestInterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.RegisterService(impl_->regions.get());
  builder.RegisterService(impl_->densities.get());
  builder.RegisterService(impl_->plans.get());
  builder.RegisterService(impl_->sessions.get());
}

}  // namespace covplan
