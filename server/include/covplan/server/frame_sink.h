// A stream's end of a live session: where the session's loop leaves frames for one watcher or
// one driving fleet. The transports implement it (a gRPC stream, an SSE response) as a
// latest-value mailbox, so a slow reader skips stale frames and nothing queues up.
//
//   session->Subscribe(std::make_shared<MySink>(...));
#ifndef COVPLAN_SERVER_FRAME_SINK_H_
#define COVPLAN_SERVER_FRAME_SINK_H_

#include <memory>

#include "absl/status/status.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // The newest frame; replaces one not yet taken (a skipped frame). Must not block.
  virtual void Offer(std::shared_ptr<const v1::Frame> frame) = 0;
  // No more frames: the session stopped (OK), the server is draining (UNAVAILABLE), or a newer
  // Drive stream took the session over (ABORTED). Must not block.
  virtual void Close(const absl::Status& status) = 0;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_FRAME_SINK_H_
