#include "covplan/density/density.h"

#include <cmath>
#include <utility>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/density/triangle_quadrature.h"

namespace covplan {
namespace {

using nlohmann::json;

absl::Status FieldError(const std::string& field, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

// A non-negative finite number, or an error naming the field and what is wrong with it.
absl::Status CheckNonNegative(double value, const std::string& field) {
  if (std::isnan(value)) return FieldError(field, "is NaN");
  if (std::isinf(value)) return FieldError(field, "is infinite");
  if (value < 0) return FieldError(field, absl::StrCat("is negative (", value, ")"));
  return absl::OkStatus();
}

absl::Status CheckCovariance(const Eigen::Matrix2d& c, const std::string& field) {
  if (!c.allFinite()) return FieldError(field, "has a NaN or infinite entry");
  if (std::abs(c(0, 1) - c(1, 0)) > 1e-12 * (std::abs(c(0, 1)) + std::abs(c(1, 0)) + 1e-300)) {
    return FieldError(field, absl::StrCat("is not symmetric (", c(0, 1), " vs ", c(1, 0), ")"));
  }
  const double det = c.determinant();
  if (c(0, 0) <= 0 || c(1, 1) <= 0 || det <= 0) {
    return FieldError(
        field, absl::StrCat("is not positive definite (diagonal ", c(0, 0), ", ", c(1, 1), ", determinant ", det, ")"));
  }
  return absl::OkStatus();
}

// JSON has no NaN or infinity literal: anything that is not a number (null included) is refused
// here, and a literal too large for a double (1e999) is a parse error.
absl::StatusOr<double> Number(const json& j, const std::string& field) {
  if (!j.is_number()) return FieldError(field, "must be a number");
  return j.get<double>();
}

absl::StatusOr<Eigen::Vector2d> Pair(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 2) return FieldError(field, "must be an array of 2 numbers");
  Eigen::Vector2d out;
  for (int k = 0; k < 2; ++k) {
    absl::StatusOr<double> v = Number(j[k], absl::StrCat(field, "[", k, "]"));
    if (!v.ok()) return v.status();
    out[k] = *v;
  }
  return out;
}

const json* Field(const json& object, const char* name) {
  const auto it = object.find(name);
  return it == object.end() ? nullptr : &*it;
}

absl::StatusOr<GaussianComponent> ParseComponent(const json& j, const std::string& at) {
  if (!j.is_object()) return FieldError(at, "must be an object");
  GaussianComponent c;
  if (const json* w = Field(j, "weight")) {
    absl::StatusOr<double> v = Number(*w, at + ".weight");
    if (!v.ok()) return v.status();
    c.weight = *v;
  }
  const json* mean = Field(j, "mean");
  if (!mean) return FieldError(at + ".mean", "missing");
  absl::StatusOr<Eigen::Vector2d> m = Pair(*mean, at + ".mean");
  if (!m.ok()) return m.status();
  c.mean = *m;
  const json* cov = Field(j, "covariance");
  if (!cov) return FieldError(at + ".covariance", "missing");
  if (!cov->is_array() || cov->size() != 2) {
    return FieldError(at + ".covariance", "must be a 2 x 2 array [[a, b], [b, c]]");
  }
  for (int r = 0; r < 2; ++r) {
    absl::StatusOr<Eigen::Vector2d> row = Pair((*cov)[r], absl::StrCat(at, ".covariance[", r, "]"));
    if (!row.ok()) return row.status();
    c.covariance.row(r) = row->transpose();
  }
  return c;
}

absl::StatusOr<DensityModel> ParseMixture(const json& j) {
  GaussianMixtureDensity mixture;
  const json* components = Field(j, "components");
  if (!components) return FieldError("density.components", "missing");
  if (!components->is_array() || components->empty()) {
    return FieldError("density.components", "must be a non-empty array");
  }
  for (size_t i = 0; i < components->size(); ++i) {
    absl::StatusOr<GaussianComponent> c = ParseComponent((*components)[i], absl::StrCat("density.components[", i, "]"));
    if (!c.ok()) return c.status();
    mixture.components.push_back(*c);
  }
  if (const json* floor = Field(j, "floor")) {
    absl::StatusOr<double> v = Number(*floor, "density.floor");
    if (!v.ok()) return v.status();
    mixture.floor = *v;
  }
  return mixture;
}

absl::StatusOr<int> Dimension(const json& j, const char* name) {
  const std::string field = absl::StrCat("density.", name);
  const json* v = Field(j, name);
  if (!v) return FieldError(field, "missing");
  if (!v->is_number_integer()) return FieldError(field, "must be an integer");
  const long long n = v->get<long long>();
  if (n < 2 || n > 100000) return FieldError(field, absl::StrCat("must be 2 to 100000, got ", n));
  return static_cast<int>(n);
}

absl::StatusOr<DensityModel> ParseRaster(const json& j) {
  RasterDensity raster;
  const json* bounds = Field(j, "bounds");
  if (!bounds) return FieldError("density.bounds", "missing");
  if (!bounds->is_array() || bounds->size() != 4) {
    return FieldError("density.bounds", "must be [xmin, ymin, xmax, ymax]");
  }
  for (int k = 0; k < 4; ++k) {
    absl::StatusOr<double> v = Number((*bounds)[k], absl::StrCat("density.bounds[", k, "]"));
    if (!v.ok()) return v.status();
    raster.bounds[k] = *v;
  }
  absl::StatusOr<int> width = Dimension(j, "width");
  if (!width.ok()) return width.status();
  absl::StatusOr<int> height = Dimension(j, "height");
  if (!height.ok()) return height.status();
  raster.width = *width;
  raster.height = *height;
  const json* values = Field(j, "values");
  if (!values) return FieldError("density.values", "missing");
  if (!values->is_array()) return FieldError("density.values", "must be an array of numbers");
  raster.values.reserve(values->size());
  for (size_t i = 0; i < values->size(); ++i) {
    absl::StatusOr<double> v = Number((*values)[i], absl::StrCat("density.values[", i, "]"));
    if (!v.ok()) return v.status();
    raster.values.push_back(*v);
  }
  return raster;
}

double RasterValue(const RasterDensity& r, const Eigen::Vector2d& p) {
  const double fx = (p.x() - r.bounds[0]) / (r.bounds[2] - r.bounds[0]) * (r.width - 1);
  const double fy = (p.y() - r.bounds[1]) / (r.bounds[3] - r.bounds[1]) * (r.height - 1);
  if (!(fx >= 0 && fy >= 0 && fx <= r.width - 1 && fy <= r.height - 1)) return 0;
  const int j = std::min(static_cast<int>(fx), r.width - 2);
  const int i = std::min(static_cast<int>(fy), r.height - 2);
  const double s = fx - j, t = fy - i;
  auto at = [&](int row, int col) { return r.values[static_cast<size_t>(row) * r.width + col]; };
  return (1 - t) * ((1 - s) * at(i, j) + s * at(i, j + 1)) + t * ((1 - s) * at(i + 1, j) + s * at(i + 1, j + 1));
}

}  // namespace

const char* DensityTypeName(const DensityModel& model) {
  switch (model.index()) {
    case 0:
      return "uniform";
    case 1:
      return "gaussian_mixture";
    default:
      return "raster";
  }
}

absl::Status ValidateDensity(const DensityModel& model) {
  if (const auto* m = std::get_if<GaussianMixtureDensity>(&model)) {
    if (m->components.empty()) return FieldError("density.components", "must be a non-empty array");
    for (size_t i = 0; i < m->components.size(); ++i) {
      const GaussianComponent& c = m->components[i];
      const std::string at = absl::StrCat("density.components[", i, "]");
      if (absl::Status s = CheckNonNegative(c.weight, at + ".weight"); !s.ok()) return s;
      if (!c.mean.allFinite()) return FieldError(at + ".mean", "has a NaN or infinite coordinate");
      if (absl::Status s = CheckCovariance(c.covariance, at + ".covariance"); !s.ok()) return s;
    }
    return CheckNonNegative(m->floor, "density.floor");
  }
  if (const auto* r = std::get_if<RasterDensity>(&model)) {
    if (!r->bounds.allFinite()) return FieldError("density.bounds", "has a NaN or infinite entry");
    if (!(r->bounds[2] > r->bounds[0]) || !(r->bounds[3] > r->bounds[1])) {
      return FieldError("density.bounds", "must have xmax > xmin and ymax > ymin");
    }
    if (r->width < 2 || r->height < 2) {
      return FieldError("density.width", "width and height must be at least 2");
    }
    const size_t expected = static_cast<size_t>(r->width) * r->height;
    if (r->values.size() != expected) {
      return FieldError("density.values",
                        absl::StrCat("has ", r->values.size(), " entries; width x height is ", expected));
    }
    for (size_t i = 0; i < r->values.size(); ++i) {
      if (absl::Status s = CheckNonNegative(r->values[i], absl::StrCat("density.values[", i, "]")); !s.ok()) {
        return s;
      }
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<DensityModel> ParseDensityJson(std::string_view text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1, column 9: ..." or
    // "[json.exception.out_of_range.406] number overflow parsing '1e999'".
    const std::string what = e.what();
    const size_t at = what.find("] ");
    return FieldError("density",
                      absl::StrCat("is not valid JSON (", at == std::string::npos ? what : what.substr(at + 2), ")"));
  }
  if (!j.is_object()) return FieldError("density", "must be a JSON object");
  const json* type = Field(j, "type");
  if (!type) return FieldError("density.type", "missing");
  if (!type->is_string()) return FieldError("density.type", "must be a string");
  const std::string kind = type->get<std::string>();
  absl::StatusOr<DensityModel> model;
  if (kind == "uniform") {
    model = UniformDensity{};
  } else if (kind == "gaussian_mixture") {
    model = ParseMixture(j);
  } else if (kind == "raster") {
    model = ParseRaster(j);
  } else {
    return FieldError("density.type",
                      absl::StrCat("unknown type \"", kind, "\" (expected uniform, gaussian_mixture or raster)"));
  }
  if (!model.ok()) return model.status();
  if (absl::Status s = ValidateDensity(*model); !s.ok()) return s;
  return model;
}

std::string DensityToJson(const DensityModel& model) {
  json j = {{"type", DensityTypeName(model)}};
  if (const auto* m = std::get_if<GaussianMixtureDensity>(&model)) {
    json components = json::array();
    for (const GaussianComponent& c : m->components) {
      components.push_back(
          {{"weight", c.weight},
           {"mean", {c.mean.x(), c.mean.y()}},
           {"covariance", {{c.covariance(0, 0), c.covariance(0, 1)}, {c.covariance(1, 0), c.covariance(1, 1)}}}});
    }
    j["components"] = components;
    j["floor"] = m->floor;
  } else if (const auto* r = std::get_if<RasterDensity>(&model)) {
    j["bounds"] = {r->bounds[0], r->bounds[1], r->bounds[2], r->bounds[3]};
    j["width"] = r->width;
    j["height"] = r->height;
    j["values"] = r->values;
  }
  return j.dump();
}

Density::Density(DensityModel model) : model_(std::move(model)) {
  if (const auto* m = std::get_if<GaussianMixtureDensity>(&model_)) {
    for (const GaussianComponent& c : m->components) {
      inverse_.push_back(c.covariance.inverse());
      scale_.push_back(c.weight / (2 * M_PI * std::sqrt(c.covariance.determinant())));
    }
  }
}

absl::StatusOr<Density> Density::Create(const DensityModel& model) {
  if (absl::Status s = ValidateDensity(model); !s.ok()) return s;
  return Density(model);
}

double Density::Evaluate(const Eigen::Vector2d& p) const {
  if (const auto* m = std::get_if<GaussianMixtureDensity>(&model_)) {
    double value = m->floor;
    for (size_t k = 0; k < m->components.size(); ++k) {
      const Eigen::Vector2d d = p - m->components[k].mean;
      value += scale_[k] * std::exp(-0.5 * d.dot(inverse_[k] * d));
    }
    return value;
  }
  if (const auto* r = std::get_if<RasterDensity>(&model_)) return RasterValue(*r, p);
  return 1.0;
}

absl::StatusOr<Eigen::VectorXd> Density::TriangleMasses(const TriMesh& mesh) const {
  if (const auto* r = std::get_if<RasterDensity>(&model_)) {
    const Eigen::Vector2d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
    if (r->bounds[2] < lo.x() || r->bounds[0] > hi.x() || r->bounds[3] < lo.y() || r->bounds[1] > hi.y()) {
      return FieldError("density.bounds", absl::StrCat("[", r->bounds[0], ", ", r->bounds[1], ", ", r->bounds[2], ", ",
                                                       r->bounds[3], "] miss the region (x ", lo.x(), " to ", hi.x(),
                                                       ", y ", lo.y(), " to ", hi.y(), ")"));
    }
  }
  Eigen::VectorXd mass(mesh.F.rows());
  double total = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector2d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)), c = mesh.V.row(mesh.F(f, 2));
    const double area = 0.5 * std::abs((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    double integral = 0;
    if (std::holds_alternative<UniformDensity>(model_)) {
      integral = area;
    } else {
      for (const TrianglePoint& q : kDegree5Rule) integral += q.w * Evaluate(q.l0 * a + q.l1 * b + q.l2 * c);
      integral *= area;
    }
    mass[f] = integral;
    total += integral;
  }
  if (!(total > 0)) {
    return FieldError("density", "total mass on the region is zero (the density vanishes there)");
  }
  return mass;
}

}  // namespace covplan
