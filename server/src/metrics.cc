#include "covplan/server/metrics.h"

#include <sstream>

#include "absl/strings/str_cat.h"

namespace covplan {

void Metrics::ObserveRequest(const std::string& transport, const std::string& method, const std::string& code,
                             double seconds) {
  MutexLock lock(&mu_);
  Series& s = requests_[{transport, method, code}];
  ++s.count;
  s.sum += seconds;
  for (size_t b = 0; b < kBuckets.size(); ++b) {
    if (seconds <= kBuckets[b]) ++s.buckets[b];
  }
}

void Metrics::AddGauge(const std::string& name, const std::string& help, const std::string& type,
                       std::function<double()> read) {
  MutexLock lock(&mu_);
  gauges_.push_back({name, help, type, std::move(read)});
}

std::string Metrics::Render() const {
  std::ostringstream out;
  out.precision(12);
  auto scalar = [&](const char* name, const char* help, const char* type, double value) {
    out << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n"
        << name << " " << value << "\n";
  };
  MutexLock lock(&mu_);
  out << "# HELP covplan_requests_total Requests served, by transport, method and status.\n"
      << "# TYPE covplan_requests_total counter\n";
  for (const auto& [key, s] : requests_) {
    const auto& [transport, method, code] = key;
    out << "covplan_requests_total{transport=\"" << transport << "\",method=\"" << method << "\",code=\"" << code
        << "\"} " << s.count << "\n";
  }
  out << "# HELP covplan_request_seconds Request latency.\n# TYPE covplan_request_seconds histogram\n";
  for (const auto& [key, s] : requests_) {
    const auto& [transport, method, code] = key;
    const std::string labels =
        absl::StrCat("transport=\"", transport, "\",method=\"", method, "\",code=\"", code, "\"");
    for (size_t b = 0; b < kBuckets.size(); ++b) {
      out << "covplan_request_seconds_bucket{" << labels << ",le=\"" << kBuckets[b] << "\"} " << s.buckets[b] << "\n";
    }
    out << "covplan_request_seconds_bucket{" << labels << ",le=\"+Inf\"} " << s.count << "\n"
        << "covplan_request_seconds_sum{" << labels << "} " << s.sum << "\n"
        << "covplan_request_seconds_count{" << labels << "} " << s.count << "\n";
  }
  scalar("covplan_frames_sent_total", "Session frames written to streams.", "counter", frames_sent.load());
  scalar("covplan_frame_encodings_total",
         "Frames encoded for streams: once per frame, encoding and coordinate choice, not per stream.", "counter",
         frame_encodings.load());
  scalar("covplan_frames_skipped_total", "Frames replaced by a newer one before a slow stream took them.", "counter",
         frames_skipped.load());
  scalar("covplan_streams_open", "Open watch, drive and event streams.", "gauge", streams_open.load());
  scalar("covplan_map_builds_total", "Annulus maps computed.", "counter", map_builds.load());
  scalar("covplan_map_loads_total", "Annulus maps read back from the store.", "counter", map_loads.load());
  scalar("covplan_rejected_total", "Requests refused by a limit (RESOURCE_EXHAUSTED / 429).", "counter",
         rejected.load());
  scalar("covplan_relay_frames_in_total", "Frames received over Redis for sessions other replicas run.", "counter",
         relay_frames_in.load());
  scalar("covplan_relay_frames_repeated_total", "Relayed frames skipped as already shown (after a take-over).",
         "counter", relay_frames_repeated.load());
  scalar("covplan_relay_calls_failed_total", "Calls forwarded to another replica that got no answer.", "counter",
         relay_calls_failed.load());
  for (const Gauge& g : gauges_) scalar(g.name.c_str(), g.help.c_str(), g.type.c_str(), g.read());
  return out.str();
}

}  // namespace covplan
