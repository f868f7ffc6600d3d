// The covplan.v1.Regions service: regions and their maps, each call on the pool.
//
//   builder.RegisterService(service.get());   // service = rpc::NewRegionsService(env)
#ifndef COVPLAN_SERVER_RPC_REGIONS_SERVICE_H_
#define COVPLAN_SERVER_RPC_REGIONS_SERVICE_H_

#include <memory>

#include <grpcpp/impl/service_type.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// A service on `env`, which outlives it.
std::unique_ptr<grpc::Service> NewRegionsService(Env& env);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_REGIONS_SERVICE_H_
