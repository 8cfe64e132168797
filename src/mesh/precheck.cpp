// Structural checks of PLY, OFF and OBJ files before assimp reads them. Assimp trusts the
// counts a file declares: a PLY without end_header makes it loop, counts that the data do not
// fill end on its internal asserts (abort) or read past its buffers (SIGSEGV). Here every
// declared element is walked against the data, with bounds, so that a bad file is one error
// naming the file, the field and the value.
#include "internal/mesh_precheck.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "visgrasp/core/error.hpp"

namespace visgrasp::mesh::detail {
namespace {

constexpr long long kMaxCount = 50'000'000;  // elements of one kind, or list entries
constexpr size_t kMaxHeaderBytes = 64 * 1024;

std::vector<char> ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) core::ThrowIo(path, "cannot open mesh file");
  return std::vector<char>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// A whole token as a number (no trailing characters: "0,5" is not one).
bool IsNumber(const std::string& t) {
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}

long long ParseCount(const std::string& path, const std::string& field, const std::string& t) {
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(t.c_str(), &end, 10);
  if (t.empty() || end != t.c_str() + t.size() || errno != 0 || n < 0 || n > kMaxCount)
    core::ThrowInvalid(path, field, t,
                       "must be a whole number in [0, " + core::ToText(kMaxCount) + "]");
  return n;
}

// Assimp's triangulation asserts on a face of fewer than 3 corners.
void RequireCorners(const std::string& path, const std::string& field, long long corners) {
  if (corners < 3)
    core::ThrowInvalid(path, field, core::ToText(corners) + " corners", "a face needs at least 3");
}

int PlyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name;
  int size = 0;        // scalar size, or the list's entry size
  int count_size = 0;  // > 0 for a list: the size of its length
  bool count_signed = false;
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

long long ReadUnsigned(const unsigned char* p, int size, bool big_endian, bool is_signed) {
  std::uint64_t v = 0;
  for (int k = 0; k < size; ++k) {
    const int byte = big_endian ? k : size - 1 - k;
    v = (v << 8) | p[byte];
  }
  if (is_signed && size < 8 && (v >> (8 * size - 1)) != 0) return -1;  // negative
  return static_cast<long long>(v);
}

// A text format holds no NUL byte: assimp's parsers stop a line at one where ours do not, and
// the two then read different counts (a NUL inside a PLY property name ended in assimp's
// TriangulateProcess assert; found by fuzz_mesh).
void RejectNul(const std::string& path, const std::vector<char>& data, size_t from) {
  const auto nul =
      std::find(data.begin() + static_cast<long>(std::min(from, data.size())), data.end(), '\0');
  if (nul != data.end()) {
    core::ThrowParse(path, "byte " + core::ToText(nul - data.begin()),
                     "a NUL byte in a text file (or in a PLY header)");
  }
}

void CheckPly(const std::string& path, const std::vector<char>& data) {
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
        p.count_size = PlyTypeSize(count_type);
        p.count_signed =
            count_type == "char" || count_type == "short" || count_type.rfind("int", 0) == 0;
        p.size = PlyTypeSize(entry_type);
        if (p.count_size == 0 || p.count_size == 8 || p.size == 0)
          core::ThrowInvalid(path, "property " + p.name, count_type + " " + entry_type,
                             "not PLY list types");
      } else {
        in >> p.name;
        p.size = PlyTypeSize(type);
        if (p.size == 0) core::ThrowInvalid(path, "property " + p.name, type, "not a PLY type");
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

  if (format == "ascii") {
    RejectNul(path, data, pos);
    // One row per line, as assimp reads them (it takes a line per row and ignores what is left
    // on it): a row that needs more values than its line holds, a line with values left over,
    // or a blank line among the rows (assimp skips one, and reads two, or a line of spaces, as
    // a row) would make the two parsers read different rows. Read token by token across lines,
    // such files passed here: one sent assimp's PLY loader down a path that leaks its mesh
    // (found by fuzz_mesh), two blank lines made it read a face of no corners and abort on its
    // triangulation's assert.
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
      for (long long row = 0; row < e.count; ++row) {
        if (!next_row(e, row)) ThrowDataEnd(path, e, row);
        const std::string where =
            e.name + " row " + core::ToText(row) + " (line " + core::ToText(line_no) + ")";
        size_t k = 0;
        auto take = [&]() -> const std::string& {
          if (k >= tokens.size())
            core::ThrowInvalid(path, where, core::ToText(tokens.size()) + " values",
                               "too few for the element's properties (one row per line)");
          return tokens[k++];
        };
        for (const PlyProperty& p : e.properties) {
          long long entries = 1;
          if (p.count_size > 0) {
            entries = ParseCount(path, e.name + " " + p.name + " length", take());
            if (e.name == "face") RequireCorners(path, "face " + core::ToText(row), entries);
          }
          for (long long j = 0; j < entries; ++j) {
            const std::string& tok = take();
            if (!IsNumber(tok))
              core::ThrowInvalid(path, e.name + " " + p.name, tok, "is not a number");
          }
        }
        if (k < tokens.size())
          core::ThrowInvalid(path, where, core::ToText(tokens.size()) + " values",
                             "more than the element's properties take (" + core::ToText(k) +
                                 "; one row per line)");
      }
    }
    return;
  }
  const bool big = format == "binary_big_endian";
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  size_t at = pos;
  for (const PlyElement& e : elements) {
    for (long long row = 0; row < e.count; ++row) {
      for (const PlyProperty& p : e.properties) {
        long long entries = 1;
        if (p.count_size > 0) {
          if (at + static_cast<size_t>(p.count_size) > data.size()) ThrowDataEnd(path, e, row);
          entries = ReadUnsigned(bytes + at, p.count_size, big, p.count_signed);
          if (entries < 0 || entries > kMaxCount)
            core::ThrowInvalid(path, e.name + " " + p.name + " length", core::ToText(entries),
                               "must be in [0, " + core::ToText(kMaxCount) + "]");
          at += static_cast<size_t>(p.count_size);
          if (e.name == "face") RequireCorners(path, "face " + core::ToText(row), entries);
        }
        const size_t need = static_cast<size_t>(entries) * static_cast<size_t>(p.size);
        if (need > data.size() - std::min(at, data.size())) ThrowDataEnd(path, e, row);
        at += need;
      }
    }
  }
}

