#include "covplan/mesh/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

// Splits text into lines with their 1-based numbers, dropping comments and blank lines.
std::vector<std::pair<int, std::string>> ContentLines(std::string_view text) {
  std::vector<std::pair<int, std::string>> lines;
  int number = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    ++number;
    std::string line(text.substr(pos, end - pos));
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.resize(hash);
    // The tokenizer's whitespace (isspace): a line of only \v or \f is blank too.
    if (line.find_first_not_of(" \t\r\v\f") != std::string::npos) lines.emplace_back(number, line);
    pos = end + 1;
  }
  return lines;
}

std::vector<std::string> Tokens(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

bool ParseDouble(const std::string& s, double& out) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

bool ParseInt(const std::string& s, long& out) {
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end;
}

absl::Status LineError(absl::string_view format, int line, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(format, " line ", line, ": ", problem));
}

// Reads "x y [z]" into a vertex row; z must be 0 for a planar mesh.
absl::Status ParseVertex(absl::string_view format, int line, const std::vector<std::string>& t, size_t first,
                         Eigen::MatrixX2d& V, int row) {
  if (t.size() < first + 2) return LineError(format, line, "a vertex needs x and y");
  double xyz[3] = {0, 0, 0};
  for (size_t k = 0; k < 3 && first + k < t.size(); ++k) {
    if (!ParseDouble(t[first + k], xyz[k])) return LineError(format, line, "vertex coordinate is not a number");
  }
  if (!std::isfinite(xyz[0]) || !std::isfinite(xyz[1])) {
    return LineError(format, line, "vertex coordinate is not finite");
  }
  if (xyz[2] != 0.0) return LineError(format, line, "z is not 0: only planar meshes are supported");
  V(row, 0) = xyz[0];
  V(row, 1) = xyz[1];
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TriMesh> ParseOff(std::string_view text) {
  const auto lines = ContentLines(text);
  if (lines.empty()) return absl::InvalidArgumentError("OFF: empty file");
  size_t li = 0;
  std::vector<std::string> header = Tokens(lines[0].second);
  if (header.empty() || header[0] != "OFF") {
    return absl::InvalidArgumentError("OFF: the file must start with 'OFF'");
  }
  header.erase(header.begin());
  if (header.empty()) {
    if (lines.size() < 2) return absl::InvalidArgumentError("OFF: missing the counts line");
    header = Tokens(lines[++li].second);
  }
  long nv = 0, nf = 0, ne = 0;
  if (header.size() < 2 || !ParseInt(header[0], nv) || !ParseInt(header[1], nf) ||
      (header.size() > 2 && !ParseInt(header[2], ne)) || nv < 0 || nf < 0) {
    return LineError("OFF", lines[li].first, "expected the counts 'vertices faces edges'");
  }
  if (lines.size() < li + 1 + nv + nf) {
    return absl::InvalidArgumentError(
        absl::StrCat("OFF: the header announces ", nv, " vertices and ", nf, " faces but the file ends early"));
  }
  TriMesh mesh;
  mesh.V.resize(nv, 2);
  mesh.F.resize(nf, 3);
  for (long v = 0; v < nv; ++v) {
    const auto& [number, line] = lines[++li];
    if (absl::Status s = ParseVertex("OFF", number, Tokens(line), 0, mesh.V, v); !s.ok()) return s;
  }
  for (long f = 0; f < nf; ++f) {
    const auto& [number, line] = lines[++li];
    const std::vector<std::string> t = Tokens(line);
    long n = 0;
    if (t.empty() || !ParseInt(t[0], n)) return LineError("OFF", number, "expected a face");
    if (n != 3)
      return LineError("OFF", number, absl::StrCat("face has ", n, " vertices: only triangles are supported"));
    if (t.size() < 4) return LineError("OFF", number, "face lists fewer than 3 vertices");
    for (int k = 0; k < 3; ++k) {
      long idx = 0;
      if (!ParseInt(t[1 + k], idx)) return LineError("OFF", number, "face index is not an integer");
      if (idx < 0 || idx >= nv) {
        return LineError("OFF", number, absl::StrCat("face index ", idx, " is outside 0..", nv - 1));
      }
      mesh.F(f, k) = static_cast<int>(idx);
    }
  }
  return mesh;
}

absl::StatusOr<TriMesh> ParseObj(std::string_view text) {
  std::vector<Eigen::RowVector2d> vertices;
  std::vector<Eigen::RowVector3i> faces;
  Eigen::MatrixX2d one(1, 2);
  std::vector<std::pair<int, std::vector<long>>> raw_faces;
  for (const auto& [number, line] : ContentLines(text)) {
    const std::vector<std::string> t = Tokens(line);
    if (t.empty()) continue;  // only characters the tokenizer skips (a vertical tab): found by fuzzing
    if (t[0] == "v") {
      if (absl::Status s = ParseVertex("OBJ", number, t, 1, one, 0); !s.ok()) return s;
      vertices.push_back(one.row(0));
    } else if (t[0] == "f") {
      if (t.size() != 4) {
        return LineError("OBJ", number,
                         absl::StrCat("face has ", t.size() - 1, " vertices: only triangles are supported"));
      }
      std::vector<long> idx;
      for (size_t k = 1; k < 4; ++k) {
        long i = 0;
        if (!ParseInt(t[k].substr(0, t[k].find('/')), i) || i == 0) {
          return LineError("OBJ", number, "face index is not a non-zero integer");
        }
        idx.push_back(i);
      }
      raw_faces.emplace_back(number, idx);
    }
    // Other records (vt, vn, g, o, s, usemtl, mtllib) carry nothing a planar mesh needs.
  }
  TriMesh mesh;
  const long nv = static_cast<long>(vertices.size());
  mesh.V.resize(nv, 2);
  for (long v = 0; v < nv; ++v) mesh.V.row(v) = vertices[v];
  mesh.F.resize(raw_faces.size(), 3);
  for (size_t f = 0; f < raw_faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      long i = raw_faces[f].second[k];
      i = i > 0 ? i - 1 : nv + i;  // negative indices count back from the last vertex
      if (i < 0 || i >= nv) {
        return LineError("OBJ", raw_faces[f].first,
                         absl::StrCat("face index ", raw_faces[f].second[k], " refers to no vertex"));
      }
      mesh.F(f, k) = static_cast<int>(i);
    }
  }
  return mesh;
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open file"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

absl::StatusOr<TriMesh> ReadMeshFile(const std::string& path) {
  std::string ext = path.substr(path.find_last_of('.') == std::string::npos ? path.size() : path.find_last_of('.'));
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  absl::StatusOr<std::string> text = ReadFile(path);
  if (!text.ok()) return text.status();
  if (ext == ".off") return ParseOff(*text);
  if (ext == ".obj") return ParseObj(*text);
  return absl::InvalidArgumentError(absl::StrCat(path, ": unknown mesh format (expected .off or .obj)"));
}

std::string FormatOff(const TriMesh& mesh, const std::string& comment) {
  std::string out = "OFF\n";
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) out += "# " + line + "\n";
  out += absl::StrCat(mesh.V.rows(), " ", mesh.F.rows(), " 0\n");
  char buffer[96];
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    std::snprintf(buffer, sizeof buffer, "%.17g %.17g 0\n", mesh.V(v, 0), mesh.V(v, 1));
    out += buffer;
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    out += absl::StrCat("3 ", mesh.F(f, 0), " ", mesh.F(f, 1), " ", mesh.F(f, 2), "\n");
  }
  return out;
}

absl::Status WriteFile(const std::string& path, std::string_view contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrCat(path, ": cannot open for writing"));
  out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  if (!out) return absl::DataLossError(absl::StrCat(path, ": write failed"));
  return absl::OkStatus();
}

}  // namespace covplan
