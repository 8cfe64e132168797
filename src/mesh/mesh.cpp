#include "visgrasp/mesh/mesh.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/DefaultIOSystem.h>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <unordered_map>

#include "internal/mesh_readers.hpp"
#include "visgrasp/core/error.hpp"

namespace visgrasp::mesh {
namespace {

void CollectNode(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent,
                 TriangleMesh& out) {
  const aiMatrix4x4 transform = parent * node->mTransformation;
  for (unsigned m = 0; m < node->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[node->mMeshes[m]];
    const int base = static_cast<int>(out.vertices.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      aiVector3D p = transform * am->mVertices[v];
      out.vertices.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      out.triangles.emplace_back(base + static_cast<int>(face.mIndices[0]),
                                 base + static_cast<int>(face.mIndices[1]),
                                 base + static_cast<int>(face.mIndices[2]));
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c)
    CollectNode(scene, node->mChildren[c], transform, out);
}

struct Vec3Hash {
  size_t operator()(const Eigen::Vector3d& v) const {
    size_t h = 1469598103934665603ull;
    for (int i = 0; i < 3; ++i) {
      double x = v[i] == 0.0 ? 0.0 : v[i];  // -0 and +0 alike
      std::uint64_t bits;
      std::memcpy(&bits, &x, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
    return h;
  }
};
// What assimp may open besides the mesh file. A file names others (an OBJ's `mtllib`, a glTF's
// buffers): assimp opened whatever they named, a directory or a device too, and on a directory
// its OBJ loader threw and leaked the stream (found by fuzz_mesh); /dev/zero would never end.
// So only regular files are opened, and never an OBJ's material library: visgrasp drops
// materials, and without one assimp gives the OBJ its default material.
class RegularFilesOnly : public Assimp::DefaultIOSystem {
 public:
  explicit RegularFilesOnly(std::string mesh) : mesh_(std::move(mesh)) {}
  bool Exists(const char* file) const override {
    return Allowed(file) && Assimp::DefaultIOSystem::Exists(file);
  }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    if (!Allowed(file) || std::string(mode).find_first_of("wa+") != std::string::npos)
      return nullptr;
    return Assimp::DefaultIOSystem::Open(file, mode);
  }

 private:
  bool Allowed(const char* file) const {
    if (file == nullptr) return false;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return false;
    if (file == mesh_) return true;
    return detail::LowerExtension(file) != ".mtl";
  }
  std::string mesh_;
};

struct Vec3Eq {
  bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const { return a == b; }
};

}  // namespace

namespace detail {
TriangleMesh LoadWithAssimp(const std::string& path) {
  Assimp::Importer importer;
  importer.SetIOHandler(new RegularFilesOnly(path));  // the importer owns it
  // Normals and UVs are dropped before joining so that vertices differing only there merge.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS | aiComponent_TEXCOORDS |
                                                          aiComponent_COLORS |
                                                          aiComponent_TANGENTS_AND_BITANGENTS);
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate |
                                  aiProcess_RemoveComponent | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unreadable";
    core::ThrowParse(path, "", "cannot read mesh: " + why);
  }
  TriangleMesh mesh;
  CollectNode(scene, scene->mRootNode, aiMatrix4x4(), mesh);
  return mesh;
}
}  // namespace detail

TriangleMesh LoadMesh(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) core::ThrowIo(path, "no such mesh file");
  TriangleMesh mesh;
  if (!detail::ReadOwnFormat(path, mesh)) mesh = detail::LoadWithAssimp(path);
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) core::ThrowParse(path, "vertices", "non-finite coordinate");
  }
  MergeDuplicateVertices(mesh, 0.0);
  if (mesh.triangles.empty())
    core::ThrowInvalid(path, "triangles", "0", "the mesh has no triangles");
  ComputeVertexNormals(mesh);
  return mesh;
}

size_t MergeDuplicateVertices(TriangleMesh& mesh, double tolerance) {
  std::vector<int> remap(mesh.vertices.size());
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(mesh.vertices.size());
  std::unordered_map<Eigen::Vector3d, int, Vec3Hash, Vec3Eq> index;
  index.reserve(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    Eigen::Vector3d key = mesh.vertices[i];
    if (tolerance > 0) key = (key / tolerance).array().round().matrix() * tolerance;
    auto [it, inserted] = index.emplace(key, static_cast<int>(kept.size()));
    if (inserted) kept.push_back(mesh.vertices[i]);
    remap[i] = it->second;
  }
  const size_t removed = mesh.vertices.size() - kept.size();
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    Eigen::Vector3i r(remap[t[0]], remap[t[1]], remap[t[2]]);
    if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) continue;
    tris.push_back(r);
  }
  mesh.vertices = std::move(kept);
  mesh.triangles = std::move(tris);
  mesh.vertex_normals.clear();
  return removed;
}

