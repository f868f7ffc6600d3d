// SiteFrame: longitude/latitude, a projected CRS and declared local frames to local metres and
// back, checked against geodesic distances computed independently (Vincenty on WGS 84).
#include "covplan/crs/site_frame.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace covplan {
namespace {

// Vincenty's inverse formula on the WGS 84 ellipsoid: metres between two lon/lat points.
double GeodesicMetres(Eigen::Vector2d a, Eigen::Vector2d b) {
  const double A = 6378137.0, f = 1 / 298.257223563, B = A * (1 - f);
  const double d = M_PI / 180;
  const double L = (b.x() - a.x()) * d;
  const double U1 = std::atan((1 - f) * std::tan(a.y() * d)), U2 = std::atan((1 - f) * std::tan(b.y() * d));
  const double sU1 = std::sin(U1), cU1 = std::cos(U1), sU2 = std::sin(U2), cU2 = std::cos(U2);
  double lambda = L, sigma = 0, s_sigma = 0, c_sigma = 0, c2a = 0, c2sm = 0;
  for (int i = 0; i < 200; ++i) {
    const double sl = std::sin(lambda), cl = std::cos(lambda);
    s_sigma = std::hypot(cU2 * sl, cU1 * sU2 - sU1 * cU2 * cl);
    if (s_sigma == 0) return 0;
    c_sigma = sU1 * sU2 + cU1 * cU2 * cl;
    sigma = std::atan2(s_sigma, c_sigma);
    const double sa = cU1 * cU2 * sl / s_sigma;
    c2a = 1 - sa * sa;
    c2sm = c2a != 0 ? c_sigma - 2 * sU1 * sU2 / c2a : 0;
    const double C = f / 16 * c2a * (4 + f * (4 - 3 * c2a));
    const double next = L + (1 - C) * f * sa * (sigma + C * s_sigma * (c2sm + C * c_sigma * (-1 + 2 * c2sm * c2sm)));
    if (std::abs(next - lambda) < 1e-14) {
      lambda = next;
      break;
    }
    lambda = next;
  }
  const double u2 = c2a * (A * A - B * B) / (B * B);
  const double k1 = (std::sqrt(1 + u2) - 1) / (std::sqrt(1 + u2) + 1);
  const double Acoef = (1 + k1 * k1 / 4) / (1 - k1), Bcoef = k1 * (1 - 3 * k1 * k1 / 8);
  const double ds = Bcoef * s_sigma *
                    (c2sm + Bcoef / 4 *
                                (c_sigma * (-1 + 2 * c2sm * c2sm) -
                                 Bcoef / 6 * c2sm * (-3 + 4 * s_sigma * s_sigma) * (-3 + 4 * c2sm * c2sm)));
  return B * Acoef * (sigma - ds);
}

TEST(SiteFrame, LonLatRoundTripsToAMillimetreAndKeepsDistancesAtEveryLatitude) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> offset(-0.01, 0.01);  // about +-1 km around the origin
  for (const Eigen::Vector2d& origin :
       {Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(13.4050, 52.5200), Eigen::Vector2d(-70.6483, -33.4569),
        Eigen::Vector2d(18.9553, 69.6492), Eigen::Vector2d(179.995, 64.8)}) {
    for (double rotation : {0.0, 37.5}) {
      absl::StatusOr<SiteFrame> frame = SiteFrame::Create({"EPSG:4326", origin, rotation});
      ASSERT_TRUE(frame.ok()) << frame.status();
      Eigen::MatrixX2d lon_lat(200, 2);
      for (int i = 0; i < 200; ++i) lon_lat.row(i) << origin.x() + offset(rng), origin.y() + offset(rng);
      absl::StatusOr<Eigen::MatrixX2d> local = frame->ToLocal(lon_lat);
      ASSERT_TRUE(local.ok()) << local.status();
      absl::StatusOr<Eigen::MatrixX2d> back = frame->ToInput(*local);
      ASSERT_TRUE(back.ok()) << back.status();
      for (int i = 0; i < 200; ++i) {
        // Back within a millimetre: 1e-8 degrees is 1.1 mm of latitude.
        const double metres = GeodesicMetres(lon_lat.row(i).transpose(), back->row(i).transpose());
        ASSERT_LT(metres, 1e-3) << origin.transpose();
        // Local distances are true distances on the ellipsoid: within 1e-6 relative (+- 1 mm)
        // across the site.
        if (i > 0) {
          const double plane = (local->row(i) - local->row(i - 1)).norm();
          const double earth = GeodesicMetres(lon_lat.row(i).transpose(), lon_lat.row(i - 1).transpose());
          ASSERT_NEAR(plane, earth, 1e-3 + 1e-6 * earth) << origin.transpose() << " pair " << i;
        }
      }
      // The origin is (0, 0) and the local axes are turned by the rotation: a point due east
      // of the origin lies at -rotation in the local frame.
      Eigen::MatrixX2d east(1, 2);
      east << origin.x() + 0.001, origin.y();
      const Eigen::Vector2d e = frame->ToLocal(east)->row(0).transpose();
      EXPECT_NEAR(std::atan2(e.y(), e.x()) * 180 / M_PI, -rotation, 0.01);
      Eigen::MatrixX2d o(1, 2);
      o << origin.x(), origin.y();
      EXPECT_LT(frame->ToLocal(o)->row(0).norm(), 1e-6);
    }
  }
}

