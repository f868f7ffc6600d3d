// Frames as protobuf bytes without their per-stream `seq`, serialised once per frame (and
// coordinate choice) however many Watch and Drive streams send it. A stream writes these bytes
// and then its own few (its seq, a Drive stream's report results): protobuf parses two
// serialised messages one after the other as the one message they merge into, so every client
// reads the frame it always read.
//
//   FrameWireCache cache(metrics.frame_encodings);
//   grpc::Slice shared = cache.Get(frame, input_frame);   // reference-counted, never copied again
#ifndef COVPLAN_SERVER_RPC_FRAME_WIRE_CACHE_H_
#define COVPLAN_SERVER_RPC_FRAME_WIRE_CACHE_H_

#include <atomic>
#include <cstdint>

#include <grpcpp/support/slice.h>

#include "covplan/v1/covplan.pb.h"
#include "frame_encoding_cache.h"

namespace covplan::rpc {

inline grpc::Slice FrameWireWithoutSeq(const v1::Frame& frame) { return grpc::Slice(frame.SerializeAsString()); }

class FrameWireCache final : public FrameEncodingCache<grpc::Slice> {
 public:
  explicit FrameWireCache(std::atomic<int64_t>& encodings) : FrameEncodingCache(FrameWireWithoutSeq, encodings) {}
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_FRAME_WIRE_CACHE_H_