void ComputeVertexNormals(TriangleMesh& mesh) {
  mesh.vertex_normals.assign(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) mesh.vertex_normals[t[k]] += n;
  }
  for (auto& n : mesh.vertex_normals) {
    const double len = n.norm();
    n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
  }
}

std::vector<Eigen::Vector3d> BoxSurfacePoints(const Eigen::Vector3d& h, double spacing) {
  int n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::max(1, static_cast<int>(std::ceil(2 * h[a] / spacing)));
  std::vector<Eigen::Vector3d> out;
  for (int x = 0; x <= n[0]; ++x)
    for (int y = 0; y <= n[1]; ++y)
      for (int z = 0; z <= n[2]; ++z) {
        if (x != 0 && x != n[0] && y != 0 && y != n[1] && z != 0 && z != n[2]) continue;
        out.emplace_back(-h.x() + 2 * h.x() * x / n[0], -h.y() + 2 * h.y() * y / n[1],
                         -h.z() + 2 * h.z() * z / n[2]);
      }
  return out;
}

Box BoundingBox(const TriangleMesh& mesh) {
  Box box;
  if (mesh.vertices.empty()) return box;
  box.min = box.max = mesh.vertices[0];
  for (const auto& v : mesh.vertices) {
    box.min = box.min.cwiseMin(v);
    box.max = box.max.cwiseMax(v);
  }
  return box;
}

double SurfaceArea(const TriangleMesh& mesh) {
  double area = 0;
  for (const auto& t : mesh.triangles) {
    area += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                      .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                      .norm();
  }
  return area;
}

double Volume(const TriangleMesh& mesh) {
  // Relative to the box centre to keep the sum well conditioned far from the origin.
  const Eigen::Vector3d o = BoundingBox(mesh).Centre();
  double six_v = 0;
  for (const auto& t : mesh.triangles) {
    six_v +=
        (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
  }
  return six_v / 6.0;
}

Eigen::Vector3d SolidCentreOfMass(const TriangleMesh& mesh) {
  const Eigen::Vector3d o = BoundingBox(mesh).Centre();
  double six_v = 0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o,
                          c = mesh.vertices[t[2]] - o;
    const double w = a.dot(b.cross(c));  // 6 x the signed volume of tetrahedron (o, a, b, c)
    six_v += w;
    moment += w * (a + b + c) / 4.0;
  }
  if (std::abs(six_v) < 1e-300) return o;
  return o + moment / six_v;
}

void FlipOrientation(TriangleMesh& mesh) {
  for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  for (auto& n : mesh.vertex_normals) n = -n;
}

size_t CountBoundaryOrNonManifoldEdges(const TriangleMesh& mesh) {
  std::unordered_map<std::uint64_t, int> uses;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      std::uint64_t a = static_cast<std::uint32_t>(t[k]),
                    b = static_cast<std::uint32_t>(t[(k + 1) % 3]);
      if (a > b) std::swap(a, b);
      ++uses[(a << 32) | b];
    }
  }
  size_t bad = 0;
  for (const auto& [edge, n] : uses) bad += n != 2 ? 1 : 0;
  return bad;
}

void Scale(TriangleMesh& mesh, double factor) {
  for (auto& v : mesh.vertices) v *= factor;
}

void Translate(TriangleMesh& mesh, const Eigen::Vector3d& offset) {
  for (auto& v : mesh.vertices) v += offset;
}

double RescaleOntoTable(TriangleMesh& mesh, double size) {
  const Box box = BoundingBox(mesh);
  const double longest = box.Size().maxCoeff();
  if (!(longest > 0)) core::ThrowInvalid("", "mesh", "flat", "the mesh has zero extent");
  const double factor = size / longest;
  Scale(mesh, factor);
  const Box scaled = BoundingBox(mesh);
  Translate(mesh, Eigen::Vector3d(-scaled.Centre().x(), -scaled.Centre().y(), -scaled.min.z()));
  return factor;
}

namespace {
std::ofstream OpenForWriting(const std::string& path, bool binary) {
  std::ofstream f(path, binary ? std::ios::binary : std::ios::out);
  if (!f) core::ThrowIo(path, "cannot open for writing");
  return f;
}
}  // namespace

