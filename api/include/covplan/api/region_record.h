// A stored region: its canonical geometry in local metres (what maps, plans and sessions use)
// and the frame its input came in (RegionFrame: the input CRS, the local frame's origin and
// rotation). The store keeps it as one GeoJSON Feature of the local geometry with the frame in
// its properties ("covplan_frame"), so every reader of the geometry reads metres; ids are the
// content hash of that text (a region given in planar metres keeps the id it always had).
//
//   absl::StatusOr<RegionRecord> r = RegionFromRequest(request);
//   store.Put(RecordKind::kRegion, RegionRecordId(*r), RegionRecordBody(*r));
#ifndef COVPLAN_API_REGION_RECORD_H_
#define COVPLAN_API_REGION_RECORD_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "covplan/crs/site_frame.h"
#include "covplan/geometry/region.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

struct RegionRecord {
  Region region;            // canonical (CanonicalRegion), local metres
  FrameSpec frame;          // resolved: crs and origin set
  std::string detected_by;  // how the CRS was decided, at creation ("" when read back)
};

// The region of a CreateRegionRequest (GeoJSON or rings) in its frame, placed in local metres
// and validated there; errors name the field (geojson..., rings..., frame...).
absl::StatusOr<RegionRecord> RegionFromRequest(const v1::CreateRegionRequest& request);
std::string RegionRecordBody(const RegionRecord& record);
// DataLoss when the stored text is not a region.
absl::StatusOr<RegionRecord> ParseRegionRecord(const std::string& body);
// "rgn_" and 16 hex digits of the SHA-256 of the body.
std::string RegionRecordId(const RegionRecord& record);
// The API's Region, with the geometry in input coordinates too when the frame is not the identity.
v1::Region RegionRecordToProto(const std::string& id, const RegionRecord& record, int64_t created_unix_ms);

// The frame's transformation, shared (PROJ objects are built once per region and reused).
absl::StatusOr<std::shared_ptr<const SiteFrame>> MakeSiteFrame(const FrameSpec& spec);

}  // namespace covplan

#endif  // COVPLAN_API_REGION_RECORD_H_
