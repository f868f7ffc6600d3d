#include "covplan/api/convert.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include <google/protobuf/util/json_util.h>
#include <openssl/sha.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/geometry/geojson.h"

namespace covplan {

std::string Sha256Hex16(const std::string& text) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest);
  char hex[17];
  for (size_t i = 0; i < 8; ++i) std::snprintf(hex + 2 * i, 3, "%02x", digest[i]);
  return std::string(hex, 16);
}

std::string MessageToJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

absl::StatusOr<DensityModel> ReadDensityJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || j.contains("type")) return ParseDensityJson(text);  // the file format (and its errors)
  google::protobuf::util::JsonParseOptions options;
  if (j.contains("density")) {
    v1::CreateDensityRequest request;
    auto status = google::protobuf::util::JsonStringToMessage(text, &request, options);
    if (!status.ok()) return absl::InvalidArgumentError(absl::StrCat("density: ", std::string(status.message())));
    return DensityFromProto(request.density());
  }
  v1::DensitySpec spec;
  auto status = google::protobuf::util::JsonStringToMessage(text, &spec, options);
  if (!status.ok()) return absl::InvalidArgumentError(absl::StrCat("density: ", std::string(status.message())));
  if (spec.model_case() == v1::DensitySpec::MODEL_NOT_SET) {
    return absl::InvalidArgumentError("density: give uniform, gaussianMixture or raster (or a file with \"type\")");
  }
  return DensityFromProto(spec);
}

absl::Status CheckPageToken(const std::string& token, const std::string& prefix) {
  if (token.empty()) return absl::OkStatus();
  bool ok = token.size() == prefix.size() + 16 && token.compare(0, prefix.size(), prefix) == 0;
  for (size_t i = prefix.size(); ok && i < token.size(); ++i) {
    ok = std::isdigit(static_cast<unsigned char>(token[i])) || (token[i] >= 'a' && token[i] <= 'f');
  }
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("page_token: \"", token.substr(0, 64), "\" is not a token of this list (", prefix, "...)"));
}

namespace {

Ring StartAtLeast(const Ring& ring) {
  Eigen::Index first = 0;
  for (Eigen::Index i = 1; i < ring.rows(); ++i) {
    if (ring(i, 0) < ring(first, 0) || (ring(i, 0) == ring(first, 0) && ring(i, 1) < ring(first, 1))) first = i;
  }
  Ring out(ring.rows(), 2);
  for (Eigen::Index i = 0; i < ring.rows(); ++i) out.row(i) = ring.row((first + i) % ring.rows());
  return out;
}

template <typename T>
absl::Status Fixed(const google::protobuf::RepeatedField<T>& values, int n, const std::string& field,
                   const char* shape) {
  if (values.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be ", shape, ", got ", values.size(), " numbers"));
  }
  return absl::OkStatus();
}

}  // namespace

Region CanonicalRegion(const Region& region) {
  Region out = region;
  out.outer = StartAtLeast(region.outer);
  out.hole = StartAtLeast(region.hole);
  for (Ring& r : out.other_holes) r = StartAtLeast(r);
  return out;
}

void SetTimestamp(int64_t unix_ms, google::protobuf::Timestamp* out) {
  out->set_seconds(unix_ms / 1000);
  out->set_nanos(static_cast<int32_t>((unix_ms % 1000) * 1000000));
}

