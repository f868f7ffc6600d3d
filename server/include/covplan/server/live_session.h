// A live session as the transports see it, wherever it runs: the Session this server steps
// itself, or (on a store several servers share) a RelayedSession, run by another replica and
// reached through Redis. Watch and Drive streams, SSE and the REST calls use only this, so any
// replica serves any session's clients.
//
//   absl::StatusOr<std::shared_ptr<LiveSession>> s = sessions.Find(ctx, id);
//   (*s)->Subscribe(sink);
#ifndef COVPLAN_SERVER_LIVE_SESSION_H_
#define COVPLAN_SERVER_LIVE_SESSION_H_

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "covplan/crs/site_frame.h"
#include "covplan/server/frame_sink.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class LiveSession {
 public:
  using ReportDone = std::function<void(std::vector<v1::ReportResult> results)>;
  virtual ~LiveSession() = default;

  virtual const std::string& id() const = 0;
  // The region's input CRS and local frame, for streams that want input coordinates.
  virtual std::shared_ptr<const SiteFrame> site_frame() const = 0;

  // Adds a sink and offers it the newest frame at once when there is one (a reconnecting watcher
  // starts from the full state); the sink's `seq` is its own.
  virtual void Subscribe(std::shared_ptr<FrameSink> sink) = 0;
  // Removes the sink; a Drive stream's sink gives the driving up with it.
  virtual void Unsubscribe(const FrameSink* sink) = 0;
  // Makes `sink` the stream that drives the session; the one before it, on any replica, is
  // closed with ABORTED.
  virtual void TakeDriving(const std::shared_ptr<FrameSink>& sink) = 0;
  // Whether `sink` still drives the session (false once a newer stream took over).
  virtual bool Drives(const FrameSink* sink) const = 0;

  // Message `message` of the driving stream: one result per report, given to `done` (at once
  // here, once the owner answered when relayed). Must not block.
  virtual void Report(const v1::DriveRequest& request, int64_t message, ReportDone done) = 0;
  // A unary report (REST, gRPC Report); may block (call it off the transport's threads).
  virtual absl::StatusOr<v1::ReportResponse> ReportOnce(v1::DriveRequest request) = 0;
  // May block, as ReportOnce.
  virtual absl::StatusOr<v1::Session> Update(const v1::UpdateSessionRequest& request) = 0;
  virtual absl::StatusOr<v1::Session> Get() const = 0;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_LIVE_SESSION_H_
