// The conformal map tau : W -> Xi of a region with one obstacle onto the round annulus
// Xi = { e^(-2 pi L*) <= |w| <= 1 }, built on a triangle mesh as in Feng & Zhai, "Design of
// Conformal Mapping": tau = varpi o iota o theta*.
//   theta*  rectangular conformal map of the mesh cut along a shortest path from the obstacle to
//           the outer boundary onto a fundamental domain of the strip [0, L*] x R of period 1:
//           x = L* u with u the discrete harmonic measure (0 on the obstacle, 1 outside), y the
//           discrete conjugate (Neumann on both boundaries, unit jump across the cut). These are
//           the Linear Beltrami Solver's equations for mu = 0 with the periodic condition across
//           the cut: a cut vertex and its copy get the same x and y differing by exactly 1, so the
//           two sides of the cut are the curves y = c(x) and y = c(x) + 1 (straight only when the
//           cut is a gradient line of u) and iota glues them exactly.
//   iota    w = exp(2 pi (z - L*)), rolling the rectangle into the annulus.
//   varpi   quasi-conformal correction LBS(mu of (iota o theta*)^-1) on the annulus image with the
//           boundary circles held; pulled back to the source mesh this is the cotangent Laplace
//           equation for the Cartesian image coordinates, so it reuses the harmonic factorisation.
// L* is the geometric mean of the certified bracket 1/E1 <= L* <= E2 from the two energies.
//
//   absl::StatusOr<AnnulusMap> map = BuildAnnulusMap(region, {});
//   absl::StatusOr<Eigen::MatrixX2d> w = map->ToAnnulus(world_points);
#ifndef COVPLAN_CONFORMAL_ANNULUS_MAP_H_
#define COVPLAN_CONFORMAL_ANNULUS_MAP_H_

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/conformal/beltrami.h"
#include "covplan/geometry/region.h"
#include "covplan/geometry/similarity.h"
#include "covplan/mesh/mesher.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

struct MapOptions {
  MeshOptions mesh;  // used when building from a Region
  // Called between stages with the stage name and the fraction of the build done; returning
  // false cancels the build (Build returns CANCELLED).
  std::function<bool(std::string_view stage, double fraction)> progress;
};

struct ModulusEstimate {
  double value = 0;  // L* used by the map: sqrt(lower * upper)
  double lower = 0;  // 1 / E1, E1 the energy of the discrete harmonic measure
  double upper = 0;  // E2, the energy of the discrete conjugate problem
};

struct MapStats {
  ModulusEstimate modulus;
  DistortionStats distortion;         // of the final map tau
  DistortionStats before_correction;  // of iota o theta*, before varpi
  int vertices = 0;
  int triangles = 0;
  int split_triangles = 0;  // boundary ears split before mapping
  int cut_length = 0;       // edges on the cut path
  std::vector<std::pair<std::string, double>> stages;  // seconds per stage, in order
  double seconds = 0;                                  // wall time of the whole build
};

class AnnulusMap {
 public:
  // Meshes `region` (in its canonical frame) and maps it.
  static absl::StatusOr<AnnulusMap> Build(const Region& region, const MapOptions& options);
  // Maps a given mesh of annulus topology as it is (world coordinates, metres).
  static absl::StatusOr<AnnulusMap> Build(const TriMesh& mesh, const MapOptions& options);

  AnnulusMap(AnnulusMap&&) noexcept;
  AnnulusMap& operator=(AnnulusMap&&) noexcept;
  ~AnnulusMap();

  // points  #P x 2 world positions, metres -> #P x 2 annulus positions (outer radius 1).
  // InvalidArgument naming the first point outside the region.
  absl::StatusOr<Eigen::MatrixX2d> ToAnnulus(const Eigen::MatrixX2d& points) const;
  // points  #P x 2 annulus positions -> #P x 2 world positions. InvalidArgument naming the first
  // point outside the annulus.
  absl::StatusOr<Eigen::MatrixX2d> ToWorld(const Eigen::MatrixX2d& points) const;

  double modulus() const;
  double inner_radius() const;  // e^(-2 pi L*)
  const MapStats& stats() const;
  // The mesh the map is built on (after ear splitting), world coordinates.
  TriMesh WorldMesh() const;
  // #V x 2 annulus image of every mesh vertex.
  const Eigen::MatrixX2d& AnnulusVertices() const;
  // The mesh in the annulus: the same faces on the annulus vertices.
  TriMesh AnnulusMesh() const;
  // Rectangle coordinates theta* per face corner (#F x 6: x0 y0 x1 y1 x2 y2), continuous on each
  // face; corners on the left of the cut get y - 1. The cut's obstacle end is at (0, 0) and (0, 1).
  Eigen::MatrixXd RectangleCorners() const;
  // Whether the harmonic factorisation is held (true after Build, false after Deserialize).
  bool has_factorization() const;

  // Versioned binary form (magic, version, payload, checksum); factorisations are not stored.
  std::string Serialize() const;
  static absl::StatusOr<AnnulusMap> Deserialize(std::string_view bytes);
  absl::Status Save(const std::string& path) const;
  static absl::StatusOr<AnnulusMap> Load(const std::string& path);

  // Internal: what the map holds, and the builder's way to wrap it.
  struct State;
  static AnnulusMap FromState(std::unique_ptr<State> state);

 private:
  explicit AnnulusMap(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// One-off convenience: AnnulusMap::Build(region, options).
absl::StatusOr<AnnulusMap> BuildAnnulusMap(const Region& region, const MapOptions& options = {});

}  // namespace covplan

#endif  // COVPLAN_CONFORMAL_ANNULUS_MAP_H_
