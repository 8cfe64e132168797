// visgrasp's own readers of PLY, OFF, OBJ and STL. Assimp read them before; it trusts the
// counts a file declares (a PLY without end_header made it loop, counts the data did not fill
// ended on its asserts or read past its buffers), and a prechecker walking each file before it
// had to mirror assimp's parsers exactly: each difference fuzz_mesh found was a leak, an abort
// or, the last one, a write into freed memory inside the (uninstrumented) library. So these four
// formats are read here, every declared count walked against the data with bounds, and a bad
// file is one error naming the file, the field and the value. Coordinates stay in double
// precision (assimp's are 32-bit floats).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "internal/mesh_readers.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::mesh::detail {
namespace {

constexpr long long kMaxCount = 50'000'000;  // elements of one kind, or list entries
constexpr size_t kMaxHeaderBytes = 64 * 1024;

std::vector<char> ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) core::ThrowIo(path, "cannot open mesh file");
  const std::streamoff size = f.tellg();
  std::vector<char> data(size > 0 ? static_cast<size_t>(size) : 0);
  f.seekg(0);
  if (!f.read(data.data(), static_cast<std::streamsize>(data.size())))
    core::ThrowIo(path, "cannot read mesh file");
  return data;
}

// A whole token as a number (no trailing characters: "0,5" is not one).
bool ParseNumber(const std::string& t, double* value) {
  if (t.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}

// A field's name, built only for an error message (the readers name a row's field per row).
template <class F>
std::string FieldText(const F& field) {
  if constexpr (std::is_invocable_v<const F&>) {
    return field();
  } else {
    return std::string(field);
  }
}

template <class F>
long long ParseCount(const std::string& path, const F& field, const std::string& t) {
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(t.c_str(), &end, 10);
  if (t.empty() || end != t.c_str() + t.size() || errno != 0 || n < 0 || n > kMaxCount)
    core::ThrowInvalid(path, FieldText(field), t,
                       "must be a whole number in [0, " + core::ToText(kMaxCount) + "]");
  return n;
}

// `what` and `number` name the face: "face 3", "line 12".
void RequireCorners(const std::string& path, const char* what, long long number,
                    long long corners) {
  if (corners < 3)
    core::ThrowInvalid(path, std::string(what) + " " + core::ToText(number),
                       core::ToText(corners) + " corners", "a face needs at least 3");
}

// A text format holds no NUL byte (a file with one is not text; a NUL in a PLY property name
// once made two parsers read different counts).
void RejectNul(const std::string& path, const std::vector<char>& data, size_t from) {
  const auto nul =
      std::find(data.begin() + static_cast<long>(std::min(from, data.size())), data.end(), '\0');
  if (nul != data.end()) {
    core::ThrowParse(path, "byte " + core::ToText(nul - data.begin()),
                     "a NUL byte in a text file (or in a PLY header)");
  }
}

// The polygons a reader found, over the vertices it read.
struct Polygons {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<int> corners;  // every polygon's vertex indices, one polygon after another
  std::vector<int> sizes;    // corners of each polygon
  void Add(const int* index, int n) {
    corners.insert(corners.end(), index, index + n);
    sizes.push_back(n);
  }
};

// Point p inside or on the triangle (a, b, c), counter-clockwise in the plane.
bool InTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                const Eigen::Vector2d& c) {
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  return cross(b - a, p - a) >= 0 && cross(c - b, p - b) >= 0 && cross(a - c, p - c) >= 0;
}

