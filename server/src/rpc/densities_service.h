// The covplan.v1.Densities service: densities, each call on the pool.
//
//   builder.RegisterService(service.get());   // service = rpc::NewDensitiesService(env)
#ifndef COVPLAN_SERVER_RPC_DENSITIES_SERVICE_H_
#define COVPLAN_SERVER_RPC_DENSITIES_SERVICE_H_

#include <memory>

#include <grpcpp/impl/service_type.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// A service on `env`, which outlives it.
std::unique_ptr<grpc::Service> NewDensitiesService(Env& env);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_DENSITIES_SERVICE_H_