// OFF: "OFF" (or COFF, NOFF, ...), the vertex, face and edge counts, a line per vertex (three
// coordinates first), a line per face (its size, then that many vertex indices).
void CheckOff(const std::string& path, const std::vector<char>& data) {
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
    std::string t;
    first >> t;  // the keyword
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
  for (long long v = 0; v < nv; ++v) {
    std::istringstream row(rows[next_row + static_cast<size_t>(v)]);
    std::string t;
    for (int k = 0; k < 3; ++k) {
      if (!(row >> t) || !IsNumber(t))
        core::ThrowInvalid(path, "vertex " + core::ToText(v), t,
                           "needs three numbers as coordinates");
    }
  }
  for (long long f = 0; f < nf; ++f) {
    std::istringstream row(rows[next_row + static_cast<size_t>(nv + f)]);
    std::string n;
    row >> n;
    const long long k = ParseCount(path, "face " + core::ToText(f) + " size", n);
    RequireCorners(path, "face " + core::ToText(f), k);
    for (long long j = 0; j < k; ++j) {
      std::string idx;
      if (!(row >> idx))
        core::ThrowInvalid(path, "face " + core::ToText(f), core::ToText(k),
                           "vertices declared, fewer given");
      const long long i = ParseCount(path, "face " + core::ToText(f) + " index", idx);
      if (i >= nv)
        core::ThrowInvalid(path, "face " + core::ToText(f) + " index", idx,
                           "must be below the vertex count " + core::ToText(nv));
    }
  }
}

