// Coverage plans: the method of Feng & Zhai end to end on a mapped region, and the baselines of
// the paper's case study, all with the same outputs in world coordinates.
//   sectorial      equitable sectors in Xi, agents to geodesic centroids (length metric), the
//                  rotation search of Algorithm 2; the default.
//   sectorial-cbf  the same partition, Euclidean metric in Xi with a control barrier function
//                  keeping agents off the inner circle.
//   voronoi-mapped Lloyd on the Euclidean Voronoi partition of Xi, mapped back.
//   voronoi        Lloyd on the Euclidean Voronoi partition of the real region, no map; agents
//                  may be driven into the obstacle (reported as collisions).
// The sectorial search is either computed (the default: the balanced partitions are one family,
// each computed exactly; K* of them sampled, the best refined) or the paper's literal procedure
// (the bar dynamics run for T_eps per rotation). Where each agent is sent (Placement):
//   world    the default: the minimiser over its own sector, in the site, of the sector's world
//            cost (WorldCost's terms: shortest paths in the free space, the real density), so the
//            search compares partitions by the cost their agents really reach; the fleet drives
//            there along shortest paths in the site (computed search only).
//   annulus  the paper's: the geodesic centroid in Xi (the minimiser of J_i under the annulus
//            length metric), mapped back; the fleet follows the paper's control law in Xi. The
//            literal search and sectorial-cbf always place in the annulus.
// Every run moves agents at a world speed of at most max_speed. A plan has converged when the
// workloads are balanced and every agent stands within arrival_tolerance metres of its target.
//
//   absl::StatusOr<CoverageModel> model = CoverageModel::Create(map, region, density);
//   absl::StatusOr<CoveragePlan> plan = PlanCoverage(*model, options);
#ifndef COVPLAN_COVERAGE_PLANNER_H_
#define COVPLAN_COVERAGE_PLANNER_H_

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/coverage/coverage_model.h"

