// The gRPC face of the server: the covplan.v1 services on the callback API. Unary calls run on
// the worker pool when heavy (IsHeavyMethod) and on the light pool otherwise, never on gRPC's
// reaction threads; session streams hold a latest-value
// mailbox with one write in flight, and every call is finished exactly once.
//
//   GrpcServices services(backend, sessions, workers, light, metrics, keys);
//   services.Register(builder);
#ifndef COVPLAN_SERVER_GRPC_SERVICES_H_
#define COVPLAN_SERVER_GRPC_SERVICES_H_

#include <memory>

#include <grpcpp/server_builder.h>

#include "covplan/server/api_keys.h"
#include "covplan/server/backend.h"
#include "covplan/server/metrics.h"
#include "covplan/server/session_manager.h"
#include "covplan/server/thread_pool.h"
#include "covplan/sync/byte_budget.h"

namespace covplan {

class GrpcServices {
 public:
  // keys null: no API keys (every caller is the default tenant's admin).
  // `buffered` (may be null) bounds the upload parts held at once.
  GrpcServices(Backend& backend, SessionManager& sessions, ThreadPool& heavy, ThreadPool& light, Metrics& metrics,
               ApiKeys* keys, ByteBudget* buffered);
  ~GrpcServices();
  void Register(grpc::ServerBuilder& builder);
  int uploads_open() const;  // upload streams open now (--max-uploads)

  struct Env;

 private:
  std::unique_ptr<Env> env_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_GRPC_SERVICES_H_
