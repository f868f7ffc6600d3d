#include "render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include <cairo.h>
#include <google/protobuf/util/json_util.h>
#include <librsvg/rsvg.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/api/convert.h"
#include "covplan/conformal/beltrami.h"
#include "covplan/coverage/planner.h"
#include "covplan/geometry/geojson.h"
#include "covplan/mesh/mesh_io.h"
#include "plan_command.h"
#include "region_input.h"

namespace covplan {
namespace {

// ---- drawing -------------------------------------------------------------------------------

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

// Viridis at five stops: lightness rises from 0 to 1, so the scale survives greyscale printing.
std::string Viridis(double t) {
  static const std::array<std::array<double, 3>, 5> kStops = {
      {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}}};
  t = std::clamp(t, 0.0, 1.0) * 4;
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  char b[16];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", static_cast<int>(kStops[k][0] + f * (kStops[k + 1][0] - kStops[k][0])),
                static_cast<int>(kStops[k][1] + f * (kStops[k + 1][1] - kStops[k][1])),
                static_cast<int>(kStops[k][2] + f * (kStops[k + 1][2] - kStops[k][2])));
  return b;
}

// 1, 2 or 5 times a power of ten, about `span / count`.
double NiceStep(double span, int count) {
  const double raw = span / count;
  const double p = std::pow(10, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10 * p;
}

// A rectangle of the picture showing a world (or annulus) box at one scale, y up.
struct Panel {
  double left, top, width, height;  // pixels
  double xmin, ymin, xmax, ymax;    // data units
  double scale = 1, ox = 0, oy = 0;
  Panel(double l, double t, double w, double h, double x0, double y0, double x1, double y1)
      : left(l), top(t), width(w), height(h), xmin(x0), ymin(y0), xmax(x1), ymax(y1) {
    scale = std::min(w / (x1 - x0), h / (y1 - y0));
    ox = l + 0.5 * (w - scale * (x1 - x0));
    oy = t + 0.5 * (h + scale * (y1 - y0));
  }
  double X(double x) const { return ox + scale * (x - xmin); }
  double Y(double y) const { return oy - scale * (y - ymin); }
  std::string Path(const Eigen::MatrixX2d& p, bool closed) const {
    std::string d;
    for (Eigen::Index i = 0; i < p.rows(); ++i) d += (i ? " L" : "M") + Num(X(p(i, 0))) + " " + Num(Y(p(i, 1)));
    if (closed) d += " Z";
    return d;
  }
};

class Svg {
 public:
  Svg(double w, double h) : w_(w), h_(h) {}
  void Add(const std::string& element) { body_ += element + "\n"; }
  void Text(double x, double y, const std::string& text, double size = 12, const char* anchor = "start") {
    Add(absl::StrCat("<text x=\"", Num(x), "\" y=\"", Num(y), "\" font-size=\"", Num(size), "\" text-anchor=\"", anchor,
                     "\">", Escape(text), "</text>"));
  }
  std::string str() const {
    return absl::StrCat(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", Num(w_),
        "\" height=\"", Num(h_), "\" viewBox=\"0 0 ", Num(w_), " ", Num(h_),
        "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n", body_, "</svg>\n");
  }

 private:
  double w_, h_;
  std::string body_;
};

void Axes(Svg& svg, const Panel& p, const char* unit) {
  const double step = NiceStep(std::max(p.xmax - p.xmin, p.ymax - p.ymin), 5);
  std::string g = "<g class=\"axes\" stroke=\"#444\" stroke-width=\"0.8\">";
  const double bottom = p.Y(p.ymin), left = p.X(p.xmin);
  g += absl::StrCat("<line x1=\"", Num(left), "\" y1=\"", Num(bottom), "\" x2=\"", Num(p.X(p.xmax)), "\" y2=\"",
                    Num(bottom), "\"/>");
  g += absl::StrCat("<line x1=\"", Num(left), "\" y1=\"", Num(bottom), "\" x2=\"", Num(left), "\" y2=\"",
                    Num(p.Y(p.ymax)), "\"/>");
  svg.Add(g + "</g>");
  for (double x = std::ceil(p.xmin / step) * step; x <= p.xmax + 1e-9; x += step) {
    svg.Add(absl::StrCat("<line stroke=\"#444\" x1=\"", Num(p.X(x)), "\" y1=\"", Num(bottom), "\" x2=\"", Num(p.X(x)),
                         "\" y2=\"", Num(bottom + 4), "\"/>"));
    svg.Text(p.X(x), bottom + 16, absl::StrCat(std::round(x * 100) / 100), 10, "middle");
  }
  for (double y = std::ceil(p.ymin / step) * step; y <= p.ymax + 1e-9; y += step) {
    svg.Add(absl::StrCat("<line stroke=\"#444\" x1=\"", Num(left - 4), "\" y1=\"", Num(p.Y(y)), "\" x2=\"", Num(left),
                         "\" y2=\"", Num(p.Y(y)), "\"/>"));
    svg.Text(left - 6, p.Y(y) + 3, absl::StrCat(std::round(y * 100) / 100), 10, "end");
  }
  svg.Text(p.X(p.xmax), bottom + 30, absl::StrCat("x (", unit, ")"), 11, "end");
  svg.Text(left, p.Y(p.ymax) - 8, absl::StrCat("y (", unit, ")"), 11, "middle");
}

void ScaleBar(Svg& svg, const Panel& p, const char* unit) {
  const double length = NiceStep(p.xmax - p.xmin, 4);
  const double x0 = p.X(p.xmax) - p.scale * length, y = p.Y(p.ymax) - 10;
  svg.Add(absl::StrCat("<g class=\"scale-bar\"><rect x=\"", Num(x0), "\" y=\"", Num(y - 4), "\" width=\"",
                       Num(p.scale * length), "\" height=\"4\" fill=\"black\"/></g>"));
  svg.Text(x0 + 0.5 * p.scale * length, y - 8, absl::StrCat(length, " ", unit), 10, "middle");
}

void ColorBar(Svg& svg, double x, double y, double w, double h, double lo, double hi, const std::string& label) {
  std::string g = "<g class=\"colorbar\">";
  const int n = 32;
  for (int k = 0; k < n; ++k) {
    g += absl::StrCat("<rect x=\"", Num(x + w * k / n), "\" y=\"", Num(y), "\" width=\"", Num(w / n + 0.5),
                      "\" height=\"", Num(h), "\" fill=\"", Viridis((k + 0.5) / n), "\"/>");
  }
  svg.Add(g + "</g>");
  char a[32], b[32];
  std::snprintf(a, sizeof a, "%.3g", lo);
  std::snprintf(b, sizeof b, "%.3g", hi);
  svg.Text(x, y + h + 12, a, 10, "start");
  svg.Text(x + w, y + h + 12, b, 10, "end");
  svg.Text(x + w / 2, y - 4, label, 11, "middle");
}

// Marker shapes and dashes per agent, so agents are told apart without colour.
std::string Marker(double x, double y, int agent, const char* cls, const char* fill) {
  const double r = 5;
  switch (agent % 4) {
    case 0:
      return absl::StrCat("<circle class=\"", cls, "\" cx=\"", Num(x), "\" cy=\"", Num(y), "\" r=\"", Num(r),
                          "\" fill=\"", fill, "\" stroke=\"black\"/>");
    case 1:
      return absl::StrCat("<rect class=\"", cls, "\" x=\"", Num(x - r), "\" y=\"", Num(y - r), "\" width=\"",
                          Num(2 * r), "\" height=\"", Num(2 * r), "\" fill=\"", fill, "\" stroke=\"black\"/>");
    case 2:
      return absl::StrCat("<path class=\"", cls, "\" d=\"M", Num(x), " ", Num(y - r - 1), " L", Num(x + r + 1), " ",
                          Num(y + r), " L", Num(x - r - 1), " ", Num(y + r), " Z\" fill=\"", fill,
                          "\" stroke=\"black\"/>");
    default:
      return absl::StrCat("<path class=\"", cls, "\" d=\"M", Num(x), " ", Num(y - r - 1), " L", Num(x + r + 1), " ",
                          Num(y), " L", Num(x), " ", Num(y + r + 1), " L", Num(x - r - 1), " ", Num(y), " Z\" fill=\"",
                          fill, "\" stroke=\"black\"/>");
  }
}
const char* Dash(int agent) {
  static const char* kDashes[] = {"none", "6 3", "2 2", "8 3 2 3"};
  return kDashes[agent % 4];
}

void DrawRegion(Svg& svg, const Panel& p, const Region& region) {
  Eigen::MatrixX2d outer = region.outer;
  svg.Add(absl::StrCat("<path class=\"region\" d=\"", p.Path(outer, true),
                       "\" fill=\"none\" stroke=\"black\" stroke-width=\"1.6\"/>"));
  for (const Ring* ring : HoleRings(region)) {
    // The virtual obstacle of an open site is drawn as the pivot it is, not as a building.
    const bool pivot = region.virtual_hole && ring == &region.hole;
    const Eigen::MatrixX2d hole = *ring;
    svg.Add(absl::StrCat("<path class=\"", pivot ? "pivot" : "obstacle", "\" d=\"", p.Path(hole, true), "\" fill=\"",
                         pivot ? "none" : "#bbbbbb", "\" stroke=\"black\" stroke-width=\"", pivot ? "0.8" : "1.6",
                         "\"/>"));
  }
}

Panel WorldPanel(const Region& region, double left, double top, double w, double h) {
  const double x0 = region.outer.col(0).minCoeff(), x1 = region.outer.col(0).maxCoeff();
  const double y0 = region.outer.col(1).minCoeff(), y1 = region.outer.col(1).maxCoeff();
  return Panel(left, top, w, h, x0, y0, x1, y1);
}

Panel AnnulusPanel(double left, double top, double w, double h) {
  return Panel(left, top, w, h, -1.05, -1.05, 1.05, 1.05);
}

// The annulus's two circles and, for a site with several obstacles, each further one's slit.
void DrawAnnulus(Svg& svg, const Panel& p, const AnnulusMap& map) {
  for (double r : {1.0, map.inner_radius()}) {
    svg.Add(absl::StrCat("<circle class=\"annulus\" cx=\"", Num(p.X(0)), "\" cy=\"", Num(p.Y(0)), "\" r=\"",
                         Num(p.scale * r), "\" fill=\"none\" stroke=\"black\" stroke-width=\"1.4\"/>"));
  }
  for (const Slit& slit : map.slits()) {
    constexpr int kSteps = 48;
    std::string pts;
    for (int k = 0; k <= kSteps; ++k) {
      const double t = slit.angle_from + (slit.angle_to - slit.angle_from) * k / kSteps;
      pts += Num(p.X(slit.radius * std::cos(t))) + "," + Num(p.Y(slit.radius * std::sin(t))) + " ";
    }
    svg.Add(absl::StrCat("<polyline class=\"slit\" points=\"", pts,
                         "\" fill=\"none\" stroke=\"black\" stroke-width=\"2.4\"/>"));
  }
}

void Legend(Svg& svg, double x, double y, const std::vector<std::pair<std::string, std::string>>& entries) {
  size_t longest = 0;
  for (const auto& e : entries) longest = std::max(longest, e.second.size());
  const double width = 6.2 * longest + 36;  // about 6 px a character at 11 px
  svg.Add(absl::StrCat("<g class=\"legend\"><rect x=\"", Num(x - 6), "\" y=\"", Num(y - 14), "\" width=\"", Num(width),
                       "\" height=\"", Num(18 * entries.size() + 8), "\" fill=\"white\" stroke=\"#888\"/></g>"));
  for (size_t i = 0; i < entries.size(); ++i) {
    svg.Add(entries[i].first.empty() ? "" : entries[i].first);
    svg.Text(x + 22, y + 18 * i, entries[i].second, 11);
  }
}

// ---- figures ----------------------------------------------------------------------------------

absl::StatusOr<Density> LoadDensity(const std::string& file) {
  if (file.empty()) return Density::Create(UniformDensity{});
  absl::StatusOr<std::string> text = ReadFile(file);
  if (!text.ok()) return text.status();
  absl::StatusOr<DensityModel> model = ReadDensityJson(*text);
  if (!model.ok()) return absl::InvalidArgumentError(absl::StrCat(file, ": ", model.status().message()));
  return Density::Create(*model);
}

std::string RegionFigure(const Region& region, const Density& density) {
  Svg svg(820, 600);
  const Panel p = WorldPanel(region, 70, 50, 700, 440);
  const int nx = 140;
  const double cell = (p.xmax - p.xmin) / nx;
  const int ny = static_cast<int>(std::ceil((p.ymax - p.ymin) / cell));
  std::vector<double> values;
  std::vector<Eigen::Vector2d> centres;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector2d c(p.xmin + (i + 0.5) * cell, p.ymin + (j + 0.5) * cell);
      if (!PointInRegion(region, c)) continue;
      centres.push_back(c);
      values.push_back(density.Evaluate(c));
    }
  }
  const double lo = values.empty() ? 0 : *std::min_element(values.begin(), values.end());
  const double hi = values.empty() ? 1 : *std::max_element(values.begin(), values.end());
  std::string g = "<g class=\"density\">";
  for (size_t k = 0; k < centres.size(); ++k) {
    g += absl::StrCat("<rect x=\"", Num(p.X(centres[k].x() - cell / 2)), "\" y=\"", Num(p.Y(centres[k].y() + cell / 2)),
                      "\" width=\"", Num(p.scale * cell + 0.4), "\" height=\"", Num(p.scale * cell + 0.4), "\" fill=\"",
                      Viridis(hi > lo ? (values[k] - lo) / (hi - lo) : 0.5), "\"/>");
  }
  svg.Add(g + "</g>");
  DrawRegion(svg, p, region);
  Axes(svg, p, "m");
  ScaleBar(svg, p, "m");
  ColorBar(svg, 540, 545, 220, 12, lo, hi, "density");
  svg.Text(70, 30, "Region, obstacle and density", 15);
  Legend(svg, 90, 548, {{"", "grey: obstacle; colour: density (per m^2)"}});
  return svg.str();
}

