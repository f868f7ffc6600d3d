// libFuzzer target: a density upload's body (the file format, a DensitySpec, or a
// CreateDensityRequest in the API's JSON), then the density itself when it is accepted.
#include <cstddef>
#include <cstdint>
#include <string>

#include "covplan/api/convert.h"
#include "covplan/density/density.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  absl::StatusOr<covplan::DensityModel> model = covplan::ReadDensityJson(text);
  if (model.ok()) {
    absl::StatusOr<covplan::Density> density = covplan::Density::Create(*model);
    if (density.ok()) (void)density->Evaluate(Eigen::Vector2d(1.5, -2.5));
  }
  return 0;
}
