// libFuzzer target: a region upload's body (GeoJSON in any CRS, or rings) through the server's
// own reader, the CRS decision and the ring checks. Any input must end in a region or a status,
// never a crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <string>

#include "covplan/api/region_record.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::v1::CreateRegionRequest request;
  request.set_geojson(std::string(reinterpret_cast<const char*>(data), size));
  absl::StatusOr<covplan::RegionRecord> record = covplan::RegionFromRequest(request);
  if (record.ok()) {
    // What is stored must read back.
    absl::StatusOr<covplan::RegionRecord> again = covplan::ParseRegionRecord(covplan::RegionRecordBody(*record));
    if (!again.ok()) __builtin_trap();
  }
  return 0;
}
