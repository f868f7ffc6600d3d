// The server's metrics in the Prometheus text format: request counts and latency histograms per
// transport, method and status, counters the streaming code bumps (frames sent and skipped), and
// gauges read when scraped (cache, sessions, open streams). One instance per server, no globals.
//
//   Metrics metrics;
//   metrics.ObserveRequest("grpc", "CreateRegion", "OK", 0.004);
//   std::string text = metrics.Render();
#ifndef COVPLAN_SERVER_METRICS_H_
#define COVPLAN_SERVER_METRICS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class Metrics {
 public:
  // Latency buckets, seconds.
  static constexpr std::array<double, 12> kBuckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                      0.05,   0.1,   0.25,   0.5,   1,    5};

  void ObserveRequest(const std::string& transport, const std::string& method, const std::string& code, double seconds);
  // A gauge (or a counter kept elsewhere) read at scrape time.
  void AddGauge(const std::string& name, const std::string& help, const std::string& type,
                std::function<double()> read);

  std::atomic<int64_t> frames_sent{0};
  std::atomic<int64_t> frames_skipped{0};  // replaced in a stream's mailbox before they were written
  // Frames encoded for streams (protobuf or JSON, per coordinate choice): once per frame and
  // encoding, however many streams write it (FrameEncodingCache).
  std::atomic<int64_t> frame_encodings{0};
  std::atomic<int64_t> streams_open{0};
  std::atomic<int64_t> map_builds{0};  // maps computed (not loaded)
  std::atomic<int64_t> map_loads{0};   // maps read back from the store
  std::atomic<int64_t> rejected{0};    // requests refused by a limit
  // The relay between replicas (SessionRelay): frames this replica received for sessions run
  // elsewhere, those skipped as already shown (after a take-over), and forwarded calls that failed.
  std::atomic<int64_t> relay_frames_in{0};
  std::atomic<int64_t> relay_frames_repeated{0};
  std::atomic<int64_t> relay_calls_failed{0};

  std::string Render() const;

 private:
  struct Series {
    int64_t count = 0;
    double sum = 0;
    std::array<int64_t, kBuckets.size()> buckets{};
  };
  struct Gauge {
    std::string name, help, type;
    std::function<double()> read;
  };
  mutable Mutex mu_;
  std::map<std::tuple<std::string, std::string, std::string>, Series> requests_ ABSL_GUARDED_BY(mu_);
  std::vector<Gauge> gauges_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_METRICS_H_