// Ear clipping in the polygon's plane (its Newell normal), so that a concave polygon's triangles
// stay inside it; a polygon whose corners leave no ear (self-intersecting, or folded onto a line)
// gives its remaining corners as a fan, as do polygons of more than kMaxEarClipCorners corners.
void TriangulatePolygon(const std::vector<Eigen::Vector3d>& v, const int* index, int n,
                        std::vector<Eigen::Vector3i>& out) {
  auto fan = [&](const std::vector<int>& ring) {
    for (size_t k = 1; k + 1 < ring.size(); ++k)
      out.emplace_back(index[ring[0]], index[ring[k]], index[ring[k + 1]]);
  };
  if (n == 3) {
    out.emplace_back(index[0], index[1], index[2]);
    return;
  }
  std::vector<int> ring(static_cast<size_t>(n));
  std::iota(ring.begin(), ring.end(), 0);
  if (n > kMaxEarClipCorners) return fan(ring);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) centre += v[static_cast<size_t>(index[k])];
  centre /= n;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k)
    normal += (v[static_cast<size_t>(index[k])] - centre)
                  .cross(v[static_cast<size_t>(index[(k + 1) % n])] - centre);
  if (!normal.allFinite() || !(normal.norm() > 0)) return fan(ring);
  normal.normalize();
  const Eigen::Vector3d u = normal.unitOrthogonal(), w = normal.cross(u);
  std::vector<Eigen::Vector2d> p(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d d = v[static_cast<size_t>(index[k])] - centre;
    p[static_cast<size_t>(k)] = Eigen::Vector2d(d.dot(u), d.dot(w));
  }
  while (ring.size() > 3) {
    const size_t m = ring.size();
    bool clipped = false;
    // From the second corner on: a convex polygon becomes the fan from its first corner, as
    // assimp triangulated it (a non-planar quad split on the same diagonal, the same surface).
    for (size_t j = 1; j <= m && !clipped; ++j) {
      const size_t i = j % m;
      const int a = ring[(i + m - 1) % m], b = ring[i], c = ring[(i + 1) % m];
      const Eigen::Vector2d ab = p[b] - p[a], bc = p[c] - p[b];
      if (ab.x() * bc.y() - ab.y() * bc.x() <= 0) continue;  // a reflex or flat corner
      bool empty = true;
      for (const int q : ring) {
        if (q != a && q != b && q != c && InTriangle(p[q], p[a], p[b], p[c])) {
          empty = false;
          break;
        }
      }
      if (!empty) continue;
      out.emplace_back(index[a], index[b], index[c]);
      ring.erase(ring.begin() + static_cast<long>(i));
      clipped = true;
    }
    if (!clipped) break;
  }
  fan(ring);
}

// Triangulates every polygon and keeps only the vertices the triangles use, in the order they
// are first used.
void ToMesh(const Polygons& in, TriangleMesh& out) {
  std::vector<Eigen::Vector3i> triangles;
  size_t at = 0;
  for (const int n : in.sizes) {
    TriangulatePolygon(in.vertices, in.corners.data() + at, n, triangles);
    at += static_cast<size_t>(n);
  }
  std::vector<int> remap(in.vertices.size(), -1);
  out.vertices.clear();
  for (Eigen::Vector3i& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      int& r = remap[static_cast<size_t>(t[k])];
      if (r < 0) {
        r = static_cast<int>(out.vertices.size());
        out.vertices.push_back(in.vertices[static_cast<size_t>(t[k])]);
      }
      t[k] = r;
    }
  }
  out.triangles = std::move(triangles);
  out.vertex_normals.clear();
}

// ---------------------------------------------------------------------------------------- PLY

struct PlyType {
  int size = 0;  // 0: not a PLY type
  bool is_signed = false;
  bool is_float = false;
};

PlyType ParsePlyType(const std::string& t) {
  if (t == "char" || t == "int8") return {1, true, false};
  if (t == "uchar" || t == "uint8") return {1, false, false};
  if (t == "short" || t == "int16") return {2, true, false};
  if (t == "ushort" || t == "uint16") return {2, false, false};
  if (t == "int" || t == "int32") return {4, true, false};
  if (t == "uint" || t == "uint32") return {4, false, false};
  if (t == "float" || t == "float32") return {4, true, true};
  if (t == "double" || t == "float64") return {8, true, true};
  return {};
}

double DecodeBinary(const unsigned char* p, PlyType t, bool big_endian) {
  std::uint64_t raw = 0;
  for (int k = 0; k < t.size; ++k) raw = (raw << 8) | p[big_endian ? k : t.size - 1 - k];
  if (t.is_float) {
    if (t.size == 4) {
      const auto bits = static_cast<std::uint32_t>(raw);
      float f;
      std::memcpy(&f, &bits, sizeof f);
      return f;
    }
    double d;
    std::memcpy(&d, &raw, sizeof d);
    return d;
  }
  if (t.is_signed && t.size < 8 && (raw >> (8 * t.size - 1)) != 0)
    return static_cast<double>(static_cast<std::int64_t>(raw) - (std::int64_t{1} << (8 * t.size)));
  return static_cast<double>(raw);
}

