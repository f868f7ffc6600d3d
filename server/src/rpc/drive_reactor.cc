#include "rpc/drive_reactor.h"

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/server/live_session.h"
#include "covplan/server/report_inbox.h"
#include "covplan/v1/covplan.pb.h"
#include "rpc/session_stream_reactor.h"
#include "rpc/wire.h"

namespace covplan::rpc {
namespace {

class DriveReactor final
    : public SessionStreamReactor<DriveReactor, grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>> {
 public:
  DriveReactor(Env& env, grpc::CallbackServerContext* ctx) : SessionStreamReactor(env) {
    if (!Begin(ctx, "Drive")) return;
    HappensBefore(Key());
    StartRead(&wire_);
  }
  void OnReadDone(bool ok) override {
    HappensAfter(Key());
    if (!ok) {  // the fleet closed its side (or the call broke): end the stream
      sink_->Close(absl::OkStatus());
      return;
    }
    request_.Clear();
    if (!ParseWire(&wire_, &request_)) {
      ++env_.metrics.rejected;
      sink_->Close(absl::InvalidArgumentError(
          absl::StrCat("message ", messages_ + 1, ": not a covplan.v1.DriveRequest (the bytes do not decode)")));
      return;
    }
    if (session_) return Take();
    if (request_.session_id().empty()) {
      return sink_->Close(absl::InvalidArgumentError("session_id: missing on the first message"));
    }
    // No read is in flight until the pool's Take starts one. session_ is written there before
    // that read, and never again; OnDone asks hold_, which the pool may be filling meanwhile.
    OpenOnPool("Drive", [this]() -> absl::Status {
      absl::StatusOr<std::shared_ptr<LiveSession>> session = env_.sessions.Find(rc_, request_.session_id());
      if (!session.ok()) return session.status();
      if (request_.input_coordinates()) {
        input_frame_ = (*session)->site_frame();
        sink_->SetInputFrame(input_frame_);
      }
      session_ = *session;
      hold_.Attach(session_, sink_, /*take_driving=*/true);
      Take();
      return absl::OkStatus();
    });
  }

 private:
  // Takes request_ (a message of the session's stream), then reads the next.
  void Take() {
    // A stream taken over by a newer one was closed with ABORTED: read no more.
    if (!session_->Drives(sink_.get())) return;
    ++messages_;
    if (absl::Status count = CheckReportCount(request_.reports_size(), -1); !count.ok()) {
      // Past any session's limit: one result for the message, nothing converted or relayed.
      sink_->AddResults(RejectMessage(messages_, count));
    } else if (!request_.session_id().empty() && request_.session_id() != session_->id()) {
      // A stream-level slip costs this message's reports, not the stream.
      sink_->AddResults(
          RejectAll(request_, messages_,
                    absl::StrCat("session_id: this stream drives ", session_->id(), ", not ", request_.session_id())));
    } else if (request_.reports_size() > 0) {
      if (input_frame_) ReportsFromInput(*input_frame_, &request_);
      // Added to the stream's next frame: at once here, once the owner answered when relayed.
      session_->Report(request_, messages_,
                       [sink = sink_](std::vector<v1::ReportResult> results) { sink->AddResults(std::move(results)); });
    }
    // On the pool (the first message) the call may be finishing meanwhile: read only while the
    // sink has not finished it.
    sink_->WhileOpen([this] {
      HappensBefore(Key());
      StartRead(&wire_);
    });
  }

  int64_t messages_ = 0;
  std::shared_ptr<const SiteFrame> input_frame_;  // the fleet speaks the region's input CRS
  grpc::ByteBuffer wire_;
  v1::DriveRequest request_;
  std::shared_ptr<LiveSession> session_;  // the session driven, once the pool found it
};

}  // namespace

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* NewDriveReactor(Env& env,
                                                                             grpc::CallbackServerContext* ctx) {
  return new DriveReactor(env, ctx);
}

}  // namespace covplan::rpc