TEST(SiteFrame, ProjectedInputAndDeclaredLocalFrames) {
  // UTM zone 33N metres near Berlin, 109 km west of the zone's meridian: UTM's scale there is
  // 0.9996 (1 + x^2 / 2R^2) = 0.99975, so 1000 UTM metres are 1000.25 true metres in the local frame.
  absl::StatusOr<SiteFrame> utm = SiteFrame::Create({"EPSG:32633", Eigen::Vector2d(391000, 5820000), 0});
  ASSERT_TRUE(utm.ok()) << utm.status();
  Eigen::MatrixX2d p(2, 2);
  p << 391000, 5820000, 392000, 5820000;
  const Eigen::MatrixX2d local = utm->ToLocal(p).value();
  EXPECT_LT(local.row(0).norm(), 1e-6);
  const double one_km = (local.row(1) - local.row(0)).norm();
  const double x = 391000 - 500000.0, R = 6381000;
  EXPECT_NEAR(one_km, 1000 / (0.9996 * (1 + x * x / (2 * R * R))), 0.02);
  EXPECT_LT((utm->ToInput(local).value() - p).cwiseAbs().maxCoeff(), 1e-6);
  // A fleet's own frame: origin (100, 50), x axis 90 degrees from the input's.
  absl::StatusOr<SiteFrame> own = SiteFrame::Create({"local", Eigen::Vector2d(100, 50), 90});
  ASSERT_TRUE(own.ok());
  Eigen::MatrixX2d q(1, 2);
  q << 100, 60;  // 10 m along the input's y: the frame's x
  const Eigen::Vector2d l = own->ToLocal(q)->row(0).transpose();
  EXPECT_NEAR(l.x(), 10, 1e-12);
  EXPECT_NEAR(l.y(), 0, 1e-12);
  EXPECT_NEAR(own->ToInput(own->ToLocal(q).value())->row(0).y(), 60, 1e-12);
  EXPECT_FALSE(own->identity());
  EXPECT_TRUE(SiteFrame::Create({"local", Eigen::Vector2d::Zero(), 0})->identity());
  // Unknown CRS and bad numbers name the field.
  absl::StatusOr<SiteFrame> bad = SiteFrame::Create({"EPSG:999999", Eigen::Vector2d::Zero(), 0});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("frame.crs"), std::string::npos) << bad.status();
  EXPECT_NE(SiteFrame::Create({"EPSG:4326", Eigen::Vector2d(0, 95), 0}).status().message().find("frame.origin"),
            std::string::npos);
}

TEST(SiteFrame, ResolveDecidesByRequestThenGeoJsonThenCoordinates) {
  const std::vector<std::vector<Eigen::Vector2d>> lon_lat = {{{13.40, 52.52}, {13.41, 52.52}, {13.41, 52.53}}};
  const std::vector<std::vector<Eigen::Vector2d>> metres = {{{0, 0}, {120, 0}, {120, 70}}};
  std::string by;
  FrameSpec f = ResolveFrame(lon_lat, {}, "", &by).value();
  EXPECT_EQ(f.crs, "EPSG:4326");
  EXPECT_EQ(by, "coordinates");
  EXPECT_NEAR(f.origin->x(), 13.405, 1e-9);
  EXPECT_NEAR(f.origin->y(), 52.525, 1e-9);
  f = ResolveFrame(metres, {}, "", &by).value();
  EXPECT_EQ(f.crs, "local");
  EXPECT_EQ(*f.origin, Eigen::Vector2d::Zero());
  f = ResolveFrame(metres, {}, "urn:ogc:def:crs:OGC:1.3:CRS84", &by).value();
  EXPECT_EQ(f.crs, "EPSG:4326");
  EXPECT_EQ(by, "geojson");
  FrameSpec requested;
  requested.crs = "local";
  f = ResolveFrame(lon_lat, requested, "EPSG:4326", &by).value();
  EXPECT_EQ(f.crs, "local");
  EXPECT_EQ(by, "request");
}

}  // namespace
}  // namespace covplan