std::string MapFigure(const AnnulusMap& map) {
  Svg svg(1240, 640);
  const TriMesh world = map.WorldMesh();
  const Eigen::VectorXcd mu = BeltramiCoefficients(world.V, map.AnnulusVertices(), world.F);
  double hi = 0;
  for (Eigen::Index f = 0; f < mu.size(); ++f) hi = std::max(hi, std::min(1.0, std::abs(mu[f])));
  Region outline;
  const double x0 = world.V.col(0).minCoeff(), x1 = world.V.col(0).maxCoeff();
  const double y0 = world.V.col(1).minCoeff(), y1 = world.V.col(1).maxCoeff();
  const Panel left(70, 60, 560, 470, x0, y0, x1, y1);
  const Panel right = AnnulusPanel(690, 60, 500, 470);
  const Eigen::MatrixX2d& w = map.AnnulusVertices();
  for (int side = 0; side < 2; ++side) {
    const Panel& p = side == 0 ? left : right;
    const Eigen::MatrixX2d& V = side == 0 ? world.V : w;
    std::string g = absl::StrCat("<g class=\"", side == 0 ? "mesh" : "annulus-mesh",
                                 "\" stroke=\"#00000022\" stroke-width=\"0.2\">");
    for (Eigen::Index f = 0; f < world.F.rows(); ++f) {
      Eigen::MatrixX2d tri(3, 2);
      for (int k = 0; k < 3; ++k) tri.row(k) = V.row(world.F(f, k));
      g += absl::StrCat("<path d=\"", p.Path(tri, true), "\" fill=\"",
                        Viridis(hi > 0 ? std::min(1.0, std::abs(mu[f])) / hi : 0), "\"/>");
    }
    svg.Add(g + "</g>");
  }
  DrawAnnulus(svg, right, map);
  Axes(svg, left, "m");
  ScaleBar(svg, left, "m");
  Axes(svg, right, "annulus units");
  ColorBar(svg, 930, 585, 220, 12, 0, hi, "|mu| per triangle");
  char title[200];
  std::snprintf(title, sizeof title, "Mesh coloured by |mu| and its annulus image (L* = %.6f, inner radius %.4f)",
                map.modulus(), map.inner_radius());
  svg.Text(70, 30, title, 15);
  char counts[160];
  std::snprintf(counts, sizeof counts,
                "colour: |mu| of each triangle (0 = conformal); %d vertices, %d triangles, mean |mu| %.3g",
                static_cast<int>(world.V.rows()), static_cast<int>(world.F.rows()), map.stats().distortion.mean);
  Legend(svg, 76, 590, {{"", counts}, {"", "left: the mesh in the region; right: the same triangles in the annulus"}});
  return svg.str();
}