absl::StatusOr<DensityModel> DensityFromProto(const v1::DensitySpec& spec) {
  DensityModel model;
  switch (spec.model_case()) {
    case v1::DensitySpec::MODEL_NOT_SET:
    case v1::DensitySpec::kUniform:
      model = UniformDensity{};
      break;
    case v1::DensitySpec::kGaussianMixture: {
      GaussianMixtureDensity m;
      m.floor = spec.gaussian_mixture().floor();
      for (int i = 0; i < spec.gaussian_mixture().components_size(); ++i) {
        const v1::GaussianComponent& c = spec.gaussian_mixture().components(i);
        const std::string at = absl::StrCat("density.components[", i, "]");
        if (!c.has_mean()) return absl::InvalidArgumentError(at + ".mean: missing");
        if (absl::Status s = Fixed(c.covariance(), 4, at + ".covariance", "[a, b, b, c]"); !s.ok()) return s;
        GaussianComponent g;
        g.weight = c.weight();
        g.mean = {c.mean().x(), c.mean().y()};
        g.covariance << c.covariance(0), c.covariance(1), c.covariance(2), c.covariance(3);
        m.components.push_back(g);
      }
      model = m;
      break;
    }
    case v1::DensitySpec::kRaster: {
      const v1::Raster& r = spec.raster();
      if (absl::Status s = Fixed(r.bounds(), 4, "density.bounds", "[xmin, ymin, xmax, ymax]"); !s.ok()) return s;
      RasterDensity d;
      d.bounds << r.bounds(0), r.bounds(1), r.bounds(2), r.bounds(3);
      d.width = r.width();
      d.height = r.height();
      if (d.width < 2 || d.width > 100000)
        return absl::InvalidArgumentError(absl::StrCat("density.width: must be 2 to 100000, got ", d.width));
      if (d.height < 2 || d.height > 100000)
        return absl::InvalidArgumentError(absl::StrCat("density.height: must be 2 to 100000, got ", d.height));
      d.values.assign(r.values().begin(), r.values().end());
      model = std::move(d);
      break;
    }
  }
  if (absl::Status s = ValidateDensity(model); !s.ok()) return s;
  return model;
}

v1::DensitySpec DensityToProto(const DensityModel& model) {
  v1::DensitySpec spec;
  if (std::holds_alternative<UniformDensity>(model)) {
    spec.mutable_uniform();
  } else if (const auto* m = std::get_if<GaussianMixtureDensity>(&model)) {
    v1::GaussianMixture* out = spec.mutable_gaussian_mixture();
    out->set_floor(m->floor);
    for (const GaussianComponent& g : m->components) {
      v1::GaussianComponent* c = out->add_components();
      c->set_weight(g.weight);
      *c->mutable_mean() = ToPoint(g.mean);
      for (double v : {g.covariance(0, 0), g.covariance(0, 1), g.covariance(1, 0), g.covariance(1, 1)}) {
        c->add_covariance(v);
      }
    }
  } else {
    const auto& r = std::get<RasterDensity>(model);
    v1::Raster* out = spec.mutable_raster();
    for (int k = 0; k < 4; ++k) out->add_bounds(r.bounds[k]);
    out->set_width(r.width);
    out->set_height(r.height);
    out->mutable_values()->Add(r.values.begin(), r.values.end());
  }
  return spec;
}

std::string DensityId(const DensityModel& model) { return "dns_" + Sha256Hex16(DensityToJson(model)); }

absl::StatusOr<PlanOptions> PlanOptionsFromProto(const std::string& strategy, const v1::PlanParameters& p) {
  PlanOptions o;
  if (!strategy.empty()) {
    absl::StatusOr<Strategy> s = ParseStrategy(strategy);
    if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat("strategy: ", s.status().message()));
    o.strategy = *s;
  }
  if (p.has_k_star()) o.k_star = p.k_star();
  if (p.has_t_eps()) o.t_eps = p.t_eps();
  if (p.has_k_psi()) o.k_psi = p.k_psi();
  if (p.has_k_p()) o.k_p = p.k_p();
  if (p.has_dt()) o.dt = p.dt();
  if (p.has_max_time()) o.max_time = p.max_time();
  if (p.has_imbalance_tolerance()) o.imbalance_tolerance = p.imbalance_tolerance();
  if (p.has_speed_tolerance()) o.speed_tolerance = p.speed_tolerance();
  if (p.has_barrier_rate()) o.barrier_rate = p.barrier_rate();
  if (p.has_search()) {
    absl::StatusOr<SearchMode> m = ParseSearchMode(p.search());
    if (!m.ok()) return absl::InvalidArgumentError(absl::StrCat("parameters.", m.status().message()));
    o.search = *m;
  }
  if (p.has_max_speed()) o.max_speed = p.max_speed();
  if (p.has_placement()) {
    absl::StatusOr<Placement> m = ParsePlacement(p.placement());
    if (!m.ok()) return absl::InvalidArgumentError(absl::StrCat("parameters.", m.status().message()));
    o.placement = *m;
  }
  if (p.has_arrival_tolerance()) o.arrival_tolerance = p.arrival_tolerance();
  if (p.has_separation()) o.separation = p.separation();
  return o;
}

