// Frames as JSON without their per-stream `seq`, made once per frame (and coordinate choice)
// however many streams send it: the event loop splices each stream's seq in.
//
//   std::shared_ptr<const std::string> json = cache.Get(frame, input_frame);   // "{...}" without "seq"
#ifndef COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_
#define COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan::rest {

class FrameJsonCache {
 public:
  // input: the region's input frame, or null for local metres.
  std::shared_ptr<const std::string> Get(const std::shared_ptr<const v1::Frame>& frame, const SiteFrame* input) {
    {
      MutexLock lock(&mu_);
      for (const Entry& e : entries_) {
        if (e.input == input && e.frame.lock() == frame) return e.json;
      }
    }
    v1::Frame copy = *frame;
    copy.clear_seq();
    if (input) FrameToInput(*input, &copy).IgnoreError();
    std::string text = MessageToJson(copy);
    // seq is field 1, printed first (as "0": primitive fields are always printed); each stream
    // writes its own in its place.
    static constexpr std::string_view kSeq = "{\"seq\":\"0\",";
    if (text.compare(0, kSeq.size(), kSeq) == 0) text.erase(1, kSeq.size() - 1);
    auto json = std::make_shared<const std::string>(std::move(text));
    MutexLock lock(&mu_);
    entries_.push_back({frame, input, json});
    if (entries_.size() > 64) entries_.erase(entries_.begin());
    return json;
  }

 private:
  struct Entry {
    std::weak_ptr<const v1::Frame> frame;
    const SiteFrame* input;
    std::shared_ptr<const std::string> json;
  };
  Mutex mu_;
  std::vector<Entry> entries_ ABSL_GUARDED_BY(mu_);  // the newest last
};

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_