struct PlyProperty {
  std::string name;
  PlyType value;  // the scalar's type, or the list's entries'
  PlyType count;  // size > 0 for a list: the type of its length
};
struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

[[noreturn]] void ThrowDataEnd(const std::string& path, const PlyElement& e, long long row) {
  core::ThrowInvalid(path, "element " + e.name, core::ToText(e.count),
                     "declared, but the data end after " + core::ToText(row) + " rows");
}

// What the elements mean, the way PLY's writers use them (and assimp read them): the element
// "vertex" with properties x, y and z; "face" with the list vertex_indices (or vertex_index);
// "tristrips" with the list vertex_indices, strips separated by -1. Other elements and
// properties are read past.
class PlyMeaning {
 public:
  PlyMeaning(const std::string& path, const std::vector<PlyElement>& elements) : path_(path) {
    for (const PlyElement& e : elements)
      if (e.name == "vertex") vertex_count_ += e.count;
  }
  // Which property of element `e` is its coordinate (0, 1, 2), its index list (3), or nothing.
  std::vector<int> Roles(const PlyElement& e) const {
    std::vector<int> roles(e.properties.size(), -1);
    int found = 0;
    for (size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      const bool list = p.count.size > 0;
      if (e.name == "vertex" && !list) {
        const int axis = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
        if (axis >= 0 && (found & (1 << axis)) == 0) roles[i] = axis, found |= 1 << axis;
      } else if ((e.name == "face" || e.name == "tristrips") && list && (found & 8) == 0 &&
                 (p.name == "vertex_indices" || (e.name == "face" && p.name == "vertex_index"))) {
        roles[i] = 3, found |= 8;
      }
    }
    if (e.name == "vertex" && e.count > 0 && (found & 7) != 7)
      core::ThrowInvalid(path_, "element vertex", "no x, y and z",
                         "the vertex element needs properties x, y and z");
    return roles;
  }
  void BeginRow(const PlyElement& e) {
    if (e.name == "vertex") out.vertices.emplace_back(0, 0, 0);
  }
  void Coordinate(int axis, double value) { out.vertices.back()[axis] = value; }
  // One value of an index list; the row ends with EndRow.
  void Index(const PlyElement& e, long long row, double value) {
    if (e.name == "tristrips" && value == -1) {
      EndStrip();
      return;
    }
    if (!(value >= 0 && value < static_cast<double>(vertex_count_) && std::floor(value) == value))
      core::ThrowInvalid(
          path_, e.name + " " + core::ToText(row) + " index", core::ToText(value),
          "must be a whole number below the vertex count " + core::ToText(vertex_count_));
    list_.push_back(static_cast<int>(value));
  }
  void EndRow(const PlyElement& e, long long row) {
    if (e.name == "face") {
      RequireCorners(path_, "face", row, static_cast<long long>(list_.size()));
      out.Add(list_.data(), static_cast<int>(list_.size()));
      list_.clear();
    } else if (e.name == "tristrips") {
      EndStrip();
    }
  }
  Polygons out;

 private:
  void EndStrip() {
    for (size_t k = 0; k + 2 < list_.size(); ++k) {
      int t[3] = {list_[k], list_[k + 1], list_[k + 2]};
      if (k % 2 == 1) std::swap(t[1], t[2]);  // every other triangle of a strip turns back
      out.Add(t, 3);
    }
    list_.clear();
  }
  const std::string& path_;
  long long vertex_count_ = 0;
  std::vector<int> list_;
};

