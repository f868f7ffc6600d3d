// WatchSession: a stream of a session's frames, opened on the pool (see SessionStreamReactor).
//
//   return rpc::NewWatchReactor(env_, ctx, *req);
#ifndef COVPLAN_SERVER_RPC_WATCH_REACTOR_H_
#define COVPLAN_SERVER_RPC_WATCH_REACTOR_H_

#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/server_callback.h>

#include "rpc/call_env.h"

namespace covplan::rpc {

// The reactor of one WatchSession call (served raw: `request` is a WatchSessionRequest's bytes);
// it deletes itself when the call is done.
grpc::ServerWriteReactor<grpc::ByteBuffer>* NewWatchReactor(Env& env, grpc::CallbackServerContext* ctx,
                                                            const grpc::ByteBuffer& request);

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_WATCH_REACTOR_H_
