// The covplan.v1.Plans service: plans, at once or streaming their progress.
//
//   builder.RegisterService(service.get());   // service = rpc::NewPlansService(env)
#ifndef COVPLAN_SERVER_RPC_PLANS_SERVICE_H_
#define COVPLAN_SERVER_RPC_PLANS_SERVICE_H_

#include <memory>

#include <grpcpp/impl/service_type.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// A service on `env`, which outlives it.
std::unique_ptr<grpc::Service> NewPlansService(Env& env);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_PLANS_SERVICE_H_
