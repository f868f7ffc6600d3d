// Frames as JSON without their per-stream `seq`, made once per frame (and coordinate choice)
// however many SSE streams send it: the event loop splices each stream's seq in.
//
//   FrameJsonCache cache(metrics.frame_encodings);
//   std::shared_ptr<const std::string> json = cache.Get(frame, input_frame);   // "{...}" without "seq"
#ifndef COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_
#define COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "covplan/api/convert.h"
#include "covplan/v1/covplan.pb.h"
#include "frame_encoding_cache.h"

namespace covplan::rest {

// The frame's JSON with its seq left out: "{" and the fields after it.
inline std::shared_ptr<const std::string> FrameJsonWithoutSeq(const v1::Frame& frame) {
  std::string text = MessageToJson(frame);
  // seq is field 1, printed first (as "0": primitive fields are always printed); each stream
  // writes its own in its place.
  static constexpr std::string_view kSeq = "{\"seq\":\"0\",";
  if (text.compare(0, kSeq.size(), kSeq) == 0) text.erase(1, kSeq.size() - 1);
  return std::make_shared<const std::string>(std::move(text));
}

class FrameJsonCache final : public FrameEncodingCache<std::shared_ptr<const std::string>> {
 public:
  explicit FrameJsonCache(std::atomic<int64_t>& encodings) : FrameEncodingCache(FrameJsonWithoutSeq, encodings) {}
};

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_FRAME_JSON_CACHE_H_