absl::StatusOr<Eigen::MatrixX2d> InAnnulus(const AnnulusMap& map, const Eigen::MatrixX2d& world) {
  Eigen::MatrixX2d out(world.rows(), 2);
  int kept = 0;
  for (Eigen::Index i = 0; i < world.rows(); ++i) {
    Eigen::MatrixX2d p = world.row(i);
    absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(p);
    if (a.ok()) out.row(kept++) = a->row(0);
  }
  return Eigen::MatrixX2d(out.topRows(kept));
}

void DrawPlanWorld(Svg& svg, const Panel& p, const CoveragePlan& plan) {
  for (const PlanBar& b : plan.bars) {
    for (const Eigen::MatrixX2d& piece : b.pieces) {  // a bar that meets an obstacle goes on past it
      std::string pts;
      for (Eigen::Index i = 0; i < piece.rows(); ++i) pts += Num(p.X(piece(i, 0))) + "," + Num(p.Y(piece(i, 1))) + " ";
      svg.Add(absl::StrCat("<polyline class=\"bar\" points=\"", pts,
                           "\" fill=\"none\" stroke=\"#222\" stroke-width=\"2\"/>"));
    }
  }
  for (size_t a = 0; a < plan.paths.size(); ++a) {
    svg.Add(absl::StrCat("<path class=\"trajectory\" d=\"", p.Path(plan.paths[a], false), "\" fill=\"none\" stroke=\"",
                         Viridis(0.15 + 0.7 * a / std::max<size_t>(1, plan.paths.size() - 1)),
                         "\" stroke-width=\"1.5\" stroke-dasharray=\"", Dash(a), "\"/>"));
  }
  for (Eigen::Index a = 0; a < plan.positions.rows(); ++a) {
    svg.Add(Marker(p.X(plan.positions(a, 0)), p.Y(plan.positions(a, 1)), a, "agent", "white"));
  }
  for (Eigen::Index a = 0; a < plan.centroids.rows(); ++a) {
    const double x = p.X(plan.centroids(a, 0)), y = p.Y(plan.centroids(a, 1));
    svg.Add(absl::StrCat("<path class=\"centroid\" d=\"M", Num(x - 5), " ", Num(y - 5), " L", Num(x + 5), " ",
                         Num(y + 5), " M", Num(x - 5), " ", Num(y + 5), " L", Num(x + 5), " ", Num(y - 5),
                         "\" stroke=\"black\" stroke-width=\"2\"/>"));
  }
}

