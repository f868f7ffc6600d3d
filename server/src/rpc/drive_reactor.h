// Drive: a fleet's bidirectional stream, its reports in and the session's frames out.
// Served raw: each message is parsed here, so garbage ends the stream with INVALID_ARGUMENT
// naming the message (gRPC's own parsing would make it look like the fleet's end of stream).
// The first message names the session: the pool finds it (see SessionStreamHold), then takes that
// message's reports and asks for the next.
//
//   return rpc::NewDriveReactor(env_, ctx);
#ifndef COVPLAN_SERVER_RPC_DRIVE_REACTOR_H_
#define COVPLAN_SERVER_RPC_DRIVE_REACTOR_H_

#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/server_callback.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// The reactor of one Drive call; it deletes itself when the call is done.
grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* NewDriveReactor(Env& env,
                                                                             grpc::CallbackServerContext* ctx);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_DRIVE_REACTOR_H_