// OBJ: coordinates must be numbers ("0,5" is not), face indices must name vertices. One pass
// over the bytes (a 40 000-line YCB mesh in a few milliseconds).
void CheckObj(const std::string& path, std::vector<char> data) {
  RejectNul(path, data, 0);
  data.push_back('\0');  // strtod and strtoll stop at it
  const char* p = data.data();
  const char* const end = p + data.size() - 1;
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  auto token_end = [&](const char* q) { return q >= end || blank(*q) || *q == '\n' || *q == '#'; };
  long long vertices = 0, line = 0;
  std::vector<std::pair<long long, long long>> refs;  // (line, index) of every face corner
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (eol == nullptr) eol = end;
    while (p < eol && blank(*p)) ++p;
    if (p + 1 < eol && p[0] == 'v' && blank(p[1])) {
      const char* q = p + 1;
      for (int k = 0; k < 3; ++k) {
        while (q < eol && blank(*q)) ++q;
        char* stop = nullptr;
        std::strtod(q, &stop);
        if (stop == q || !token_end(stop)) {
          const char* t = q;
          while (t < eol && !blank(*t)) ++t;
          core::ThrowInvalid(path, "line " + core::ToText(line),
                             q < eol ? std::string(q, t) : std::string("(nothing)"),
                             "is not a number (a vertex needs 3 coordinates)");
        }
        q = stop;
      }
      ++vertices;
    } else if (p < eol && (p[0] == 'f' || p[0] == 'l' || p[0] == 'p')) {
      // Assimp takes every line that begins with f, l or p for a face, a polyline or points,
      // whatever follows the letter ("fo", "f(", "property"): a line it reads so, with an index
      // naming no vertex, made it throw after it had built a mesh, which then leaked (found by
      // fuzz_mesh). So such a line must be one of the three statements, checked as a face.
      const char kind = p[0];
      const char* q = p + 1;
      if (!token_end(q)) {
        const char* t = q;
        while (t < eol && !blank(*t)) ++t;
        core::ThrowParse(path, "line " + core::ToText(line),
                         "'" + std::string(p, t) +
                             "': not an OBJ statement, and assimp would read it as a face, a "
                             "line or points (f, l, p)");
      }
      int corners = 0;
      while (true) {
        while (q < eol && blank(*q)) ++q;
        if (q >= eol || *q == '#') break;
        char* stop = nullptr;
        const long long i = std::strtoll(q, &stop, 10);
        if (stop == q) {
          const char* t = q;
          while (t < eol && !blank(*t)) ++t;
          core::ThrowInvalid(path, "line " + core::ToText(line), std::string(q, t),
                             "is not a vertex index");
        }
        refs.emplace_back(line, i);
        ++corners;
        q = stop;
        while (q < eol && !blank(*q)) ++q;  // the /texture/normal parts
      }
      if (kind == 'f') {
        RequireCorners(path, "line " + core::ToText(line), corners);
      } else if (corners < (kind == 'l' ? 2 : 1)) {
        core::ThrowInvalid(path, "line " + core::ToText(line), core::ToText(corners) + " vertices",
                           kind == 'l' ? "a line needs at least 2" : "points need at least 1");
      }
    }
    p = eol + 1;
  }
  for (const auto& [ln, i] : refs) {
    if (i == 0 || i > vertices || i < -vertices)
      core::ThrowInvalid(path, "line " + core::ToText(ln), core::ToText(i),
                         "must name one of the " + core::ToText(vertices) + " vertices");
  }
}

}  // namespace

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

void PrecheckMeshFile(const std::string& path) {
  const std::vector<char> data = ReadAll(path);
  auto starts = [&](const char* magic) {
    const size_t n = std::strlen(magic);
    return data.size() >= n && std::memcmp(data.data(), magic, n) == 0;
  };
  const std::string ext = LowerExtension(path);
  if (starts("ply\n") || starts("ply\r\n")) {
    CheckPly(path, data);
  } else if (ext == ".ply") {
    core::ThrowParse(path, "magic", "a PLY file must begin with the line 'ply'");
  } else if (ext == ".off") {
    CheckOff(path, data);
  } else if (ext == ".obj") {
    CheckObj(path, data);
  }
}

}  // namespace visgrasp::mesh::detail
