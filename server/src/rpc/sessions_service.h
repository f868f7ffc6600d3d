// The covplan.v1.Sessions service: live sessions, their frames and their fleets' reports.
//
//   builder.RegisterService(service.get());   // service = rpc::NewSessionsService(env)
#ifndef COVPLAN_SERVER_RPC_SESSIONS_SERVICE_H_
#define COVPLAN_SERVER_RPC_SESSIONS_SERVICE_H_

#include <memory>

#include <grpcpp/impl/service_type.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// A service on `env`, which outlives it.
std::unique_ptr<grpc::Service> NewSessionsService(Env& env);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_SESSIONS_SERVICE_H_