std::string PartitionFigure(const AnnulusMap& map, const Region& region, const CoveragePlan& plan) {
  Svg svg(1240, 660);
  const Panel left = AnnulusPanel(60, 60, 470, 470);
  const Panel right = WorldPanel(region, 620, 60, 580, 470);
  DrawAnnulus(svg, left, map);
  const double r0 = map.inner_radius();
  for (const PlanBar& b : plan.bars) {
    svg.Add(absl::StrCat("<line class=\"bar\" x1=\"", Num(left.X(r0 * std::cos(b.angle))), "\" y1=\"",
                         Num(left.Y(r0 * std::sin(b.angle))), "\" x2=\"", Num(left.X(std::cos(b.angle))), "\" y2=\"",
                         Num(left.Y(std::sin(b.angle))), "\" stroke=\"#222\" stroke-width=\"2\"/>"));
  }
  for (size_t a = 0; a < plan.paths.size(); ++a) {
    absl::StatusOr<Eigen::MatrixX2d> path = InAnnulus(map, plan.paths[a]);
    if (path.ok() && path->rows() > 1) {
      svg.Add(absl::StrCat("<path class=\"annulus-trajectory\" d=\"", left.Path(*path, false),
                           "\" fill=\"none\" stroke=\"",
                           Viridis(0.15 + 0.7 * a / std::max<size_t>(1, plan.paths.size() - 1)),
                           "\" stroke-width=\"1.2\" stroke-dasharray=\"", Dash(a), "\"/>"));
    }
  }
  for (const auto& [points, cls] : {std::pair{plan.positions, "annulus-agent"}, {plan.centroids, "annulus-centroid"}}) {
    absl::StatusOr<Eigen::MatrixX2d> inside = InAnnulus(map, points);
    if (!inside.ok()) continue;
    for (Eigen::Index a = 0; a < inside->rows(); ++a) {
      svg.Add(Marker(left.X((*inside)(a, 0)), left.Y((*inside)(a, 1)), a, cls,
                     std::string(cls) == "annulus-agent" ? "white" : "black"));
    }
  }
  Axes(svg, left, "annulus units");
  DrawRegion(svg, right, region);
  DrawPlanWorld(svg, right, plan);
  Axes(svg, right, "m");
  ScaleBar(svg, right, "m");
  char cost[64];
  if (std::isnan(plan.cost_world) && plan.cost_mapped) {
    std::snprintf(cost, sizeof cost, "annulus cost %.4g", *plan.cost_mapped);
  } else {
    std::snprintf(cost, sizeof cost, "cost %.4g m^2", plan.cost_world);
  }
  char title[240];
  std::snprintf(title, sizeof title, "Partition of %d agents (%s): imbalance %.2g, %s, total path %.1f m", plan.agents,
                StrategyName(plan.strategy), plan.imbalance, cost, plan.path_lengths.sum());
  svg.Text(60, 30, title, 15);
  Legend(svg, 80, 585,
         {{"<line x1=\"74\" y1=\"581\" x2=\"94\" y2=\"581\" stroke=\"#222\" stroke-width=\"2\"/>", "partition bar"},
          {Marker(84, 599, 0, "legend", "white"), "agent (final position; shape per agent)"},
          {"<path d=\"M79 612 L89 622 M79 622 L89 612\" stroke=\"black\" stroke-width=\"2\"/>", "sector centroid"}});
  svg.Text(400, 600, "left: the annulus image; right: the region, with each agent's trajectory (dashed per agent)", 11);
  return svg.str();
}

