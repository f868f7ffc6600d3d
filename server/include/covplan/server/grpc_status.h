// An absl::Status as a gRPC status (the codes are the same numbers, one to one). The only place
// the server turns a status into gRPC's.
//
//   reactor->Finish(ToGrpcStatus(status));
#ifndef COVPLAN_SERVER_GRPC_STATUS_H_
#define COVPLAN_SERVER_GRPC_STATUS_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace covplan {

grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace covplan

#endif  // COVPLAN_SERVER_GRPC_STATUS_H_
