// Coverage plans: the method of Feng & Zhai end to end on a mapped region, and the baselines of
// the paper's case study, all with the same outputs in world coordinates.
//   sectorial      equitable sectors in Xi, agents to geodesic centroids (length metric), the
//                  K* rotation search of Algorithm 2; the default.
//   sectorial-cbf  the same partition, Euclidean metric in Xi with a control barrier function
//                  keeping agents off the inner circle.
//   voronoi-mapped Lloyd on the Euclidean Voronoi partition of Xi, mapped back.
//   voronoi        Lloyd on the Euclidean Voronoi partition of the real region, no map; agents
//                  may be driven into the obstacle (reported as collisions).
// A CoverageModel holds what every plan on one (map, density) pair shares (pushed-forward mass,
// shortest-path tables, visibility caches), so a server builds it once and plans many times.
//
//   absl::StatusOr<CoverageModel> model = CoverageModel::Create(map, region, density);
//   absl::StatusOr<CoveragePlan> plan = PlanCoverage(*model, options);
#ifndef COVPLAN_COVERAGE_PLANNER_H_
#define COVPLAN_COVERAGE_PLANNER_H_

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/pushed_mass.h"
#include "covplan/density/density.h"
#include "covplan/geometry/polygon_paths.h"
#include "covplan/geometry/region.h"

namespace covplan {

enum class Strategy { kSectorial, kSectorialCbf, kVoronoiMapped, kVoronoi };

const char* StrategyName(Strategy strategy);
// InvalidArgument "strategy: ..." for an unknown name.
absl::StatusOr<Strategy> ParseStrategy(std::string_view name);

inline constexpr double kDefaultDt = 0.05;

struct PlanOptions {
  Strategy strategy = Strategy::kSectorial;
  int agents = 4;       // N, 1 to 1024
  int k_star = 30;      // rotations tried by Algorithm 2
  double t_eps = 10;    // time units per rotation
  double k_psi = 0.03;  // bar gain
  double k_p = 0.1;     // agent gain
  // Explicit Euler step, time units; 0 picks kDefaultDt, or half the stability limit where a
  // concentrated density needs less. The plan reports the step it used.
  double dt = 0;
  // N x 2 initial world positions, metres. Without: a depot of agents in a short row about the
  // annulus angle 0 at the geometric mid radius, mapped to the world.
  std::optional<Eigen::MatrixX2d> start;
  // Convergence: workload imbalance (max - min) / mean and the largest agent speed (annulus radii,
  // or for `voronoi` half bounding diagonals, per time unit) both under these.
  double imbalance_tolerance = 1e-7;
  double speed_tolerance = 1e-5;
  // Longest run of the final dynamics; 0 means k_star * t_eps.
  double max_time = 0;
  double barrier_rate = 1.0;  // sectorial-cbf's alpha
  // Told the stage ("search", "final run", "lloyd") and the fraction of the plan done, now and
  // then; null: silent.
  std::function<void(std::string_view stage, double fraction)> progress;
};

struct PlanBar {
  double angle = 0;           // in Xi, radians in [0, 2 pi)
  int agent = 0;              // the agent whose sector starts here (counter-clockwise)
  Eigen::MatrixX2d polyline;  // world preimage of the ray, obstacle to outer boundary
};

struct SearchRecord {
  int k = 0;               // 1-based rotation
  double angle = 0;        // where the pinned bar was held
  double cost_world = 0;   // J' / total mass at the end of the rotation, m^2
  double cost_mapped = 0;  // J / total mass in Xi
  double imbalance = 0;
};

struct CoveragePlan {
  Strategy strategy = Strategy::kSectorial;
  int agents = 0;
  double total_mass = 0;        // integral of the density over the region
  Eigen::VectorXd workloads;    // per agent, real units, sum = total_mass
  double imbalance = 0;         // (max - min) / mean
  double cost_world = 0;        // J' / total mass: mean squared shortest-path distance, m^2
  std::optional<double> cost_mapped;  // J / total mass in Xi (length metric); none if an agent is off the region
  std::vector<PlanBar> bars;    // sectorial strategies: bar i starts agent i's sector
  Eigen::MatrixX2d centroids;   // N x 2 world, what each agent is driven to
  Eigen::MatrixX2d positions;   // N x 2 world, final
  std::vector<Eigen::MatrixX2d> paths;  // per agent, world polylines from the start
  Eigen::VectorXd path_lengths;         // metres, measured over every step
  int collisions = 0;           // agents that left the region or entered the obstacle
  std::optional<double> converged_at;   // time of the final run when the tolerances were met
  std::optional<int> k_best;            // 1-based rotation chosen by Algorithm 2
  std::vector<SearchRecord> search;     // one per rotation
  double dt = 0;
  int steps = 0;                // Euler steps taken in all (search and final run)
  double seconds = 0;           // wall time of PlanCoverage
};

class CoverageModel {
 public:
  // map     the region's annulus map (shared: a cache may hold it too)
  // domain  the region's polygon (the world geodesic runs around its corners)
  static absl::StatusOr<CoverageModel> Create(std::shared_ptr<const AnnulusMap> map, const Region& domain,
                                              const Density& density, const PushedMassOptions& options = {});
  // The domain taken from the map's mesh boundary (for maps of mesh files).
  static absl::StatusOr<CoverageModel> Create(std::shared_ptr<const AnnulusMap> map, const Density& density,
                                              const PushedMassOptions& options = {});

  CoverageModel(CoverageModel&&) noexcept;
  CoverageModel& operator=(CoverageModel&&) noexcept;
  ~CoverageModel();

  const AnnulusMap& map() const;
  const PushedMass& mass() const;
  const PolygonPaths& paths() const;
  const Region& domain() const;
  // World preimage of the ray at annulus angle `angle`, inner to outer boundary: the polyline
  // through the ray's crossings with the mesh edges (exact for the piecewise-linear map).
  Eigen::MatrixX2d BarPolyline(double angle) const;

  struct State;

 private:
  explicit CoverageModel(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
  friend absl::StatusOr<CoveragePlan> PlanCoverage(const CoverageModel&, const PlanOptions&);
};

// Pieces of PlanCoverage that a live session (LiveCoverage) shares.
// The explicit Euler step for `options` on `mass`: options.dt, or the automatic one (see dt).
// InvalidArgument "dt: ..." when a given dt is above the stability limit.
absl::StatusOr<double> ResolveTimeStep(const PlanOptions& options, const PushedMass& mass);
// Where agents without a start position begin: n annulus positions in a short row about the angle
// 0 at the geometric mid radius sqrt(inner_radius).
Eigen::MatrixX2d DepotPositions(double inner_radius, int n);
// Agents in order of annulus angle, and bars half-way between neighbours: agent i's sector is
// the one after bar i.
struct SectorStart {
  std::vector<int> order;  // sorted position -> user index
  std::vector<double> bars;
  Eigen::MatrixX2d agents;  // N x 2 annulus positions in sorted order
};
SectorStart SortAgents(const Eigen::MatrixX2d& annulus);

// Bad options give InvalidArgument naming the field ("agents", "dt", "start[2]", ...).
absl::StatusOr<CoveragePlan> PlanCoverage(const CoverageModel& model, const PlanOptions& options);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PLANNER_H_
