#include "map_command.h"

#include <algorithm>
#include <cstdio>
#include <vector>

#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/api/convert.h"
#include "covplan/mesh/mesh_io.h"
#include "progress.h"
#include "region_input.h"

namespace covplan {
namespace {

void PrintMapSummary(std::ostream& out, const std::string& input, const AnnulusMap& map) {
  const MapStats& s = map.stats();
  char line[256];
  out << "region      " << input << "\n";
  std::snprintf(line, sizeof line, "mesh        %d vertices, %d triangles (%d boundary ears split)\n", s.vertices,
                s.triangles, s.split_triangles);
  out << line;
  std::snprintf(line, sizeof line, "modulus     L* = %.10g   bracket [%.10g, %.10g]\n", s.modulus.value,
                s.modulus.lower, s.modulus.upper);
  out << line;
  std::snprintf(line, sizeof line, "annulus     inner radius %.6g, outer radius 1\n", map.inner_radius());
  out << line;
  std::snprintf(line, sizeof line, "distortion  |mu| mean %.3g, p95 %.3g, max %.3g; flipped triangles %d\n",
                s.distortion.mean, s.distortion.p95, s.distortion.max, s.distortion.flipped);
  out << line;
  for (const NarrowPart& p : map.narrow_parts()) {
    std::snprintf(line, sizeof line,
                  "narrow part of the %s at (%.2f, %.2f): %.2f m wide, %.2f m deep, swept lengthwise\n",
                  p.ring == kOuter ? "fence" : "obstacle", p.location.x(), p.location.y(), p.width, p.depth);
    out << line;
  }
  std::vector<Slit> slits = map.slits();
  std::sort(slits.begin(), slits.end(), [](const Slit& a, const Slit& b) { return a.obstacle < b.obstacle; });
  for (const Slit& slit : slits) {
    std::snprintf(line, sizeof line, "obstacle %-3d slit at radius %.8g, angles %.6f to %.6f rad\n", slit.obstacle,
                  slit.radius, slit.angle_from, slit.angle_to);
    out << line;
  }
  std::snprintf(line, sizeof line, "time        %.3f s:", s.seconds);
  out << line;
  for (const auto& [name, seconds] : s.stages) {
    std::snprintf(line, sizeof line, " %s %.3f", name.c_str(), seconds);
    out << line;
  }
  out << "\n";
}

}  // namespace

int RunMap(const MapArgs& args, std::ostream& out, std::ostream& err) {
  absl::StatusOr<RegionInput> input = ReadRegionInput(args.region);
  if (!input.ok()) return Fail(err, input.status());
  MapOptions options;
  options.mesh.target_vertices = args.vertices;
  ProgressBar bar(err, args.quiet);
  options.progress = [&bar](std::string_view stage, double fraction) {
    bar.Update(stage, fraction);
    return true;
  };
  absl::StatusOr<AnnulusMap> map = MapRegionInput(*input, options);
  bar.Finish();
  if (!map.ok()) return Fail(err, map.status());
  if (!args.export_mesh.empty()) {
    const std::string off = FormatOff(map->WorldMesh(), "covplan mesh of " + args.region);
    if (absl::Status s = WriteFile(args.export_mesh, off); !s.ok()) return Fail(err, s);
  }
  if (!args.export_map.empty()) {
    const std::string comment =
        absl::StrCat("covplan annulus map of ", args.region, "\nvertices are tau(mesh vertices); modulus ",
                     map->modulus(), ", inner radius ", map->inner_radius());
    if (absl::Status s = WriteFile(args.export_map, FormatOff(map->AnnulusMesh(), comment)); !s.ok()) {
      return Fail(err, s);
    }
  }
  if (!args.save_map.empty()) {
    if (absl::Status s = map->Save(args.save_map); !s.ok()) return Fail(err, s);
  }
  if (args.json) {
    out << MessageToJson(MapSummaryToProto("", args.vertices, *map)) << "\n";  // as the server's
  } else {
    PrintMapSummary(out, args.region, *map);
  }
  return kExitOk;
}

}  // namespace covplan
