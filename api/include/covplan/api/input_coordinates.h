// The API's messages with their positions moved between the local metric frame covplan works in
// and a region's input CRS (longitude/latitude, a projected CRS, a fleet's own frame): plans and
// frames asked for with `input_coordinates`, and reports sent that way. Velocities, lengths and
// headings stay metric in the local frame.
//
//   if (request.input_coordinates()) PlanToInput(*frame, &plan);
#ifndef COVPLAN_API_INPUT_COORDINATES_H_
#define COVPLAN_API_INPUT_COORDINATES_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "covplan/crs/site_frame.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// Bars' polylines, centroids, positions and paths.
absl::Status PlanToInput(const SiteFrame& frame, v1::Plan* plan);
// Bars' polylines, every agent's position, target and reported position, report results.
absl::Status FrameToInput(const SiteFrame& frame, v1::Frame* out);
// The reports' positions to local metres; one that cannot be placed becomes NaN (and is refused
// by name when checked).
void ReportsFromInput(const SiteFrame& frame, v1::DriveRequest* request);

// Inputs given in the input CRS, to local metres in place. InvalidArgument naming the point
// (`field`, `field[i]`) PROJ cannot transform.
absl::Status PointFromInput(const SiteFrame& frame, v1::Point* point, const std::string& field);
absl::Status PointsFromInput(const SiteFrame& frame, google::protobuf::RepeatedPtrField<v1::Point>* points,
                             const std::string& field);
// A density given in the input CRS: Gaussian means moved (covariances stay m^2, the floor per
// m^2); a raster resampled onto a grid of the same size over the local bounding box of its
// bounds (bilinear in its input grid, 0 outside it; its values stay per m^2). `field` names it
// ("density"). A raster of more than max_raster_cells cells (> 0; the server's
// --max-raster-cells) is refused before it is resampled.
absl::Status DensityFromInput(const SiteFrame& frame, v1::DensitySpec* density, const std::string& field,
                              int64_t max_raster_cells = 0);
// A session's definition (its agents' positions, an inline density) and a plan's request (its
// starts, an inline density): to local metres, input_coordinates cleared, so what is stored and
// planned is metric.
absl::Status SessionSpecFromInput(const SiteFrame& frame, v1::CreateSessionRequest* spec, int64_t max_raster_cells = 0);
absl::Status PlanRequestFromInput(const SiteFrame& frame, v1::CreatePlanRequest* request, int64_t max_raster_cells = 0);

}  // namespace covplan

#endif  // COVPLAN_API_INPUT_COORDINATES_H_