Polygons ReadPly(const std::string& path, const std::vector<char>& data) {
  // The header: lines up to end_header, within kMaxHeaderBytes.
  size_t pos = 0;
  std::vector<std::string> lines;
  bool ended = false;
  while (pos < data.size() && pos < kMaxHeaderBytes) {
    const size_t nl =
        std::find(data.begin() + static_cast<long>(pos), data.end(), '\n') - data.begin();
    std::string line(data.begin() + static_cast<long>(pos),
                     data.begin() + static_cast<long>(std::min(nl, data.size())));
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = nl + 1;
    if (line == "end_header") {
      ended = true;
      break;
    }
    lines.push_back(line);
  }
  if (!ended)
    core::ThrowParse(path, "end_header",
                     "the PLY header has no end_header line in its first " +
                         core::ToText(std::min(data.size(), kMaxHeaderBytes)) + " bytes");
  for (size_t i = 0; i < lines.size(); ++i) {
    for (const char ch : lines[i]) {
      const auto c = static_cast<unsigned char>(ch);
      if ((c < 0x20 && c != '\t') || c >= 0x7f) {
        core::ThrowParse(
            path, "header line " + core::ToText(i + 1),
            "byte " + core::ToText(static_cast<int>(c)) + ": a PLY header is plain ASCII text");
      }
    }
  }
  std::string format;
  std::vector<PlyElement> elements;
  for (size_t i = 1; i < lines.size(); ++i) {
    std::istringstream in(lines[i]);
    std::string key;
    in >> key;
    if (key == "format") {
      in >> format;
    } else if (key == "element") {
      PlyElement e;
      std::string count;
      in >> e.name >> count;
      e.count = ParseCount(path, "element " + e.name, count);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty())
        core::ThrowParse(path, "property",
                         "header line " + core::ToText(i + 1) + ": a property before any element");
      PlyProperty p;
      std::string type;
      in >> type;
      if (type == "list") {
        std::string count_type, entry_type;
        in >> count_type >> entry_type >> p.name;
        p.count = ParsePlyType(count_type);
        p.value = ParsePlyType(entry_type);
        if (p.count.size == 0 || p.count.size == 8 || p.count.is_float || p.value.size == 0)
          core::ThrowInvalid(path, "property " + p.name, count_type + " " + entry_type,
                             "not PLY list types");
      } else {
        in >> p.name;
        p.value = ParsePlyType(type);
        if (p.value.size == 0)
          core::ThrowInvalid(path, "property " + p.name, type, "not a PLY type");
      }
      elements.back().properties.push_back(p);
    } else if (key != "comment" && key != "obj_info" && !key.empty()) {
      core::ThrowParse(path, "header",
                       "line " + core::ToText(i + 1) + ": unknown keyword '" + key + "'");
    }
  }
  if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
    core::ThrowInvalid(path, "format", format.empty() ? "(none)" : format,
                       "must be ascii, binary_little_endian or binary_big_endian");

  PlyMeaning meaning(path, elements);
  if (format == "ascii") {
    RejectNul(path, data, pos);
    // One row per line: a row that needs more values than its line holds, a line with values
    // left over, or a blank line among the rows is an error (CRLF line ends, and blank lines
    // after the last row, are fine).
    size_t at = pos;
    long long line_no = static_cast<long long>(lines.size()) + 1;  // end_header's line
    std::vector<std::string> tokens;
    auto next_row = [&](const PlyElement& e, long long row) {
      if (at < data.size()) {
        const size_t nl =
            std::find(data.begin() + static_cast<long>(at), data.end(), '\n') - data.begin();
        tokens.clear();
        for (size_t i = at; i < nl;) {  // whitespace-separated tokens of the line
          while (i < nl && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
          const size_t start = i;
          while (i < nl && !std::isspace(static_cast<unsigned char>(data[i]))) ++i;
          if (i > start) tokens.emplace_back(data.data() + start, i - start);
        }
        at = nl + 1;
        ++line_no;
        if (!tokens.empty()) return true;
        core::ThrowInvalid(path, "line " + core::ToText(line_no), "a blank line",
                           e.name + " row " + core::ToText(row) +
                               " expected there (one row per line, no blank lines)");
      }
      return false;
    };
    for (const PlyElement& e : elements) {
      const std::vector<int> roles = meaning.Roles(e);
      for (long long row = 0; row < e.count; ++row) {
        if (!next_row(e, row)) ThrowDataEnd(path, e, row);
        meaning.BeginRow(e);
        auto where = [&] {
          return e.name + " row " + core::ToText(row) + " (line " + core::ToText(line_no) + ")";
        };
        size_t k = 0;
        auto take = [&]() -> const std::string& {
          if (k >= tokens.size())
            core::ThrowInvalid(path, where(), core::ToText(tokens.size()) + " values",
                               "too few for the element's properties (one row per line)");
          return tokens[k++];
        };
        for (size_t i = 0; i < e.properties.size(); ++i) {
          const PlyProperty& p = e.properties[i];
          long long entries = 1;
          if (p.count.size > 0) {
            entries = ParseCount(
                path, [&] { return e.name + " " + p.name + " length"; }, take());
            if (roles[i] == 3 && e.name == "face") RequireCorners(path, "face", row, entries);
          }
          for (long long j = 0; j < entries; ++j) {
            const std::string& tok = take();
            double value = 0;
            if (!ParseNumber(tok, &value))
              core::ThrowInvalid(path, e.name + " " + p.name, tok, "is not a number");
            if (roles[i] == 3) {
              meaning.Index(e, row, value);
            } else if (roles[i] >= 0) {
              meaning.Coordinate(roles[i], value);
            }
          }
        }
        if (k < tokens.size())
          core::ThrowInvalid(path, where(), core::ToText(tokens.size()) + " values",
                             "more than the element's properties take (" + core::ToText(k) +
                                 "; one row per line)");
        meaning.EndRow(e, row);
      }
    }
    return std::move(meaning.out);
  }
  const bool big = format == "binary_big_endian";
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  size_t at = pos;
  for (const PlyElement& e : elements) {
    const std::vector<int> roles = meaning.Roles(e);
    for (long long row = 0; row < e.count; ++row) {
      meaning.BeginRow(e);
      for (size_t i = 0; i < e.properties.size(); ++i) {
        const PlyProperty& p = e.properties[i];
        long long entries = 1;
        if (p.count.size > 0) {
          if (at + static_cast<size_t>(p.count.size) > data.size()) ThrowDataEnd(path, e, row);
          const double length = DecodeBinary(bytes + at, p.count, big);
          if (length < 0 || length > static_cast<double>(kMaxCount))
            core::ThrowInvalid(path, e.name + " " + p.name + " length", core::ToText(length),
                               "must be in [0, " + core::ToText(kMaxCount) + "]");
          entries = static_cast<long long>(length);
          at += static_cast<size_t>(p.count.size);
          if (roles[i] == 3 && e.name == "face") RequireCorners(path, "face", row, entries);
        }
        const size_t need = static_cast<size_t>(entries) * static_cast<size_t>(p.value.size);
        if (need > data.size() - std::min(at, data.size())) ThrowDataEnd(path, e, row);
        if (roles[i] >= 0) {
          for (long long j = 0; j < entries; ++j) {
            const double value =
                DecodeBinary(bytes + at + static_cast<size_t>(j * p.value.size), p.value, big);
            if (roles[i] == 3) {
              meaning.Index(e, row, value);
            } else {
              meaning.Coordinate(roles[i], value);
            }
          }
        }
        at += need;
      }
      meaning.EndRow(e, row);
    }
  }
  return std::move(meaning.out);
}