void WritePly(const std::string& path, const TriangleMesh& mesh) {
  std::ofstream f = OpenForWriting(path, true);
  const bool normals = mesh.vertex_normals.size() == mesh.vertices.size() && !mesh.vertices.empty();
  f << "ply\nformat binary_little_endian 1.0\ncomment visgrasp\n";
  f << "element vertex " << mesh.vertices.size() << "\n";
  f << "property double x\nproperty double y\nproperty double z\n";
  if (normals) f << "property float nx\nproperty float ny\nproperty float nz\n";
  f << "element face " << mesh.triangles.size() << "\n";
  f << "property list uchar int vertex_indices\nend_header\n";
  static_assert(std::endian::native == std::endian::little, "PLY writer assumes little endian");
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    f.write(reinterpret_cast<const char*>(mesh.vertices[i].data()), 3 * sizeof(double));
    if (normals) {
      const float n[3] = {static_cast<float>(mesh.vertex_normals[i].x()),
                          static_cast<float>(mesh.vertex_normals[i].y()),
                          static_cast<float>(mesh.vertex_normals[i].z())};
      f.write(reinterpret_cast<const char*>(n), sizeof n);
    }
  }
  for (const auto& t : mesh.triangles) {
    const unsigned char three = 3;
    f.write(reinterpret_cast<const char*>(&three), 1);
    const std::int32_t idx[3] = {t[0], t[1], t[2]};
    f.write(reinterpret_cast<const char*>(idx), sizeof idx);
  }
  if (!f) core::ThrowIo(path, "write failed");
}

void WriteObj(const std::string& path, const TriangleMesh& mesh) {
  std::ofstream f = OpenForWriting(path, false);
  f.precision(17);
  const bool normals = mesh.vertex_normals.size() == mesh.vertices.size() && !mesh.vertices.empty();
  f << "# visgrasp\n";
  for (const auto& v : mesh.vertices) f << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  if (normals) {
    for (const auto& n : mesh.vertex_normals)
      f << "vn " << n.x() << ' ' << n.y() << ' ' << n.z() << '\n';
  }
  for (const auto& t : mesh.triangles) {
    if (normals) {
      f << "f " << t[0] + 1 << "//" << t[0] + 1 << ' ' << t[1] + 1 << "//" << t[1] + 1 << ' '
        << t[2] + 1 << "//" << t[2] + 1 << '\n';
    } else {
      f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
    }
  }
  if (!f) core::ThrowIo(path, "write failed");
}

bool Contains(const TriangleMesh& m, const Eigen::Vector3d& p) {
  // Three skew rays vote: a ray through an edge or a vertex can miscount, three rarely all do.
  int votes = 0;
  for (const Eigen::Vector3d& ray : kInsideRays) {
    int crossings = 0;
    for (const auto& t : m.triangles)
      crossings += RayTriangleDistance(p, ray, m.vertices[static_cast<size_t>(t[0])],
                                       m.vertices[static_cast<size_t>(t[1])],
                                       m.vertices[static_cast<size_t>(t[2])]) >= 0;
    votes += crossings % 2;
  }
  return votes >= 2;
}

RayHit FirstHit(const TriangleMesh& mesh, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                double max_distance) {
  RayHit best;
  const Eigen::Vector3d u = d.normalized();
  double best_t = max_distance;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<size_t>(t[2])];
    const double dist = RayTriangleDistance(o, u, a, b, c);
    if (dist < 0 || dist > best_t) continue;
    best_t = dist;
    best.hit = true;
    best.distance = dist;
    best.point = o + dist * u;
    best.normal = (b - a).cross(c - a).normalized();
  }
  return best;
}

