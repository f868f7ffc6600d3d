// A session's frames encoded once per frame and coordinate choice, however many streams send
// them: the JSON text of the SSE streams, the protobuf bytes of the gRPC ones. Each stream adds
// only what is its own (its `seq`, a Drive stream's report results) to the shared encoding.
//
//   FrameEncodingCache<grpc::Slice> wire(EncodeWire, metrics.frame_encodings);
//   grpc::Slice bytes = wire.Get(frame, input_frame);   // the frame without seq, in input's CRS
#ifndef COVPLAN_SERVER_FRAME_ENCODING_CACHE_H_
#define COVPLAN_SERVER_FRAME_ENCODING_CACHE_H_

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>

#include "absl/status/status.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"
#include "spdlog/spdlog.h"

namespace covplan {

// `Encoded` is cheap to copy (a shared pointer, a reference-counted slice): a hit copies it under
// the cache's lock.
template <typename Encoded>
class FrameEncodingCache {
 public:
  // Encodes a frame whose seq is cleared, already in the stream's coordinates.
  using Encode = Encoded (*)(const v1::Frame& frame);
  // encodings: counts every frame encoded (a metric).
  FrameEncodingCache(Encode encode, std::atomic<int64_t>& encodings) : encode_(encode), encodings_(encodings) {}

  // input: the region's input frame (the stream asked for input_coordinates), or null for local
  // metres.
  Encoded Get(const std::shared_ptr<const v1::Frame>& frame, const SiteFrame* input) ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(&mu_);
      if (const Encoded* hit = FindLocked(frame, input)) return *hit;
    }
    // Outside the lock: streams of other sessions go on meanwhile. Two streams that miss the same
    // frame at once both encode it, and the second keeps the first's.
    v1::Frame copy = *frame;
    copy.clear_seq();
    if (input) {
      if (absl::Status s = FrameToInput(*input, &copy); !s.ok()) {
        spdlog::warn("frame {} not converted to input coordinates: {}", copy.tick(), std::string(s.message()));
      }
    }
    Encoded encoded = encode_(copy);
    ++encodings_;
    MutexLock lock(&mu_);
    if (const Encoded* hit = FindLocked(frame, input)) return *hit;
    if (entries_.size() >= sweep_at_) SweepLocked();
    entries_.insert_or_assign(Key{frame.get(), input}, Entry{frame, encoded});
    return encoded;
  }

 private:
  using Key = std::pair<const v1::Frame*, const SiteFrame*>;
  struct KeyHash {
    size_t operator()(const Key& k) const {
      return std::hash<const void*>()(k.first) * 31 + std::hash<const void*>()(k.second);
    }
  };
  struct Entry {
    std::weak_ptr<const v1::Frame> frame;
    Encoded encoded;
  };
  const Encoded* FindLocked(const std::shared_ptr<const v1::Frame>& frame, const SiteFrame* input)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    auto e = entries_.find(Key{frame.get(), input});
    // An expired entry's frame is gone: a live frame at its address is another frame.
    if (e == entries_.end() || e->second.frame.lock() != frame) return nullptr;
    return &e->second.encoded;
  }
  // Drops the entries of frames no stream holds any more. A frame lives while a session or a
  // stream's mailbox holds it, so the live ones are a few per session and stream in a write,
  // whatever the number of sessions: the sweep runs again when the map has doubled.
  void SweepLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    for (auto e = entries_.begin(); e != entries_.end();) {
      e = e->second.frame.expired() ? entries_.erase(e) : std::next(e);
    }
    sweep_at_ = std::max<size_t>(kMinSweep, 2 * entries_.size());
  }

  static constexpr size_t kMinSweep = 64;
  const Encode encode_;
  std::atomic<int64_t>& encodings_;
  Mutex mu_;
  std::unordered_map<Key, Entry, KeyHash> entries_ ABSL_GUARDED_BY(mu_);
  size_t sweep_at_ ABSL_GUARDED_BY(mu_) = kMinSweep;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_FRAME_ENCODING_CACHE_H_
