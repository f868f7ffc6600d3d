// gRPC server reflection v1 (grpc.reflection.v1.ServerReflection), beside the v1alpha that gRPC
// 1.51's plugin serves: current tools ask v1 first. Answers from the generated descriptor pool:
// the services' names, files by name or by symbol (with their dependencies), extensions.
//
//   ReflectionV1Service reflection({"covplan.v1.Regions", ...});
//   builder.RegisterService(&reflection);
#ifndef COVPLAN_SERVER_REFLECTION_V1_H_
#define COVPLAN_SERVER_REFLECTION_V1_H_

#include <string>
#include <vector>

#include "grpc/reflection/v1/reflection.grpc.pb.h"

namespace covplan {

class ReflectionV1Service final : public grpc::reflection::v1::ServerReflection::CallbackService {
 public:
  // services  the full names listed by list_services
  explicit ReflectionV1Service(std::vector<std::string> services) : services_(std::move(services)) {}

  grpc::ServerBidiReactor<grpc::reflection::v1::ServerReflectionRequest,
                          grpc::reflection::v1::ServerReflectionResponse>*
  ServerReflectionInfo(grpc::CallbackServerContext* context) override;

 private:
  const std::vector<std::string> services_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_REFLECTION_V1_H_