std::string CompareFigure(const Region& region, const std::vector<CoveragePlan>& plans) {
  Svg svg(1240, 1000);
  for (size_t k = 0; k < plans.size(); ++k) {
    const size_t row = k / 2, column = k % 2;  // two panels a row
    const double left = 60 + 600.0 * column, top = 60 + 460.0 * row;
    const Panel p = WorldPanel(region, left, top, 540, 340);
    DrawRegion(svg, p, region);
    DrawPlanWorld(svg, p, plans[k]);
    Axes(svg, p, "m");
    ScaleBar(svg, p, "m");
    svg.Text(left, top - 14, StrategyName(plans[k].strategy), 14);
    char line[200];
    std::snprintf(line, sizeof line, "imbalance %.3g   cost %.4g m^2   path %.1f m   collisions %d", plans[k].imbalance,
                  plans[k].cost_world, plans[k].path_lengths.sum(), plans[k].collisions);
    Legend(svg, left + 10, top + 395, {{"", line}});
  }
  svg.Text(60, 30, "The four strategies on one region (same density, same start)", 15);
  return svg.str();
}

absl::StatusOr<CoveragePlan> PlanFromJson(const std::string& file) {
  absl::StatusOr<std::string> text = ReadFile(file);
  if (!text.ok()) return text.status();
  // The API's JSON (what covplan plan --json prints, locally or from a server, and REST returns).
  v1::Plan plan;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = true;
  if (!google::protobuf::util::JsonStringToMessage(*text, &plan, options).ok() || plan.bars_size() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(file, ": not the output of covplan plan --json"));
  }
  return PlanFromProto(plan);
}