v1::Point ToPoint(const Eigen::Vector2d& p) {
  v1::Point out;
  out.set_x(p.x());
  out.set_y(p.y());
  return out;
}

Eigen::MatrixX2d FromPoints(const google::protobuf::RepeatedPtrField<v1::Point>& points) {
  Eigen::MatrixX2d out(points.size(), 2);
  for (int i = 0; i < points.size(); ++i) out.row(i) << points[i].x(), points[i].y();
  return out;
}

namespace {

void AddPoints(const Eigen::MatrixX2d& points, google::protobuf::RepeatedPtrField<v1::Point>* out) {
  out->Reserve(static_cast<int>(points.rows()));
  for (Eigen::Index i = 0; i < points.rows(); ++i) *out->Add() = ToPoint(points.row(i).transpose());
}

}  // namespace

v1::Plan PlanToProto(const CoveragePlan& plan) {
  v1::Plan out;
  out.set_strategy(StrategyName(plan.strategy));
  out.set_agents(plan.agents);
  out.set_total_mass(plan.total_mass);
  out.mutable_workloads()->Add(plan.workloads.data(), plan.workloads.data() + plan.workloads.size());
  out.set_imbalance(plan.imbalance);
  out.set_cost_world(plan.cost_world);
  if (plan.cost_mapped) out.set_cost_mapped(*plan.cost_mapped);
  for (const PlanBar& b : plan.bars) {
    v1::Bar* bar = out.add_bars();
    bar->set_angle(b.angle);
    bar->set_agent(b.agent);
    for (size_t k = 0; k < b.pieces.size(); ++k)
      AddPoints(b.pieces[k], k == 0 ? bar->mutable_polyline() : bar->add_more_pieces()->mutable_points());
  }
  AddPoints(plan.centroids, out.mutable_centroids());
  AddPoints(plan.positions, out.mutable_positions());
  for (const Eigen::MatrixX2d& path : plan.paths) AddPoints(path, out.add_paths()->mutable_points());
  out.mutable_path_lengths()->Add(plan.path_lengths.data(), plan.path_lengths.data() + plan.path_lengths.size());
  out.set_collisions(plan.collisions);
  if (plan.converged_at) out.set_converged_at(*plan.converged_at);
  if (plan.k_best) out.set_k_best(*plan.k_best);
  for (const SearchRecord& r : plan.search) {
    v1::SearchRecord* s = out.add_search();
    s->set_k(r.k);
    s->set_angle(r.angle);
    s->set_cost_world(r.cost_world);
    s->set_cost_mapped(r.cost_mapped);
    s->set_imbalance(r.imbalance);
  }
  out.set_dt(plan.dt);
  out.set_steps(plan.steps);
  out.set_seconds(plan.seconds);
  out.set_search_mode(SearchModeName(plan.search_mode));
  out.set_balanced(plan.balanced);
  out.set_mass_error(plan.mass_error);
  out.set_search_seconds(plan.search_seconds);
  if (plan.strategy == Strategy::kSectorial || plan.strategy == Strategy::kSectorialCbf) {
    out.set_placement(PlacementName(plan.placement));
  }
  out.set_max_target_distance(plan.max_target_distance);
  out.set_separated_targets(plan.separated_targets);
  out.set_crowded_targets(plan.crowded_targets);
  out.set_closest_approach(plan.closest_approach);
  out.set_close_approaches(plan.close_approaches);
  out.set_target_trades(plan.target_trades);
  return out;
}

