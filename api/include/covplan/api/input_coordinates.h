// The API's messages with their positions moved between the local metric frame covplan works in
// and a region's input CRS (longitude/latitude, a projected CRS, a fleet's own frame): plans and
// frames asked for with `input_coordinates`, and reports sent that way. Velocities, lengths and
// headings stay metric in the local frame.
//
//   if (request.input_coordinates()) PlanToInput(*frame, &plan);
#ifndef COVPLAN_API_INPUT_COORDINATES_H_
#define COVPLAN_API_INPUT_COORDINATES_H_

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

}  // namespace covplan

#endif  // COVPLAN_API_INPUT_COORDINATES_H_
