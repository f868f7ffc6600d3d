// The versioned binary form of an AnnulusMap:
//   "COVPLMAP" | u32 version | u64 payload size | payload | u64 FNV-1a of the payload
// Payload (little-endian, as written by this machine): frame, modulus, distortion, counts, stage
// timings, then the arrays V (canonical), F, boundary labels, annulus image, rectangle x and y,
// cut shifts; from version 2 the chart's face count, the face parts, the sweep coordinates and
// the narrow parts; from version 3 the slits (region with several obstacles), from version 4 each
// slit's certified radius bracket. Versions 1 (no narrow parts), 2 (no slits) and 3 (slits without
// brackets: read as (0, 1), nothing certified) are read too.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "conformal/map_state.h"
#include "covplan/mesh/mesh_io.h"

namespace covplan {
namespace {

constexpr char kMagic[8] = {'C', 'O', 'V', 'P', 'L', 'M', 'A', 'P'};
constexpr uint32_t kVersion = 4;

uint64_t Fnv1a(std::string_view bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

class Writer {
 public:
  template <typename T>
  void Put(const T& value) {
    out_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  template <typename T>
  void PutArray(const T* data, size_t n) {
    Put<uint64_t>(n);
    out_.append(reinterpret_cast<const char*>(data), n * sizeof(T));
  }
  void PutString(const std::string& s) { PutArray(s.data(), s.size()); }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  template <typename T>
  bool Get(T& value) {
    if (in_.size() - pos_ < sizeof value) return false;
    std::memcpy(&value, in_.data() + pos_, sizeof value);
    pos_ += sizeof value;
    return true;
  }
  // Reads a length-prefixed array that must hold exactly `expected` elements (any when -1).
  template <typename T>
  bool GetArray(T* data, int64_t expected) {
    uint64_t n = 0;
    if (!Get(n) || (expected >= 0 && n != static_cast<uint64_t>(expected))) return false;
    if ((in_.size() - pos_) / sizeof(T) < n) return false;
    std::memcpy(data, in_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
    return true;
  }
  bool GetString(std::string& s) {
    uint64_t n = 0;
    if (!Get(n) || in_.size() - pos_ < n) return false;
    s.assign(in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool done() const { return pos_ == in_.size(); }

 private:
  std::string_view in_;
  size_t pos_ = 0;
};

void PutStats(Writer& w, const DistortionStats& d) {
  w.Put(d.mean);
  w.Put(d.p95);
  w.Put(d.max);
  w.Put<int64_t>(d.flipped);
}

bool GetStats(Reader& r, DistortionStats& d) {
  int64_t flipped = 0;
  const bool ok = r.Get(d.mean) && r.Get(d.p95) && r.Get(d.max) && r.Get(flipped);
  d.flipped = static_cast<int>(flipped);
  return ok;
}

}  // namespace

std::string AnnulusMap::Serialize() const {
  const State& s = *state_;
  Writer w;
  w.Put(s.frame.origin.x());
  w.Put(s.frame.origin.y());
  w.Put(s.frame.cos_angle);
  w.Put(s.frame.sin_angle);
  w.Put(s.frame.scale);
  w.Put(s.stats.modulus.value);
  w.Put(s.stats.modulus.lower);
  w.Put(s.stats.modulus.upper);
  PutStats(w, s.stats.distortion);
  PutStats(w, s.stats.before_correction);
  w.Put<int64_t>(s.stats.split_triangles);
  w.Put<int64_t>(s.stats.cut_length);
  w.Put(s.stats.seconds);
  w.Put<uint64_t>(s.stats.stages.size());
  for (const auto& [name, seconds] : s.stats.stages) {
    w.PutString(name);
    w.Put(seconds);
  }
  const int64_t nv = s.mesh.V.rows(), nf = s.mesh.F.rows();
  w.Put(nv);
  w.Put(nf);
  w.PutArray(s.mesh.V.data(), 2 * nv);
  w.PutArray(s.mesh.F.data(), 3 * nf);
  w.PutArray(s.boundary_label.data(), nv);
  w.PutArray(s.annulus.data(), 2 * nv);
  w.PutArray(s.rect_x.data(), nv);
  w.PutArray(s.rect_y.data(), nv);
  w.PutArray(s.cut_shift.data(), 3 * nf);
  w.Put<int64_t>(s.main_faces);
  w.PutArray(s.face_part.data(), nf);
  w.PutArray(s.sweep.data(), nv);
  w.Put<uint64_t>(s.parts.size());
  for (const NarrowPart& p : s.parts) {
    w.Put<int32_t>(p.ring);
    w.Put(p.angle_start);
    w.Put(p.angle_end);
    w.Put(p.location.x());
    w.Put(p.location.y());
    w.Put(p.width);
    w.Put(p.depth);
    w.Put<int64_t>(p.triangles);
  }
  w.Put<uint64_t>(s.slits.size());
  for (const Slit& slit : s.slits) {
    w.Put<int32_t>(slit.obstacle);
    w.Put(slit.radius);
    w.Put(slit.angle_from);
    w.Put(slit.angle_to);
    w.Put(slit.radius_lower);
    w.Put(slit.radius_upper);
  }

  std::string out(kMagic, sizeof kMagic);
  out.append(reinterpret_cast<const char*>(&kVersion), sizeof kVersion);
  const uint64_t size = w.str().size();
  out.append(reinterpret_cast<const char*>(&size), sizeof size);
  out += w.str();
  const uint64_t checksum = Fnv1a(w.str());
  out.append(reinterpret_cast<const char*>(&checksum), sizeof checksum);
  return out;
}

absl::StatusOr<AnnulusMap> AnnulusMap::Deserialize(std::string_view bytes) {
  constexpr size_t kHeader = sizeof kMagic + sizeof(uint32_t) + sizeof(uint64_t);
  if (bytes.size() < kHeader + sizeof(uint64_t) || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return absl::InvalidArgumentError("map file: not a covplan map (bad magic)");
  }
  uint32_t version = 0;
  uint64_t size = 0;
  std::memcpy(&version, bytes.data() + sizeof kMagic, sizeof version);
  std::memcpy(&size, bytes.data() + sizeof kMagic + sizeof version, sizeof size);
  if (version < 1 || version > kVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("map file: version ", version, " is not supported (this build reads ", kVersion, ")"));
  }
  if (bytes.size() != kHeader + size + sizeof(uint64_t)) {
    return absl::InvalidArgumentError("map file: truncated or has trailing bytes");
  }
  const std::string_view payload = bytes.substr(kHeader, size);
  uint64_t checksum = 0;
  std::memcpy(&checksum, bytes.data() + kHeader + size, sizeof checksum);
  if (checksum != Fnv1a(payload)) return absl::DataLossError("map file: checksum mismatch");

  auto state = std::make_unique<State>();
  State& s = *state;
  Reader r(payload);
  int64_t split = 0, cut = 0, nv = 0, nf = 0;
  uint64_t n_stages = 0;
  bool ok = r.Get(s.frame.origin.x()) && r.Get(s.frame.origin.y()) && r.Get(s.frame.cos_angle) &&
            r.Get(s.frame.sin_angle) && r.Get(s.frame.scale) && r.Get(s.stats.modulus.value) &&
            r.Get(s.stats.modulus.lower) && r.Get(s.stats.modulus.upper) && GetStats(r, s.stats.distortion) &&
            GetStats(r, s.stats.before_correction) && r.Get(split) && r.Get(cut) && r.Get(s.stats.seconds) &&
            r.Get(n_stages) && n_stages < 1000;
  for (uint64_t i = 0; ok && i < n_stages; ++i) {
    std::string name;
    double seconds = 0;
    ok = r.GetString(name) && r.Get(seconds);
    s.stats.stages.emplace_back(name, seconds);
  }
  ok = ok && r.Get(nv) && r.Get(nf) && nv >= 3 && nf >= 1 && nv < (1ll << 31) && nf < (1ll << 31) &&
       static_cast<uint64_t>(nv) * 64 <= size && static_cast<uint64_t>(nf) * 12 <= size;
  if (!ok) return absl::InvalidArgumentError("map file: malformed header fields");
  s.mesh.V.resize(nv, 2);
  s.mesh.F.resize(nf, 3);
  s.boundary_label.resize(nv);
  s.annulus.resize(nv, 2);
  s.rect_x.resize(nv);
  s.rect_y.resize(nv);
  s.cut_shift.resize(nf, 3);
  ok = r.GetArray(s.mesh.V.data(), 2 * nv) && r.GetArray(s.mesh.F.data(), 3 * nf) &&
       r.GetArray(s.boundary_label.data(), nv) && r.GetArray(s.annulus.data(), 2 * nv) &&
       r.GetArray(s.rect_x.data(), nv) && r.GetArray(s.rect_y.data(), nv) && r.GetArray(s.cut_shift.data(), 3 * nf);
  s.main_faces = static_cast<int>(nf);
  s.face_part.assign(nf, -1);
  s.sweep = Eigen::VectorXd::Constant(nv, std::numeric_limits<double>::quiet_NaN());
  if (ok && version >= 2) {
    int64_t main_faces = 0;
    uint64_t n_parts = 0;
    ok = r.Get(main_faces) && main_faces >= 1 && main_faces <= nf && r.GetArray(s.face_part.data(), nf) &&
         r.GetArray(s.sweep.data(), nv) && r.Get(n_parts) && n_parts <= static_cast<uint64_t>(nf);
    s.main_faces = static_cast<int>(main_faces);
    for (uint64_t i = 0; ok && i < n_parts; ++i) {
      NarrowPart p;
      int32_t ring = 0;
      int64_t triangles = 0;
      ok = r.Get(ring) && r.Get(p.angle_start) && r.Get(p.angle_end) && r.Get(p.location.x()) &&
           r.Get(p.location.y()) && r.Get(p.width) && r.Get(p.depth) && r.Get(triangles) &&
           (ring == kInner || ring == kOuter);
      p.ring = ring;
      p.triangles = static_cast<int>(triangles);
      s.parts.push_back(p);
    }
    for (int64_t f = 0; ok && f < nf; ++f) {
      const int part = s.face_part[f];
      ok = (f < main_faces) ? part == -1 : part >= 0 && part < static_cast<int>(n_parts);
    }
  }
  if (ok && version >= 3) {
    uint64_t n_slits = 0;
    ok = r.Get(n_slits) && n_slits <= static_cast<uint64_t>(kMaxObstacles);
    for (uint64_t i = 0; ok && i < n_slits; ++i) {
      Slit slit;
      int32_t obstacle = 0;
      ok = r.Get(obstacle) && r.Get(slit.radius) && r.Get(slit.angle_from) && r.Get(slit.angle_to) && obstacle >= 1 &&
           obstacle <= kMaxObstacles && std::isfinite(slit.radius) && slit.radius > 0 && slit.radius < 1 &&
           std::isfinite(slit.angle_from) && std::isfinite(slit.angle_to);
      if (ok && version >= 4) {
        ok = r.Get(slit.radius_lower) && r.Get(slit.radius_upper) && slit.radius_lower >= 0 &&
             slit.radius_lower <= slit.radius && slit.radius <= slit.radius_upper && slit.radius_upper <= 1;
      }
      slit.obstacle = obstacle;
      s.slits.push_back(slit);
    }
  }
  ok = ok && r.done();
  if (!ok) return absl::InvalidArgumentError("map file: malformed arrays");
  for (int label : s.boundary_label) {
    if (label < 0 || label >= kFirstSlit + static_cast<int>(s.slits.size())) {
      return absl::InvalidArgumentError(absl::StrCat("map file: boundary label ", label, " out of range"));
    }
  }
  if (s.mesh.F.minCoeff() < 0 || s.mesh.F.maxCoeff() >= nv) {
    return absl::InvalidArgumentError("map file: face index out of range");
  }
  s.stats.split_triangles = static_cast<int>(split);
  s.stats.cut_length = static_cast<int>(cut);
  s.stats.vertices = static_cast<int>(nv);
  s.stats.triangles = static_cast<int>(nf);
  s.stats.narrow_parts = static_cast<int>(s.parts.size());
  s.BuildIndexes();
  return AnnulusMap(std::move(state));
}

absl::Status AnnulusMap::Save(const std::string& path) const { return WriteFile(path, Serialize()); }

absl::StatusOr<AnnulusMap> AnnulusMap::Load(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  return Deserialize(*bytes);
}

}  // namespace covplan