// ---------------------------------------------------------------------------------------- OFF

// OFF: "OFF" (or COFF, NOFF, ...), the vertex, face and edge counts, a line per vertex (three
// coordinates first), a line per face (its size, then that many vertex indices); # comments.
Polygons ReadOff(const std::string& path, const std::vector<char>& data) {
  RejectNul(path, data, 0);
  std::istringstream in(std::string(data.begin(), data.end()));
  std::vector<std::string> rows;
  std::string line;
  while (std::getline(in, line)) {
    const size_t c = line.find('#');
    if (c != std::string::npos) line.resize(c);
    if (line.find_first_not_of(" \t\r") != std::string::npos) rows.push_back(line);
  }
  std::vector<std::string> head;
  size_t next_row = 0;
  {
    std::istringstream first(rows.empty() ? std::string() : rows[0]);
    std::string keyword, t;
    first >> keyword;
    if (keyword.size() < 3 || keyword.compare(keyword.size() - 3, 3, "OFF") != 0)
      core::ThrowInvalid(path, "keyword", keyword.empty() ? "(none)" : keyword,
                         "an OFF file begins with OFF (or COFF, NOFF, ...)");
    while (first >> t) head.push_back(t);
    next_row = 1;
    if (head.empty() && rows.size() > 1) {
      std::istringstream second(rows[1]);
      while (second >> t) head.push_back(t);
      next_row = 2;
    }
  }
  if (head.size() < 2) core::ThrowParse(path, "counts", "no vertex and face counts after OFF");
  const long long nv = ParseCount(path, "vertex count", head[0]);
  const long long nf = ParseCount(path, "face count", head[1]);
  if (static_cast<long long>(rows.size() - next_row) < nv + nf)
    core::ThrowInvalid(path, "vertex and face counts", head[0] + " " + head[1],
                       "declared, but the file has " + core::ToText(rows.size() - next_row) +
                           " vertex and face lines");
  Polygons out;
  out.vertices.reserve(static_cast<size_t>(nv));
  for (long long v = 0; v < nv; ++v) {
    std::istringstream row(rows[next_row + static_cast<size_t>(v)]);
    std::string t;
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k) {
      if (!(row >> t) || !ParseNumber(t, &x[k]))
        core::ThrowInvalid(path, "vertex " + core::ToText(v), t,
                           "needs three numbers as coordinates");
    }
    out.vertices.push_back(x);
  }
  std::vector<int> face;
  for (long long f = 0; f < nf; ++f) {
    std::istringstream row(rows[next_row + static_cast<size_t>(nv + f)]);
    std::string n;
    row >> n;
    const long long k = ParseCount(
        path, [&] { return "face " + core::ToText(f) + " size"; }, n);
    RequireCorners(path, "face", f, k);
    face.clear();
    for (long long j = 0; j < k; ++j) {
      std::string idx;
      if (!(row >> idx))
        core::ThrowInvalid(path, "face " + core::ToText(f), core::ToText(k),
                           "vertices declared, fewer given");
      const long long i = ParseCount(
          path, [&] { return "face " + core::ToText(f) + " index"; }, idx);
      if (i >= nv)
        core::ThrowInvalid(path, "face " + core::ToText(f) + " index", idx,
                           "must be below the vertex count " + core::ToText(nv));
      face.push_back(static_cast<int>(i));
    }
    out.Add(face.data(), static_cast<int>(face.size()));
  }
  return out;
}

