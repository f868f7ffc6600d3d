// The example yard laid out in longitude/latitude at a chosen site, for tests of sites surveyed
// in WGS 84: its rings in metres, the GeoJSON in degrees, and a small-area metric of the test's
// own (independent of PROJ) to measure distances between degrees in metres.
#ifndef COVPLAN_TESTS_SERVER_LONLAT_SITE_H_
#define COVPLAN_TESTS_SERVER_LONLAT_SITE_H_

#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "covplan/v1/covplan.pb.h"

namespace covplan::testing {

// The yard (metres) laid out at a longitude/latitude with a local flat-earth scale; the test's
// own small-area approximation (good to 1e-5 over 140 m), independent of PROJ.
struct Site {
  double lon0, lat0;
  double MetresPerDegreeLon() const {
    return 111412.84 * std::cos(lat0 * M_PI / 180) - 93.5 * std::cos(3 * lat0 * M_PI / 180);
  }
  double MetresPerDegreeLat() const {
    return 111132.92 - 559.82 * std::cos(2 * lat0 * M_PI / 180) + 1.175 * std::cos(4 * lat0 * M_PI / 180);
  }
  v1::Point LonLat(double x, double y) const {
    v1::Point p;
    p.set_x(lon0 + x / MetresPerDegreeLon());
    p.set_y(lat0 + y / MetresPerDegreeLat());
    return p;
  }
  // Metres between two lon/lat points near the site.
  double Metres(const v1::Point& a, const v1::Point& b) const {
    return std::hypot((a.x() - b.x()) * MetresPerDegreeLon(), (a.y() - b.y()) * MetresPerDegreeLat());
  }
};

inline const std::vector<std::vector<std::pair<double, double>>> kYard = {
    {{0, 0},
     {120, 0},
     {120, 25},
     {100, 25},
     {100, 35},
     {120, 35},
     {120, 70},
     {70, 70},
     {60, 55},
     {50, 70},
     {0, 70},
     {0, 40},
     {15, 40},
     {15, 30},
     {0, 30},
     {0, 0}},
    {{35, 26}, {35, 34}, {50, 48}, {65, 34}, {85, 50}, {85, 42}, {65, 26}, {50, 40}, {35, 26}}};

inline std::string LonLatGeoJson(const Site& site) {
  std::ostringstream out;
  out.precision(12);
  out << R"({"type": "Feature", "properties": {"name": "yard"}, "geometry": {"type": "Polygon", "coordinates": [)";
  for (size_t r = 0; r < kYard.size(); ++r) {
    out << (r ? "," : "") << "[";
    for (size_t i = 0; i < kYard[r].size(); ++i) {
      const v1::Point p = site.LonLat(kYard[r][i].first, kYard[r][i].second);
      out << (i ? "," : "") << "[" << p.x() << "," << p.y() << "]";
    }
    out << "]";
  }
  out << "]}}";
  return out.str();
}

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_SERVER_LONLAT_SITE_H_