namespace covplan {

enum class Strategy { kSectorial, kSectorialCbf, kVoronoiMapped, kVoronoi };
enum class SearchMode {
  kComputed,  // balanced partitions computed, K* samples of the family then a 1-D refinement
  kLiteral,   // the paper's Algorithm 2: the dynamics for T_eps per rotation
};
enum class Placement {
  kWorld,    // each agent at the world minimiser of its sector's world cost
  kAnnulus,  // the paper's: the geodesic centroid in Xi, mapped back
};

const char* StrategyName(Strategy strategy);
// InvalidArgument "strategy: ..." for an unknown name.
absl::StatusOr<Strategy> ParseStrategy(std::string_view name);
const char* SearchModeName(SearchMode mode);
// InvalidArgument "search: ..." for an unknown name.
absl::StatusOr<SearchMode> ParseSearchMode(std::string_view name);
const char* PlacementName(Placement placement);
// InvalidArgument "placement: ..." for an unknown name.
absl::StatusOr<Placement> ParsePlacement(std::string_view name);

inline constexpr double kDefaultDt = 0.05;

struct PlanOptions {
  Strategy strategy = Strategy::kSectorial;
  SearchMode search = SearchMode::kComputed;
  Placement placement = Placement::kWorld;  // with the computed search; see the header comment
  int agents = 4;                           // N, 1 to 1024
  int k_star = 30;                          // samples (computed) or rotations (literal) of the search
  double t_eps = 10;                        // literal: time units per rotation
  double k_psi = 0.03;                      // bar gain
  double k_p = 0.1;                         // agent gain
  // Step of the dynamics, time units; 0 picks kDefaultDt. The steps are implicit, so any step
  // is stable; smaller ones follow the continuous dynamics more closely.
  double dt = 0;
  // N x 2 initial world positions, metres. Without: a depot of agents in a short row about the
  // annulus angle 0 at the geometric mid radius, mapped to the world.
  std::optional<Eigen::MatrixX2d> start;
  // Convergence: workload imbalance (max - min) / mean under imbalance_tolerance and every agent
  // within arrival_tolerance metres of its target in the site (the Voronoi baselines, whose
  // targets move with the cells: and the largest agent speed, annulus radii or for `voronoi` half
  // bounding diagonals per time unit, under speed_tolerance).
  double imbalance_tolerance = 1e-7;
  double arrival_tolerance = 0.01;  // metres, > 0
  double speed_tolerance = 1e-5;
  // Sectorial plans: no two targets closer than 2 x robot_radius + separation metres (the robot's
  // radius is the one the free space was shrunk by; the caller states it).
  double robot_radius = 0;
  double separation = 0.1;
  // Longest run of the fleet from its start; 0 means k_star * t_eps.
  double max_time = 0;
  double barrier_rate = 1.0;  // sectorial-cbf's alpha
  // Fastest an agent moves in the world, metres per time unit (a robot's top speed); 0: no limit.
  double max_speed = 2.0;
  // Told the stage ("search", "final run", "lloyd") and the fraction of the plan done, now and
  // then (at least every 200 steps of the dynamics); returning false cancels the plan
  // (PlanCoverage returns CANCELLED). Null: silent, never cancelled.
  std::function<bool(std::string_view stage, double fraction)> progress;
};

struct PlanBar {
  double angle = 0;  // in Xi, radians in [0, 2 pi)
  int agent = 0;     // the agent whose sector starts here (counter-clockwise)
  // World preimage of the ray, centre obstacle to fence: one polyline per piece between
  // boundaries (a bar that meets a further obstacle goes on from its other side).
  std::vector<Eigen::MatrixX2d> pieces;
};

struct SearchRecord {
  int k = 0;               // 1-based: samples 1..K*, then the refinement's evaluations
  double angle = 0;        // the first bar's angle (computed) or where the pinned bar was held
  double cost_world = 0;   // J' / total mass, m^2
  double cost_mapped = 0;  // J / total mass in Xi
  double imbalance = 0;
};

struct CoveragePlan {
  Strategy strategy = Strategy::kSectorial;
  SearchMode search_mode = SearchMode::kComputed;
  Placement placement = Placement::kWorld;  // the one used (annulus for literal and sectorial-cbf)
  int agents = 0;
  double total_mass = 0;      // integral of the density over the region
  double mass_error = 0;      // bound on the relative error of the workloads (MassElements)
  Eigen::VectorXd workloads;  // per agent, real units, sum = total_mass
  double imbalance = 0;       // (max - min) / mean
  bool balanced = false;      // imbalance <= imbalance_tolerance
  // J' / total mass: the mean squared shortest-path distance of the plan's partition with every
  // agent at its target (centroids), m^2.
  double cost_world = 0;
  std::optional<double> cost_mapped;    // J / total mass in Xi (length metric); none if an agent is off the region
  std::vector<PlanBar> bars;            // sectorial strategies: bar i starts agent i's sector
  Eigen::MatrixX2d centroids;           // N x 2 world, what each agent is driven to (its target)
  Eigen::MatrixX2d positions;           // N x 2 world, final
  std::vector<Eigen::MatrixX2d> paths;  // per agent, world polylines from the start
  Eigen::VectorXd path_lengths;         // metres, along the paths
  int collisions = 0;                   // agents whose path left the region or crossed the obstacle
  std::optional<double> converged_at;   // time of the final run when the tolerances were met
  // The largest world distance from an agent's final position to its target, metres (along the
  // shortest path in the site).
  double max_target_distance = 0;
  int separated_targets = 0;  // targets moved apart to keep the separation
  int crowded_targets = 0;    // targets for which no point clear of the others was found
  // The smallest distance between two agents at any step of the final run, metres (0 for one
  // agent), and the steps after which two were closer than 2 x robot_radius + separation and
  // nearer than before (world placement keeps them apart: 0 unless two met head-on and waited
  // WorldApproach's patience out; the annulus placement and the baselines do not try).
  double closest_approach = 0;
  int close_approaches = 0;
  // World placement: times a robot held by one parked on its target traded targets with it (the
  // sector then goes with the robot that reached its target).
  int target_trades = 0;
  std::optional<int> k_best;  // 1-based record the search chose
  std::vector<SearchRecord> search;
  double dt = 0;
  int steps = 0;              // steps of the dynamics in all (search and final run)
  double search_seconds = 0;  // wall time of the sectorial search (the partition's choice)
  double seconds = 0;         // wall time of PlanCoverage (search and the fleet's run)
};

// The step for `options`: options.dt or kDefaultDt. InvalidArgument "dt: ..." when the run would
// take more than 2e7 steps.
absl::StatusOr<double> ResolveTimeStep(const PlanOptions& options);

// Bad options give InvalidArgument naming the field ("agents", "dt", "start[2]", ...).
absl::StatusOr<CoveragePlan> PlanCoverage(const CoverageModel& model, const PlanOptions& options);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PLANNER_H_
