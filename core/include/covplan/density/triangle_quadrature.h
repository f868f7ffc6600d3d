// Symmetric quadrature rules on a triangle in barycentric form, shared by everything that
// integrates over triangles or pieces of them: the density's masses, its quadratic projections,
// and the moments of the pieces a bar cuts.
//
//   double integral = 0;
//   for (const TrianglePoint& q : kDegree5Rule) integral += q.w * f(q.l0 * a + q.l1 * b + q.l2 * c);
//   integral *= area;
#ifndef COVPLAN_DENSITY_TRIANGLE_QUADRATURE_H_
#define COVPLAN_DENSITY_TRIANGLE_QUADRATURE_H_

#include <array>

namespace covplan {

// Barycentric coordinates of a point and its weight; the weights of a rule sum to 1.
struct TrianglePoint {
  double l0, l1, l2, w;
};

// Edge midpoints: exact for polynomials of degree 2.
inline constexpr std::array<TrianglePoint, 3> kDegree2Rule = {
    {{0.5, 0.5, 0.0, 1.0 / 3}, {0.0, 0.5, 0.5, 1.0 / 3}, {0.5, 0.0, 0.5, 1.0 / 3}}};

namespace triangle_quadrature_internal {
inline constexpr double kA4 = 0.445948490915965, kW4a = 0.223381589678011;
inline constexpr double kB4 = 0.091576213509771, kW4b = 0.109951743655322;
inline constexpr double kA1 = 0.059715871789770, kB1 = 0.470142064105115;
inline constexpr double kA2 = 0.797426985353087, kB2 = 0.101286507323456;
inline constexpr double kW1 = 0.132394152788506, kW2 = 0.125939180544827;
}  // namespace triangle_quadrature_internal

// Dunavant's 6-point rule: exact for degree 4, positive weights.
inline constexpr std::array<TrianglePoint, 6> kDegree4Rule = [] {
  using namespace triangle_quadrature_internal;
  return std::array<TrianglePoint, 6>{{{1 - 2 * kA4, kA4, kA4, kW4a},
                                       {kA4, 1 - 2 * kA4, kA4, kW4a},
                                       {kA4, kA4, 1 - 2 * kA4, kW4a},
                                       {1 - 2 * kB4, kB4, kB4, kW4b},
                                       {kB4, 1 - 2 * kB4, kB4, kW4b},
                                       {kB4, kB4, 1 - 2 * kB4, kW4b}}};
}();

// Radon's (Strang-Fix) 7-point rule: exact for degree 5.
inline constexpr std::array<TrianglePoint, 7> kDegree5Rule = [] {
  using namespace triangle_quadrature_internal;
  return std::array<TrianglePoint, 7>{{{1.0 / 3, 1.0 / 3, 1.0 / 3, 0.225},
                                       {kA1, kB1, kB1, kW1},
                                       {kB1, kA1, kB1, kW1},
                                       {kB1, kB1, kA1, kW1},
                                       {kA2, kB2, kB2, kW2},
                                       {kB2, kA2, kB2, kW2},
                                       {kB2, kB2, kA2, kW2}}};
}();

}  // namespace covplan

#endif  // COVPLAN_DENSITY_TRIANGLE_QUADRATURE_H_