// ---------------------------------------------------------------------------------------- OBJ

// OBJ: `v x y z [w | r g b]`, `f a b c ...` with a, b, c of the forms i, i/t, i//n, i/t/n (1-based,
// or negative: relative to the vertices so far), `l` and `p` (checked, dropped); every other
// statement (vn, vt, o, g, s, usemtl, mtllib, ...) is read past. Coordinates must be numbers
// ("0,5" is not one), indices must name vertices. One pass over the bytes (a 40 000-line YCB
// mesh in a few milliseconds).
Polygons ReadObj(const std::string& path, std::vector<char> data) {
  RejectNul(path, data, 0);
  data.push_back('\0');  // strtod and strtoll stop at it
  const char* p = data.data();
  const char* const end = p + data.size() - 1;
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  auto token_end = [&](const char* q) { return q >= end || blank(*q) || *q == '\n' || *q == '#'; };
  auto token = [&](const char* q, const char* eol) {
    const char* t = q;
    while (t < eol && !blank(*t)) ++t;
    return q < eol ? std::string(q, t) : std::string("(nothing)");
  };
  Polygons out;
  long long line = 0;
  // (line, index as written) of every face corner; positive ones are checked at the end, when
  // the number of vertices is known.
  std::vector<std::pair<long long, long long>> refs;
  std::vector<int> face;
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (eol == nullptr) eol = end;
    while (p < eol && blank(*p)) ++p;
    const char kind = p < eol ? p[0] : '\0';
    const bool statement = (kind == 'v' || kind == 'f' || kind == 'l' || kind == 'p') &&
                           (p + 1 >= eol || blank(p[1]) || p[1] == '#');
    if (statement && kind == 'v') {
      const char* q = p + 1;
      Eigen::Vector3d x;
      for (int k = 0; k < 3; ++k) {
        while (q < eol && blank(*q)) ++q;
        char* stop = nullptr;
        // strtod would skip other white space, a line end too, and read the next line's number.
        x[k] = q < eol && !std::isspace(static_cast<unsigned char>(*q)) ? std::strtod(q, &stop) : 0;
        if (stop == nullptr || stop == q || stop > eol || !token_end(stop))
          core::ThrowInvalid(path, "line " + core::ToText(line), token(q, eol),
                             "is not a number (a vertex needs 3 coordinates)");
        q = stop;
      }
      out.vertices.push_back(x);
    } else if (statement) {
      const char* q = p + 1;
      face.clear();
      while (true) {
        while (q < eol && blank(*q)) ++q;
        if (q >= eol || *q == '#') break;
        char* stop = nullptr;
        errno = 0;
        const long long i =
            std::isspace(static_cast<unsigned char>(*q)) ? 0 : std::strtoll(q, &stop, 10);
        if (stop == nullptr || stop == q || stop > eol || errno != 0 ||
            !(token_end(stop) || *stop == '/'))
          core::ThrowInvalid(path, "line " + core::ToText(line), token(q, eol),
                             "is not a vertex index");
        const long long seen = static_cast<long long>(out.vertices.size());
        if (i == 0 || i < -seen || i > kMaxCount)
          core::ThrowInvalid(path, "line " + core::ToText(line), core::ToText(i),
                             "must name one of the " + core::ToText(seen) + " vertices before it");
        if (i > 0) refs.emplace_back(line, i);
        face.push_back(static_cast<int>(i > 0 ? i - 1 : seen + i));
        q = stop;
        while (q < eol && !blank(*q)) ++q;  // the /texture/normal parts
      }
      const int corners = static_cast<int>(face.size());
      if (kind == 'f') {
        RequireCorners(path, "line", line, corners);
        out.Add(face.data(), corners);
      } else if (corners < (kind == 'l' ? 2 : 1)) {
        core::ThrowInvalid(path, "line " + core::ToText(line), core::ToText(corners) + " vertices",
                           kind == 'l' ? "a line needs at least 2" : "points need at least 1");
      }
    }
    p = eol + 1;
  }
  const long long vertices = static_cast<long long>(out.vertices.size());
  for (const auto& [ln, i] : refs) {
    if (i > vertices)
      core::ThrowInvalid(path, "line " + core::ToText(ln), core::ToText(i),
                         "must name one of the " + core::ToText(vertices) + " vertices");
  }
  return out;
}

