// Between the API's messages (covplan.v1) and the core's types: regions and their content ids,
// densities, plan options and plans, map summaries. Messages name the API's fields.
//
//   absl::StatusOr<Region> region = RegionFromRequest(request);
//   std::string id = RegionId(*region);
#ifndef COVPLAN_API_CONVERT_H_
#define COVPLAN_API_CONVERT_H_

#include <string>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/planner.h"
#include "covplan/density/density.h"
#include "covplan/geometry/region.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// The same region whatever vertex each ring starts from: rings start at their least (x, y) vertex.
Region CanonicalRegion(const Region& region);
// 16 hex digits of the SHA-256 of `text` (content ids).
std::string Sha256Hex16(const std::string& text);
// A list's page token is the last id of the previous page: `prefix` and 16 hex digits, or empty.
// InvalidArgument naming page_token otherwise (a mistyped token must not restart at page 1).
absl::Status CheckPageToken(const std::string& token, const std::string& prefix);

absl::StatusOr<DensityModel> DensityFromProto(const v1::DensitySpec& spec);
// A density from JSON text in any of its spellings: the API's DensitySpec (`{"gaussianMixture":
// {...}}`, protobuf JSON mapping), a CreateDensityRequest (`{"density": {...}}`), or the file
// format with "type" (`{"type": "gaussian_mixture", ...}`). Files, uploads and the CLI all read
// densities through this.
absl::StatusOr<DensityModel> ReadDensityJson(const std::string& text);
v1::DensitySpec DensityToProto(const DensityModel& model);
// "dns_" and 16 hex digits of the SHA-256 of DensityToJson(model).
std::string DensityId(const DensityModel& model);

// The strategy name ("" = sectorial) and the parameters over PlanOptions' defaults.
absl::StatusOr<PlanOptions> PlanOptionsFromProto(const std::string& strategy, const v1::PlanParameters& parameters);
v1::Plan PlanToProto(const CoveragePlan& plan);
// The inverse of PlanToProto (an unknown strategy name reads as sectorial).
CoveragePlan PlanFromProto(const v1::Plan& plan);

v1::MapSummary MapSummaryToProto(const std::string& region_id, int target_vertices, const AnnulusMap& map);

// The one JSON printer of the API's messages (REST bodies, SSE events, every CLI --json): the
// protobuf JSON mapping, lowerCamelCase names, fields at their defaults printed too.
std::string MessageToJson(const google::protobuf::Message& message);

v1::Point ToPoint(const Eigen::Vector2d& p);
Eigen::MatrixX2d FromPoints(const google::protobuf::RepeatedPtrField<v1::Point>& points);
void SetTimestamp(int64_t unix_ms, google::protobuf::Timestamp* out);

}  // namespace covplan

#endif  // COVPLAN_API_CONVERT_H_
