#include "covplan/server/reflection_v1.h"

#include <set>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

namespace covplan {
namespace {

namespace rv1 = grpc::reflection::v1;
using google::protobuf::DescriptorPool;
using google::protobuf::FileDescriptor;

// One request, one response, in order; the stream ends when the client closes its side.
class Reactor final : public grpc::ServerBidiReactor<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse> {
 public:
  explicit Reactor(const std::vector<std::string>& services) : services_(services) { StartRead(&request_); }

  void OnReadDone(bool ok) override {
    if (!ok) return Finish(grpc::Status::OK);
    Answer();
    StartWrite(&response_);
  }
  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status(grpc::StatusCode::CANCELLED, "stream broken"));
    StartRead(&request_);
  }
  void OnDone() override { delete this; }

 private:
  void Error(grpc::StatusCode code, const std::string& message) {
    response_.mutable_error_response()->set_error_code(code);
    response_.mutable_error_response()->set_error_message(message);
  }
  // The file and every file it depends on, each once per stream (as clients expect).
  void Files(const FileDescriptor* file) {
    std::vector<const FileDescriptor*> todo = {file};
    rv1::FileDescriptorResponse* out = response_.mutable_file_descriptor_response();
    while (!todo.empty()) {
      const FileDescriptor* f = todo.back();
      todo.pop_back();
      if (!sent_.insert(f->name()).second) continue;
      google::protobuf::FileDescriptorProto proto;
      f->CopyTo(&proto);
      proto.SerializeToString(out->add_file_descriptor_proto());
      for (int i = 0; i < f->dependency_count(); ++i) todo.push_back(f->dependency(i));
    }
  }
  void Answer() {
    response_.Clear();
    response_.set_valid_host(request_.host());
    *response_.mutable_original_request() = request_;
    const DescriptorPool* pool = DescriptorPool::generated_pool();
    switch (request_.message_request_case()) {
      case rv1::ServerReflectionRequest::kListServices:
        for (const std::string& name : services_)
          response_.mutable_list_services_response()->add_service()->set_name(name);
        return;
      case rv1::ServerReflectionRequest::kFileByFilename:
        if (const FileDescriptor* f = pool->FindFileByName(request_.file_by_filename())) return Files(f);
        return Error(grpc::StatusCode::NOT_FOUND, "file not found: " + request_.file_by_filename());
      case rv1::ServerReflectionRequest::kFileContainingSymbol:
        if (const FileDescriptor* f = pool->FindFileContainingSymbol(request_.file_containing_symbol()))
          return Files(f);
        return Error(grpc::StatusCode::NOT_FOUND, "symbol not found: " + request_.file_containing_symbol());
      case rv1::ServerReflectionRequest::kFileContainingExtension: {
        const auto& e = request_.file_containing_extension();
        const auto* type = pool->FindMessageTypeByName(e.containing_type());
        const auto* ext = type ? pool->FindExtensionByNumber(type, e.extension_number()) : nullptr;
        if (ext) return Files(ext->file());
        return Error(grpc::StatusCode::NOT_FOUND, "extension not found");
      }
      case rv1::ServerReflectionRequest::kAllExtensionNumbersOfType: {
        const auto* type = pool->FindMessageTypeByName(request_.all_extension_numbers_of_type());
        if (!type)
          return Error(grpc::StatusCode::NOT_FOUND, "type not found: " + request_.all_extension_numbers_of_type());
        std::vector<const google::protobuf::FieldDescriptor*> extensions;
        pool->FindAllExtensions(type, &extensions);
        auto* out = response_.mutable_all_extension_numbers_response();
        out->set_base_type_name(type->full_name());
        for (const auto* f : extensions) out->add_extension_number(f->number());
        return;
      }
      default:
        return Error(grpc::StatusCode::INVALID_ARGUMENT, "message_request: missing");
    }
  }

  const std::vector<std::string>& services_;
  rv1::ServerReflectionRequest request_;
  rv1::ServerReflectionResponse response_;
  std::set<std::string> sent_;
};

}  // namespace

grpc::ServerBidiReactor<rv1::ServerReflectionRequest, rv1::ServerReflectionResponse>*
ReflectionV1Service::ServerReflectionInfo(grpc::CallbackServerContext*) {
  return new Reactor(services_);
}

}  // namespace covplan
