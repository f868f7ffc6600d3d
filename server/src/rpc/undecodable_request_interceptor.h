// gRPC's callback handlers refuse a unary or server-streaming request whose bytes do not decode
// before any covplan code runs, with a bare UNIMPLEMENTED; the request is the caller's mistake,
// so the status becomes INVALID_ARGUMENT naming the message. (The streams that read several
// messages, Drive and the uploads, and WatchSession, whose frames are written as shared bytes, are
// served raw and parse their messages themselves.)
//
//   interceptors.push_back(rpc::NewUndecodableRequestInterceptorFactory());
#ifndef COVPLAN_SERVER_RPC_UNDECODABLE_REQUEST_INTERCEPTOR_H_
#define COVPLAN_SERVER_RPC_UNDECODABLE_REQUEST_INTERCEPTOR_H_

#include <memory>

#include <grpcpp/support/server_interceptor.h>

namespace covplan::rpc {

// The factory to give the server builder (SetInterceptorCreators).
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> NewUndecodableRequestInterceptorFactory();

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_UNDECODABLE_REQUEST_INTERCEPTOR_H_
