// The conformal map tau : W -> Xi of a region onto the round annulus
// Xi = { e^(-2 pi L*) <= |w| <= 1 }, built on a triangle mesh as in Feng & Zhai, "Design of
// Conformal Mapping": tau = varpi o iota o theta*. A region with further obstacles maps onto Xi
// minus one concentric circular slit per further obstacle (Slit): u is then 0 on the centre
// obstacle, 1 on the fence and a floating constant on each further obstacle (one unknown each, of
// zero net flux), y is single-valued around them, and varpi holds each slit on its arc as well.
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
// Narrow parts (deep bays of the fence or the obstacle: driveways, courtyards, sharp corners) that
// tau would crowd past what double precision separates are cut off at a mouth and swept lengthwise
// instead (NarrowPart); the conformal chart covers the rest.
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

// A narrow part of the region: a bay of the fence or of the obstacle (a driveway, a courtyard, a
// sharp corner) where tau's scale factor falls below kNarrowScale of the region's, so deep that the
// conformal image would crowd it toward one point past what double precision separates (a bay of
// depth D and width W is compressed by about exp(-pi D / W)). The map cuts it off along a mouth (a
// path of mesh edges across it), maps the rest conformally, and sweeps the part lengthwise: a
// harmonic coordinate s in [0, 1] on it (0 and 1 at the mouth's two ends; along its boundary by
// arclength, along the mouth by the mouth's image angle) sends each point of the part to the point
// of the mouth's arc of Xi at angle angle_start + s (angle_end - angle_start). So a ray of Xi that
// meets the arc continues into the part along the level curve of s, and the part's work falls to
// the sector at its mouth, split lengthwise between sectors when a bar crosses the mouth.
struct NarrowPart {
  int ring = 2;            // BoundaryLabel of the ring it opens from: 2 the fence, 1 the obstacle
  double angle_start = 0;  // the mouth's arc on that circle of Xi, unwrapped radians (s = 0)
  double angle_end = 0;    // s = 1; |angle_end - angle_start| < pi, either sign
  Eigen::Vector2d location = Eigen::Vector2d::Zero();  // the middle of its mouth, world metres
  double width = 0;  // across the passage at its mouth (each end of the mouth to the wall at the other), metres
  double depth = 0;  // longest shortest path inside the part from its mouth, metres
  int triangles = 0;
};

// A further obstacle's image in a region with several: the arc of the circle |w| = radius from
// angle_from to angle_to (radians, angle_from < angle_to < angle_from + 2 pi; the map's angle, 0 at
// the cut's obstacle end, so a slit across the cut's angle may start below 0 or end past 2 pi),
// traced on both sides: a slit of no area. A ray of Xi that
// meets it continues in the world on the obstacle's other side.
struct Slit {
  int obstacle = 1;  // 1 + its index in Region::other_holes (0 is the centre obstacle)
  double radius = 0;
  double angle_from = 0, angle_to = 0;
  // A certified bracket of the exact map's radius (radius_lower <= r_k <= radius_upper), from the
  // same solves and two more per obstacle (the potential of a unit charge on it and a conjugate
  // field with a unit jump round it; annulus_map.cc BracketSlitRadius); (0, 1) where its own cut
  // could not be laid.
  double radius_lower = 0, radius_upper = 1;
};

// Scale factor of tau, relative to the region's (outer perimeter / 2 pi), below which a triangle
// is crowded and the bay it lies in becomes a narrow part.
inline constexpr double kNarrowScale = 1e-6;

struct MapStats {
  ModulusEstimate modulus;
  DistortionStats distortion;         // of the final map tau
  DistortionStats before_correction;  // of iota o theta*, before varpi
  int vertices = 0;
  int triangles = 0;
  int split_triangles = 0;                             // boundary ears split before mapping
  int cut_length = 0;                                  // edges on the cut path
  int narrow_parts = 0;                                // cut off and swept (AnnulusMap::narrow_parts)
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

  // points  #P x 2 world positions, metres -> #P x 2 annulus positions (outer radius 1); a point
  // of a narrow part goes to its sweep coordinate's point of the mouth's arc. InvalidArgument
  // naming the first point outside the region.
  absl::StatusOr<Eigen::MatrixX2d> ToAnnulus(const Eigen::MatrixX2d& points) const;
  // points  #P x 2 annulus positions -> #P x 2 world positions, in the conformal chart (never in a
  // narrow part). InvalidArgument naming the first point outside the annulus.
  // A point of a slit, or within a chord's sagitta of it, is the image of both sides of its
  // obstacle (a rack's left side and its bottom, say: the boundary's edges are chords that dip
  // across the slit's circle), and ToWorld gives either; ToWorldNear picks.
  absl::StatusOr<Eigen::MatrixX2d> ToWorld(const Eigen::MatrixX2d& points) const;
  // w  an annulus position -> its world position, metres: where w has a preimage on each side of
  // an obstacle, the one nearest `near` (world metres; a robot's last known position), so that
  // ToWorldNear(ToAnnulus(p), p) is p. Errors as ToWorld's.
  absl::StatusOr<Eigen::Vector2d> ToWorldNear(const Eigen::Vector2d& w, const Eigen::Vector2d& near) const;

  double modulus() const;
  double inner_radius() const;  // e^(-2 pi L*)
  const MapStats& stats() const;
  // The mesh the map is built on (after ear splitting), world coordinates. Faces 0 .. main_faces()
  // - 1 form the conformal chart; the others belong to narrow parts.
  TriMesh WorldMesh() const;
  // #V x 2 annulus image of every mesh vertex (a narrow part's vertices lie on its mouth's arc).
  const Eigen::MatrixX2d& AnnulusVertices() const;
  // The mesh in the annulus: the same faces on the annulus vertices (a narrow part's faces are
  // slivers along its mouth's arc).
  TriMesh AnnulusMesh() const;
  int main_faces() const;
  const std::vector<NarrowPart>& narrow_parts() const;
  // One per further obstacle, each naming its place in Region::other_holes (empty for one
  // obstacle); slit k is the image of the vertices labelled SlitLabel(k).
  const std::vector<Slit>& slits() const;
  // #V BoundaryLabel of each mesh vertex (kInterior, kInner, kOuter or SlitLabel(k)).
  const std::vector<int>& BoundaryLabels() const;
  // The narrow part face f belongs to, or -1 for the conformal chart.
  int FacePart(int f) const;
  // #V sweep coordinate s of the vertices of narrow parts (their mouths included), NaN elsewhere.
  const Eigen::VectorXd& SweepCoordinates() const;
  // Rectangle coordinates theta* per face corner (#F x 6: x0 y0 x1 y1 x2 y2), continuous on each
  // face; corners on the left of the cut get y - 1. The cut's obstacle end is at (0, 0) and (0, 1).
  // A narrow part's face has its mouth's x (0 or L*) and image angles / 2 pi.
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