bool EndsWith(const std::string& s, const char* tail) {
  const size_t n = std::strlen(tail);
  return s.size() >= n && s.compare(s.size() - n, n, tail) == 0;
}

// Rasterises the SVG with librsvg at its own size (times `scale`) into a PNG file.
absl::Status WritePng(const std::string& path, const std::string& svg, double scale) {
  GError* error = nullptr;
  std::unique_ptr<RsvgHandle, decltype(&g_object_unref)> handle(
      rsvg_handle_new_from_data(reinterpret_cast<const guint8*>(svg.data()), svg.size(), &error), g_object_unref);
  if (!handle) {
    const std::string message = error ? error->message : "unknown";
    if (error) g_error_free(error);
    return absl::InternalError(absl::StrCat("render: SVG not readable by librsvg: ", message));
  }
  gdouble w = 0, h = 0;
  rsvg_handle_get_intrinsic_size_in_pixels(handle.get(), &w, &h);
  cairo_surface_t* surface =
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, static_cast<int>(w * scale), static_cast<int>(h * scale));
  cairo_t* cr = cairo_create(surface);
  const RsvgRectangle viewport{0, 0, w * scale, h * scale};
  const bool drawn = rsvg_handle_render_document(handle.get(), cr, &viewport, &error);
  cairo_destroy(cr);
  const cairo_status_t written = drawn ? cairo_surface_write_to_png(surface, path.c_str()) : CAIRO_STATUS_WRITE_ERROR;
  cairo_surface_destroy(surface);
  if (!drawn) {
    const std::string message = error ? error->message : "unknown";
    if (error) g_error_free(error);
    return absl::InternalError(absl::StrCat("render: ", message));
  }
  if (written != CAIRO_STATUS_SUCCESS) {
    return absl::InvalidArgumentError(absl::StrCat("-o: cannot write ", path, ": ", cairo_status_to_string(written)));
  }
  return absl::OkStatus();
}