// ---------------------------------------------------------------------------------------- STL

// Binary STL: an 80-byte header, a 32-bit triangle count, 50 bytes a triangle (a normal, three
// corners as 32-bit floats, a 16-bit attribute); a file of exactly that size is binary even
// when its header begins with "solid", as many exporters write it. Otherwise ASCII:
// solid name / facet normal n n n / outer loop / vertex x y z (3 or more) / endloop / endfacet
// / endsolid name, in any layout of white space except that a solid's name (on solid and
// endsolid) runs to the end of its line.
Polygons ReadStl(const std::string& path, const std::vector<char>& data) {
  Polygons out;
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    for (int k = 3; k >= 0; --k) n = (n << 8) | static_cast<unsigned char>(data[80 + k]);
    if (84 + 50 * static_cast<std::uint64_t>(n) == data.size()) {
      if (n > kMaxCount)
        core::ThrowInvalid(path, "triangle count", core::ToText(n),
                           "must be at most " + core::ToText(kMaxCount));
      const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
      const PlyType f32{4, true, true};
      for (std::uint32_t t = 0; t < n; ++t) {
        int corner[3];
        for (int c = 0; c < 3; ++c) {
          Eigen::Vector3d x;
          for (int k = 0; k < 3; ++k)
            x[k] = DecodeBinary(bytes + 84 + 50 * static_cast<size_t>(t) + 12 * (c + 1) + 4 * k,
                                f32, false);
          corner[c] = static_cast<int>(out.vertices.size());
          out.vertices.push_back(x);
        }
        out.Add(corner, 3);
      }
      return out;
    }
  }
  RejectNul(path, data, 0);
  size_t at = 0;
  long long line = 1;
  auto next = [&](std::string* word) {  // the next whitespace-separated word, and its line
    while (at < data.size() && std::isspace(static_cast<unsigned char>(data[at]))) {
      if (data[at] == '\n') ++line;
      ++at;
    }
    const size_t start = at;
    while (at < data.size() && !std::isspace(static_cast<unsigned char>(data[at]))) ++at;
    word->assign(data.data() + start, at - start);
    return at > start;
  };
  auto rest_of_line = [&] {
    while (at < data.size() && data[at] != '\n') ++at;
  };
  std::string word;
  if (!next(&word) || word != "solid")
    core::ThrowParse(path, "solid",
                     "neither a binary STL (84 + 50 bytes a triangle, " +
                         core::ToText(data.size()) +
                         " bytes given) nor an ASCII one (it begins with 'solid')");
  rest_of_line();  // the solid's name
  std::vector<int> facet;
  bool in_facet = false;
  long long facets = 0;
  while (next(&word)) {
    const long long word_line = line;
    auto where = [&] { return "line " + core::ToText(word_line); };
    if (word == "solid" || word == "endsolid") {
      if (in_facet) core::ThrowParse(path, where(), "'" + word + "' inside a facet");
      rest_of_line();
    } else if (word == "facet") {
      if (in_facet) core::ThrowParse(path, where(), "a facet inside a facet");
      in_facet = true;
      facet.clear();
      std::string normal;  // normal nx ny nz: checked, then dropped (normals are recomputed)
      double value = 0;
      if (!next(&normal) || normal != "normal")
        core::ThrowParse(path, where(), "'facet' must be followed by 'normal' and 3 numbers");
      for (int k = 0; k < 3; ++k) {
        if (!next(&normal) || !ParseNumber(normal, &value))
          core::ThrowInvalid(path, where(), normal.empty() ? "(nothing)" : normal.substr(0, 40),
                             "is not a number (a facet normal has 3)");
      }
    } else if (word == "outer") {
      if (!in_facet) core::ThrowParse(path, where(), "'outer' outside a facet");
      if (!next(&word) || word != "loop")
        core::ThrowParse(path, where(), "'outer' must be followed by 'loop'");
    } else if (word == "endloop") {
      if (!in_facet) core::ThrowParse(path, where(), "'endloop' outside a facet");
    } else if (word == "vertex") {
      if (!in_facet) core::ThrowParse(path, where(), "a vertex outside a facet");
      Eigen::Vector3d x;
      for (int k = 0; k < 3; ++k) {
        std::string number;
        if (!next(&number) || !ParseNumber(number, &x[k]))
          core::ThrowInvalid(path, where(), number.empty() ? "(nothing)" : number.substr(0, 40),
                             "is not a number (a vertex needs 3 coordinates)");
      }
      if (out.vertices.size() >= static_cast<size_t>(kMaxCount))
        core::ThrowInvalid(path, "vertices", core::ToText(out.vertices.size()),
                           "more than " + core::ToText(kMaxCount));
      facet.push_back(static_cast<int>(out.vertices.size()));
      out.vertices.push_back(x);
    } else if (word == "endfacet") {
      if (!in_facet) core::ThrowParse(path, where(), "'endfacet' outside a facet");
      RequireCorners(path, "facet", facets, static_cast<long long>(facet.size()));
      out.Add(facet.data(), static_cast<int>(facet.size()));
      in_facet = false;
      ++facets;
    } else {
      core::ThrowParse(path, where(), "'" + word.substr(0, 40) + "': not an STL keyword");
    }
  }
  if (in_facet) core::ThrowParse(path, "facet " + core::ToText(facets), "the file ends inside it");
  return out;
}

}  // namespace

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