RadialCaster::RadialCaster(const TriangleMesh& m, const Eigen::Vector3d& centre, bool binned)
    : m_(&m), c_(centre) {
  axes_.reserve(m.triangles.size());
  cos_.reserve(m.triangles.size());
  for (const auto& t : m.triangles) {
    Eigen::Vector3d d[3];
    bool degenerate = false;
    for (int k = 0; k < 3; ++k) {
      d[k] = m.vertices[static_cast<size_t>(t[k])] - c_;
      if (d[k].norm() < 1e-12) degenerate = true;
      d[k].normalize();
    }
    Eigen::Vector3d axis = d[0] + d[1] + d[2];
    double cos_r = -1;
    if (!degenerate && axis.norm() > 1e-9) {
      axis.normalize();
      cos_r = std::min({axis.dot(d[0]), axis.dot(d[1]), axis.dot(d[2])});
    }
    if (cos_r <= 0) cos_r = -2;  // a triangle that wraps the centre: always tested
    axes_.push_back(axis);
    cos_.push_back(cos_r - 1e-9);
  }
  if (!binned) return;
  // The direction grid: about 2 triangles a cell on average (8 to 64 latitudes).
  lat_ = std::clamp(static_cast<int>(std::sqrt(0.25 * static_cast<double>(axes_.size()))), 8, 64);
  const int lon = 2 * lat_, cells = lat_ * lon;
  const double dlat = M_PI / lat_, dlon = 2 * M_PI / lon;
  // Per triangle, the cells its cone (axis, angular radius) overlaps, as latitude rows with a
  // longitude range each (the exact bound of a cap's longitudes, asin(sin r / sin theta), plus a
  // margin for rounding); a cone about a pole, or one always tested, takes whole rows.
  struct Range {
    int row0 = 0, row1 = 0, col0 = 0, col1 = 0;
  };
  std::vector<Range> ranges(axes_.size());
  for (size_t i = 0; i < axes_.size(); ++i) {
    Range& g = ranges[i];
    g.row1 = lat_ - 1, g.col1 = lon - 1;
    if (cos_[i] < -1.5) continue;
    const Eigen::Vector3d& a = axes_[i];
    const double r = std::acos(std::clamp(cos_[i], -1.0, 1.0)) + 1e-6;
    const double theta = std::acos(std::clamp(a.z(), -1.0, 1.0));
    g.row0 = std::max(0, static_cast<int>(std::floor((theta - r) / dlat)));
    g.row1 = std::min(lat_ - 1, static_cast<int>(std::floor((theta + r) / dlat)));
    if (theta - r <= 0 || theta + r >= M_PI) continue;
    const double ratio = std::sin(r) / std::sin(theta);
    if (ratio >= 1) continue;
    const double phi = std::atan2(a.y(), a.x()), half = std::asin(ratio) + 1e-6;
    const int col0 = static_cast<int>(std::floor((phi - half + M_PI) / dlon));
    const int col1 = static_cast<int>(std::floor((phi + half + M_PI) / dlon));
    if (col1 - col0 + 1 < lon) g.col0 = col0, g.col1 = col1;
  }
  auto for_cells = [&](size_t i, const auto& visit) {
    const Range& g = ranges[i];
    for (int row = g.row0; row <= g.row1; ++row)
      for (int col = g.col0; col <= g.col1; ++col) visit(row * lon + ((col % lon) + lon) % lon);
  };
  cell_start_.assign(static_cast<size_t>(cells) + 1, 0);
  for (size_t i = 0; i < axes_.size(); ++i)
    for_cells(i, [&](int c) { ++cell_start_[static_cast<size_t>(c) + 1]; });
  for (int c = 0; c < cells; ++c)
    cell_start_[static_cast<size_t>(c) + 1] += cell_start_[static_cast<size_t>(c)];
  cell_items_.resize(static_cast<size_t>(cell_start_.back()));
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (size_t i = 0; i < axes_.size(); ++i)
    for_cells(i, [&](int c) {
      cell_items_[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(i);
    });
}

int RadialCaster::Cell(const Eigen::Vector3d& u) const {
  const int lon = 2 * lat_;
  const double theta = std::acos(std::clamp(u.z() / u.norm(), -1.0, 1.0));
  const double phi = std::atan2(u.y(), u.x());
  const int row = std::min(lat_ - 1, static_cast<int>(std::floor(theta / (M_PI / lat_))));
  const int col = static_cast<int>(std::floor((phi + M_PI) / (2 * M_PI / lon)));
  return row * lon + ((col % lon) + lon) % lon;
}

std::pair<double, int> RadialCaster::MeanRadius(const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                                                double reach, int rays) const {
  double sum = 0;
  int hits = 0;
  for (int k = 0; k < rays; ++k) {
    const double a = 2 * M_PI * k / rays;
    const RayHit h = Cast(std::cos(a) * u + std::sin(a) * v, reach);
    if (h.hit) sum += (h.point - c_).norm(), ++hits;
  }
  return {hits > 0 ? sum / hits : 0.0, hits};
}

RayHit RadialCaster::Cast(const Eigen::Vector3d& u, double reach) const {
  RayHit best;
  const Eigen::Vector3d o = c_ + reach * u;
  const Eigen::Vector3d dir = -u;
  double best_t = reach;
  // Binned: the cell's triangles, in increasing order; else every triangle.
  const int cell = lat_ > 0 ? Cell(u) : 0;
  const size_t count = lat_ > 0 ? static_cast<size_t>(cell_start_[static_cast<size_t>(cell) + 1] -
                                                      cell_start_[static_cast<size_t>(cell)])
                                : axes_.size();
  const int* items =
      lat_ > 0 ? cell_items_.data() + cell_start_[static_cast<size_t>(cell)] : nullptr;
  for (size_t k = 0; k < count; ++k) {
    const size_t i = items ? static_cast<size_t>(items[k]) : k;
    if (cos_[i] > -1.5 && axes_[i].dot(u) < cos_[i]) continue;
    const auto& t = m_->triangles[i];
    const Eigen::Vector3d& va = m_->vertices[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& vb = m_->vertices[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& vc = m_->vertices[static_cast<size_t>(t[2])];
    const double dist = RayTriangleDistance(o, dir, va, vb, vc);
    if (dist < 0 || dist >= best_t) continue;
    best_t = dist;
    best.hit = true;
    best.distance = dist;
    best.point = o + dist * dir;
    best.normal = (vb - va).cross(vc - va).normalized();
  }
  return best;
}

}  // namespace visgrasp::mesh