absl::Status Write(const std::string& output, const std::string& svg, std::ostream& out) {
  if (output == "-") {
    out << svg;
    return absl::OkStatus();
  }
  if (EndsWith(output, ".png")) return WritePng(output, svg, 1.5);
  return WriteFile(output, svg);
}

}  // namespace

int RunRender(const RenderArgs& args, std::ostream& out, std::ostream& err) {
  static const char* kWhat[] = {"region", "map", "partition", "compare"};
  if (std::find(std::begin(kWhat), std::end(kWhat), args.what) == std::end(kWhat)) {
    return Fail(err, absl::InvalidArgumentError(
                         absl::StrCat("--what: must be region, map, partition or compare, got \"", args.what, "\"")));
  }
  if (args.output != "-" && !EndsWith(args.output, ".svg") && !EndsWith(args.output, ".png")) {
    return Fail(err, absl::InvalidArgumentError(absl::StrCat(
                         "-o: \"", args.output, "\" must end in .svg or .png (or be - for SVG on stdout)")));
  }
  absl::StatusOr<RegionInput> input = RegionInput{};
  if (args.region_geojson.empty()) {
    input = ReadRegionInput(args.region);
  } else if (absl::StatusOr<Region> region = ParseGeoJsonRegion(args.region_geojson); region.ok()) {
    input->path = args.region;
    input->region = *std::move(region);
  } else {
    input = region.status();
  }
  if (!input.ok()) return Fail(err, input.status());
  if (input->is_mesh) return Fail(err, absl::InvalidArgumentError("REGION: render needs a GeoJSON region"));
  absl::StatusOr<Density> density = LoadDensity(args.density);
  if (!density.ok()) return Fail(err, density.status());
  std::string svg;
  if (args.what == "region") {
    svg = RegionFigure(input->region, *density);
  } else {
    MapOptions options;
    options.mesh.target_vertices = args.vertices;
    absl::StatusOr<AnnulusMap> built = MapRegionInput(*input, options);
    if (!built.ok()) return Fail(err, built.status());
    auto map = std::make_shared<const AnnulusMap>(std::move(*built));
    if (args.what == "map") {
      svg = MapFigure(*map);
    } else {
      absl::StatusOr<CoverageModel> model = CoverageModel::Create(map, input->region, *density);
      if (!model.ok()) return Fail(err, model.status());
      PlanOptions options;
      options.agents = args.agents;
      if (args.what == "partition") {
        absl::StatusOr<CoveragePlan> plan = args.given_plan     ? *args.given_plan
                                            : args.plan.empty() ? PlanCoverage(*model, options)
                                                                : PlanFromJson(args.plan);
        if (!plan.ok()) return Fail(err, plan.status());
        svg = PartitionFigure(*map, input->region, *plan);
      } else {
        std::vector<CoveragePlan> plans;
        for (Strategy s :
             {Strategy::kSectorial, Strategy::kSectorialCbf, Strategy::kVoronoiMapped, Strategy::kVoronoi}) {
          options.strategy = s;
          absl::StatusOr<CoveragePlan> plan = PlanCoverage(*model, options);
          if (!plan.ok()) return Fail(err, plan.status());
          plans.push_back(std::move(*plan));
        }
        svg = CompareFigure(input->region, plans);
      }
    }
  }
  if (absl::Status s = Write(args.output, svg, out); !s.ok()) return Fail(err, s);
  return kExitOk;
}

}  // namespace covplan