bool ReadOwnFormat(const std::string& path, TriangleMesh& out) {
  const std::string ext = LowerExtension(path);
  if (ext != ".ply" && ext != ".off" && ext != ".obj" && ext != ".stl") {
    // A PLY by its magic line whatever the name; anything else is assimp's.
    char magic[5] = {};
    std::ifstream(path, std::ios::binary).read(magic, 5);
    if (std::memcmp(magic, "ply\n", 4) != 0 && std::memcmp(magic, "ply\r\n", 5) != 0) return false;
  }
  const std::vector<char> data = ReadAll(path);
  auto starts = [&](const char* magic) {
    const size_t n = std::strlen(magic);
    return data.size() >= n && std::memcmp(data.data(), magic, n) == 0;
  };
  Polygons polygons;
  if (starts("ply\n") || starts("ply\r\n")) {
    polygons = ReadPly(path, data);
  } else if (ext == ".ply") {
    core::ThrowParse(path, "magic", "a PLY file must begin with the line 'ply'");
  } else if (ext == ".off") {
    polygons = ReadOff(path, data);
  } else if (ext == ".obj") {
    polygons = ReadObj(path, data);
  } else {
    polygons = ReadStl(path, data);
  }
  ToMesh(polygons, out);
  return true;
}

}  // namespace visgrasp::mesh::detail
