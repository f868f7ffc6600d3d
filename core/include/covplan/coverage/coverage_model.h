// What every coverage plan and live session on one (map, density) pair shares, built once: the
// density's mass elements and their push-forward into Xi (PushedMass), exact shortest paths in the
// site (PolygonPaths) with each quadrature cell's visible corners, and the preimages of rays and
// segments of Xi (bars and agents' paths, through narrow parts too).
//
//   absl::StatusOr<CoverageModel> model = CoverageModel::Create(map, region, density);
//   std::vector<Eigen::MatrixX2d> bar = model->BarPieces(angle);
#ifndef COVPLAN_COVERAGE_COVERAGE_MODEL_H_
#define COVPLAN_COVERAGE_COVERAGE_MODEL_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/pushed_mass.h"
#include "covplan/density/density.h"
#include "covplan/density/mass_elements.h"
#include "covplan/geometry/polygon_paths.h"
#include "covplan/geometry/region.h"

namespace covplan {

struct CoverageModelOptions {
  MassElementOptions elements;
  PushedMassOptions mass;
};

class CoverageModel {
 public:
  // map     the region's annulus map (shared: a cache may hold it too)
  // domain  the region's polygon (the world geodesic runs around its corners and every obstacle)
  // InvalidArgument "density: ..." for a density with no finite positive mass on the region, and
  // "region: ..." naming the place when the map folds triangles there.
  static absl::StatusOr<CoverageModel> Create(std::shared_ptr<const AnnulusMap> map, const Region& domain,
                                              const Density& density, const CoverageModelOptions& options = {});
  // The domain taken from the map's mesh boundary (for maps of mesh files).
  static absl::StatusOr<CoverageModel> Create(std::shared_ptr<const AnnulusMap> map, const Density& density,
                                              const CoverageModelOptions& options = {});

  CoverageModel(CoverageModel&&) noexcept;
  CoverageModel& operator=(CoverageModel&&) noexcept;
  ~CoverageModel();

  const AnnulusMap& map() const;
  const PushedMass& mass() const;
  const PolygonPaths& paths() const;
  const Region& domain() const;
  double diagonal() const;  // of the domain's bounding box, metres

  // World preimage of the ray at annulus angle `angle`, centre obstacle to fence: exact for the
  // piecewise-linear map, through a narrow part along its sweep's level line. One polyline per
  // piece between boundaries: a ray that meets a slit goes on from the obstacle's other side.
  std::vector<Eigen::MatrixX2d> BarPieces(double angle) const;
  // The world preimage of the geodesic of Xi from a to b (segments through the chart's edges, an
  // arc of the inner circle along the obstacle's boundary), without tau^-1(a): a path in the site.
  // Where the geodesic crosses a slit the path goes round that obstacle (the site's shortest way
  // between the slit's two sides) and *crossed_slit, when given, is set.
  std::vector<Eigen::Vector2d> GeodesicPreimage(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                                bool* crossed_slit = nullptr) const;
  // The shortest-path query of quadrature cell `cell` (PushedMass::cells) at its world centre.
  const PolygonPaths::Query& CellQuery(int cell) const;
  // The same for bin summary `bin` (PushedMass::bin_summaries), the coarse quadrature's nodes.
  const PolygonPaths::Query& BinQuery(int bin) const;

 private:
  struct State;
  explicit CoverageModel(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_COVERAGE_MODEL_H_