CoveragePlan PlanFromProto(const v1::Plan& in) {
  CoveragePlan plan;
  plan.strategy = ParseStrategy(in.strategy()).value_or(Strategy::kSectorial);
  plan.agents = in.agents();
  plan.total_mass = in.total_mass();
  plan.workloads = Eigen::Map<const Eigen::VectorXd>(in.workloads().data(), in.workloads_size());
  plan.imbalance = in.imbalance();
  plan.cost_world = in.cost_world();
  if (in.has_cost_mapped()) plan.cost_mapped = in.cost_mapped();
  for (const v1::Bar& b : in.bars()) {
    PlanBar bar{b.angle(), b.agent(), {FromPoints(b.polyline())}};
    for (const v1::Polyline& piece : b.more_pieces()) bar.pieces.push_back(FromPoints(piece.points()));
    plan.bars.push_back(std::move(bar));
  }
  plan.centroids = FromPoints(in.centroids());
  plan.positions = FromPoints(in.positions());
  for (const v1::Polyline& path : in.paths()) plan.paths.push_back(FromPoints(path.points()));
  plan.path_lengths = Eigen::Map<const Eigen::VectorXd>(in.path_lengths().data(), in.path_lengths_size());
  plan.collisions = in.collisions();
  if (in.has_converged_at()) plan.converged_at = in.converged_at();
  if (in.has_k_best()) plan.k_best = in.k_best();
  for (const v1::SearchRecord& r : in.search()) {
    plan.search.push_back({r.k(), r.angle(), r.cost_world(), r.cost_mapped(), r.imbalance()});
  }
  plan.dt = in.dt();
  plan.steps = in.steps();
  plan.seconds = in.seconds();
  plan.search_mode = ParseSearchMode(in.search_mode()).value_or(SearchMode::kComputed);
  plan.balanced = in.balanced();
  plan.mass_error = in.mass_error();
  plan.search_seconds = in.search_seconds();
  plan.placement = ParsePlacement(in.placement()).value_or(Placement::kWorld);
  plan.max_target_distance = in.max_target_distance();
  plan.separated_targets = in.separated_targets();
  plan.crowded_targets = in.crowded_targets();
  plan.closest_approach = in.closest_approach();
  plan.close_approaches = in.close_approaches();
  plan.target_trades = in.target_trades();
  return plan;
}

v1::MapSummary MapSummaryToProto(const std::string& region_id, int target_vertices, const AnnulusMap& map) {
  const MapStats& s = map.stats();
  v1::MapSummary out;
  out.set_region_id(region_id);
  out.set_modulus(s.modulus.value);
  out.set_modulus_lower(s.modulus.lower);
  out.set_modulus_upper(s.modulus.upper);
  out.set_inner_radius(map.inner_radius());
  out.set_vertices(s.vertices);
  out.set_triangles(s.triangles);
  out.set_split_triangles(s.split_triangles);
  out.set_cut_edges(s.cut_length);
  out.set_flipped_triangles(s.distortion.flipped);
  out.set_beltrami_mean(s.distortion.mean);
  out.set_beltrami_p95(s.distortion.p95);
  out.set_beltrami_max(s.distortion.max);
  v1::Distortion* before = out.mutable_before_correction();
  before->set_mean(s.before_correction.mean);
  before->set_p95(s.before_correction.p95);
  before->set_max(s.before_correction.max);
  before->set_flipped(s.before_correction.flipped);
  out.set_seconds(s.seconds);
  for (const auto& [name, seconds] : s.stages) {
    v1::Stage* stage = out.add_stages();
    stage->set_name(name);
    stage->set_seconds(seconds);
  }
  out.set_target_vertices(target_vertices);
  for (const NarrowPart& p : map.narrow_parts()) {
    v1::NarrowPart* part = out.add_narrow_parts();
    *part->mutable_location() = ToPoint(p.location);
    part->set_ring(p.ring == kOuter ? "fence" : "obstacle");
    part->set_width(p.width);
    part->set_depth(p.depth);
    part->set_triangles(p.triangles);
  }
  v1::ObstacleImage* centre = out.add_obstacles();
  centre->set_index(0);
  centre->set_slit_radius(map.inner_radius());
  centre->set_angle_from(0);
  centre->set_angle_to(2 * M_PI);
  // r = exp(-2 pi L*) with L* in [1/E1, E2].
  centre->set_slit_radius_lower(std::exp(-2 * M_PI * map.stats().modulus.upper));
  centre->set_slit_radius_upper(std::exp(-2 * M_PI * map.stats().modulus.lower));
  std::vector<Slit> slits = map.slits();
  std::sort(slits.begin(), slits.end(), [](const Slit& a, const Slit& b) { return a.obstacle < b.obstacle; });
  for (const Slit& slit : slits) {
    v1::ObstacleImage* o = out.add_obstacles();
    o->set_index(slit.obstacle);
    o->set_slit_radius(slit.radius);
    o->set_angle_from(slit.angle_from);
    o->set_angle_to(slit.angle_to);
    o->set_slit_radius_lower(slit.radius_lower);
    o->set_slit_radius_upper(slit.radius_upper);
  }
  return out;
}

}  // namespace covplan
