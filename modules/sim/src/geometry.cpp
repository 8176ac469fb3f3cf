#include "mapfuse/sim/geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>

#include <Eigen/Geometry>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/sim/texture.hpp"

namespace mapfuse::sim {
namespace {

using V3 = Eigen::Vector3f;

std::array<double, 3> rgb(const std::vector<double>& c) {
  return {c[0], c[1], c[2]};
}

Material material(TextureKind kind, const std::array<double, 3>& tint, std::uint64_t seed) {
  Material m;
  m.texture = kind;
  m.tint = tint;
  m.seed = seed;
  return m;
}

Surface surface(std::string name, const Material& m) {
  Surface s;
  s.name = std::move(name);
  s.material = m;
  return s;
}

/// A table: a top board on four legs.
Mesh tableMesh(const FurnitureParams& f, double repeat_m) {
  Mesh m;
  const float sx = f.size_m[0], sy = f.size_m[1], h = f.size_m[2];
  const float top = std::min(0.04f, 0.3f * h), leg = std::min(0.05f, 0.2f * std::min(sx, sy));
  const Eigen::Vector2f c(f.center_m[0], f.center_m[1]);
  const double yaw = f.yaw_deg * M_PI / 180.0;
  const Eigen::Rotation2Df R(static_cast<float>(yaw));
  m.addBox(V3(c.x(), c.y(), h - 0.5f * top), V3(sx, sy, top), yaw, repeat_m);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2f local((i & 1 ? 1 : -1) * (0.5f * sx - leg),
                                (i & 2 ? 1 : -1) * (0.5f * sy - leg));
    const Eigen::Vector2f p = c + R * local;
    m.addBox(V3(p.x(), p.y(), 0.5f * (h - top)), V3(leg, leg, h - top), yaw, repeat_m);
  }
  return m;
}

/// An open shelf: sides, top, bottom and boards, open towards its local -y; the back panel is a
/// separate surface (a poster-like pattern, for texture).
Mesh shelfFrame(const FurnitureParams& f, double repeat_m, Mesh& back) {
  Mesh m;
  const float sx = f.size_m[0], sy = f.size_m[1], h = f.size_m[2];
  const float t = 0.025f;
  const Eigen::Vector2f c(f.center_m[0], f.center_m[1]);
  const double yaw = f.yaw_deg * M_PI / 180.0;
  const Eigen::Rotation2Df R(static_cast<float>(yaw));
  auto box = [&](const Eigen::Vector3f& local_center, const V3& size, Mesh& into) {
    const Eigen::Vector2f p = c + R * local_center.head<2>();
    into.addBox(V3(p.x(), p.y(), local_center.z()), size, yaw, repeat_m);
  };
  box(V3(-0.5f * sx + 0.5f * t, 0, 0.5f * h), V3(t, sy, h), m);
  box(V3(0.5f * sx - 0.5f * t, 0, 0.5f * h), V3(t, sy, h), m);
  const int boards = std::max(2, static_cast<int>(h / 0.35f) + 1);
  for (int i = 0; i < boards; ++i) {
    const float z = i == boards - 1 ? h - 0.5f * t : 0.5f * t + i * (h - t) / (boards - 1);
    box(V3(0, 0, z), V3(sx - 2 * t, sy - t, t), m);
  }
  box(V3(0, 0.5f * sy - 0.5f * t, 0.5f * h), V3(sx - 2 * t, t, h), back);
  return m;
}

}  // namespace

void Mesh::addQuad(const V3& o, const V3& du, const V3& dv, double repeat_m) {
  const int base = static_cast<int>(points.size());
  const V3 n = du.cross(dv).normalized();
  const float su = repeat_m > 0 ? du.norm() / static_cast<float>(repeat_m) : 1.0f;
  const float sv = repeat_m > 0 ? dv.norm() / static_cast<float>(repeat_m) : 1.0f;
  const V3 corners[4] = {o, o + du, o + du + dv, o + dv};
  const Eigen::Vector2f tc[4] = {{0, 0}, {su, 0}, {su, sv}, {0, sv}};
  for (int i = 0; i < 4; ++i) {
    points.push_back(corners[i]);
    normals.push_back(n);
    tcoords.push_back(tc[i]);
  }
  triangles.push_back({base, base + 1, base + 2});
  triangles.push_back({base, base + 2, base + 3});
}

void Mesh::addBox(const V3& c, const V3& size, double yaw_rad, double repeat_m) {
  const Eigen::Matrix3f R = Eigen::AngleAxisf(static_cast<float>(yaw_rad), V3::UnitZ()).matrix();
  const float a = 0.5f * size.x(), b = 0.5f * size.y(), h = 0.5f * size.z();
  auto quad = [&](V3 o, V3 du, V3 dv) { addQuad(c + R * o, R * du, R * dv, repeat_m); };
  quad({a, -b, -h}, {0, 2 * b, 0}, {0, 0, 2 * h});
  quad({-a, b, -h}, {0, -2 * b, 0}, {0, 0, 2 * h});
  quad({a, b, -h}, {-2 * a, 0, 0}, {0, 0, 2 * h});
  quad({-a, -b, -h}, {2 * a, 0, 0}, {0, 0, 2 * h});
  quad({-a, -b, h}, {2 * a, 0, 0}, {0, 2 * b, 0});
  quad({-a, b, -h}, {2 * a, 0, 0}, {0, -2 * b, 0});
}

void Mesh::addCylinder(const Eigen::Vector2f& c, float r, float z0, float height, double repeat_m,
                       int segments) {
  const float s = repeat_m > 0 ? static_cast<float>(1.0 / repeat_m) : 1.0f;
  const int side = static_cast<int>(points.size());
  for (int i = 0; i <= segments; ++i) {
    const float a = 2.0f * static_cast<float>(M_PI) * i / segments;
    const V3 n(std::cos(a), std::sin(a), 0);
    for (int k = 0; k < 2; ++k) {
      points.emplace_back(c.x() + r * n.x(), c.y() + r * n.y(), z0 + k * height);
      normals.push_back(n);
      tcoords.emplace_back(a * r * s, k * height * s);
    }
  }
  for (int i = 0; i < segments; ++i) {
    const int p = side + 2 * i;
    triangles.push_back({p, p + 2, p + 3});
    triangles.push_back({p, p + 3, p + 1});
  }
  for (int k = 0; k < 2; ++k) {
    const float z = z0 + k * height;
    const V3 n(0, 0, k ? 1.0f : -1.0f);
    const int centre = static_cast<int>(points.size());
    points.emplace_back(c.x(), c.y(), z);
    normals.push_back(n);
    tcoords.emplace_back(c.x() * s, c.y() * s);
    for (int i = 0; i < segments; ++i) {
      const float a = 2.0f * static_cast<float>(M_PI) * i / segments;
      points.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a), z);
      normals.push_back(n);
      tcoords.emplace_back(points.back().x() * s, points.back().y() * s);
    }
    for (int i = 0; i < segments; ++i) {
      const int a = centre + 1 + i, b = centre + 1 + (i + 1) % segments;
      if (k)
        triangles.push_back({centre, a, b});
      else
        triangles.push_back({centre, b, a});
    }
  }
}

void Mesh::append(const Mesh& o) {
  const int base = static_cast<int>(points.size());
  points.insert(points.end(), o.points.begin(), o.points.end());
  normals.insert(normals.end(), o.normals.begin(), o.normals.end());
  tcoords.insert(tcoords.end(), o.tcoords.begin(), o.tcoords.end());
  for (const auto& t : o.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

Scene resolveLayout(const Scene& scene) {
  Scene out = scene;
  if (scene.layout_jitter_m > 0) {
    std::mt19937_64 rng(mixSeed(scene.seed, 0x1a7047));
    std::uniform_real_distribution<double> d(-scene.layout_jitter_m, scene.layout_jitter_m);
    for (auto& f : out.furniture) {
      f.center_m[0] += d(rng);
      f.center_m[1] += d(rng);
    }
  }
  out.layout_jitter_m = 0;
  return out;
}

namespace {

/// The seeds of the static scene's materials, drawn in order: floor, ceiling, walls, furniture,
/// posters.
class MaterialSeeds {
 public:
  explicit MaterialSeeds(std::uint64_t scene_seed) : scene_seed_(scene_seed) {}
  std::uint64_t operator()() { return mixSeed(scene_seed_, 0x5ce4e, next_++); }

 private:
  std::uint64_t scene_seed_;
  std::uint64_t next_ = 0;
};

struct WallDef {
  V3 origin, along;
};

/// Walls facing inwards: north (y = +hy), south, east (x = +hx), west.
std::array<WallDef, 4> wallsOf(const Scene& scene) {
  const float hx = 0.5f * scene.room.size_m[0], hy = 0.5f * scene.room.size_m[1];
  return {{{{-hx, hy, 0}, {2 * hx, 0, 0}},
           {{hx, -hy, 0}, {-2 * hx, 0, 0}},
           {{hx, hy, 0}, {0, -2 * hy, 0}},
           {{-hx, -hy, 0}, {0, 2 * hy, 0}}}};
}

void addRoom(const Scene& scene, MaterialSeeds& seedOf, std::vector<Surface>& out) {
  const auto& room = scene.room;
  const float hx = 0.5f * room.size_m[0], hy = 0.5f * room.size_m[1], H = room.height_m;
  Surface floor = surface("floor", material(room.floor, rgb(room.floor_color), seedOf()));
  floor.mesh.addQuad({-hx, -hy, 0}, {2 * hx, 0, 0}, {0, 2 * hy, 0},
                     textureRepeatMetres(room.floor));
  out.push_back(std::move(floor));
  Surface ceiling = surface("ceiling", material(room.ceiling, {0.92, 0.92, 0.9}, seedOf()));
  ceiling.mesh.addQuad({-hx, -hy, H}, {0, 2 * hy, 0}, {2 * hx, 0, 0},
                       textureRepeatMetres(room.ceiling));
  out.push_back(std::move(ceiling));
  const auto walls = wallsOf(scene);
  for (int w = 0; w < 4; ++w) {
    Surface wall =
        surface("wall " + std::to_string(w), material(room.walls, rgb(room.wall_color), seedOf()));
    wall.mesh.addQuad(walls[w].origin, walls[w].along, {0, 0, H}, textureRepeatMetres(room.walls));
    out.push_back(std::move(wall));
  }
}

void addFurniture(const Scene& scene, MaterialSeeds& seedOf, std::vector<Surface>& out) {
  for (std::size_t i = 0; i < scene.furniture.size(); ++i) {
    const auto& f = scene.furniture[i];
    const Material m = material(f.texture, rgb(f.color), seedOf());
    const double repeat = textureRepeatMetres(f.texture);
    Surface s = surface("furniture " + std::to_string(i), m);
    const double yaw = f.yaw_deg * M_PI / 180.0;
    switch (f.type) {
      case FurnitureType::kBox:
        s.mesh.addBox(V3(f.center_m[0], f.center_m[1], 0.5 * f.size_m[2]),
                      V3(f.size_m[0], f.size_m[1], f.size_m[2]), yaw, repeat);
        break;
      case FurnitureType::kCylinder:
        s.mesh.addCylinder(Eigen::Vector2f(f.center_m[0], f.center_m[1]), 0.5f * f.size_m[0], 0.0f,
                           f.size_m[2], repeat > 0 ? repeat : 1.0);
        break;
      case FurnitureType::kTable:
        s.mesh = tableMesh(f, repeat);
        break;
      case FurnitureType::kShelf: {
        Surface back = surface("furniture " + std::to_string(i) + " back",
                               material(TextureKind::kPoster, {1, 1, 1}, seedOf()));
        s.mesh = shelfFrame(f, repeat, back.mesh);
        // The back panel shows its poster once over the whole face.
        for (auto& tc : back.mesh.tcoords) tc = tc.cwiseMin(1.0f);
        out.push_back(std::move(back));
        break;
      }
    }
    out.push_back(std::move(s));
  }
}

/// Posters at seeded places on the walls, 5 mm in front of them, not overlapping.
void addPosters(const Scene& scene, MaterialSeeds& seedOf, std::vector<Surface>& out) {
  const float hx = 0.5f * scene.room.size_m[0], hy = 0.5f * scene.room.size_m[1],
              H = scene.room.height_m;
  const auto walls = wallsOf(scene);
  std::mt19937_64 rng(mixSeed(scene.seed, 0x9057e5));
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  struct Placed {
    int wall;
    double a0, a1, z0, z1;
  };
  std::vector<Placed> placed;
  for (int p = 0, tries = 0; p < scene.posters.count && tries < 50 * scene.posters.count; ++tries) {
    const double len_x = 2 * hx, len_y = 2 * hy;
    const int w = uni(rng) * (2 * (len_x + len_y)) < 2 * len_x ? static_cast<int>(uni(rng) * 2)
                                                               : 2 + static_cast<int>(uni(rng) * 2);
    const double wall_len = w < 2 ? len_x : len_y;
    const double width =
        scene.posters.min_size_m + uni(rng) * (scene.posters.max_size_m - scene.posters.min_size_m);
    const double height = std::clamp(width * (0.7 + 0.7 * uni(rng)), scene.posters.min_size_m,
                                     std::min<double>(scene.posters.max_size_m, H - 0.3));
    if (width > wall_len - 0.4) continue;
    const double a0 = 0.2 + uni(rng) * (wall_len - 0.4 - width);
    const double zc = std::clamp(scene.posters.center_height_m + 0.5 * (uni(rng) - 0.5),
                                 0.15 + 0.5 * height, H - 0.15 - 0.5 * height);
    const Placed cand{w, a0, a0 + width, zc - 0.5 * height, zc + 0.5 * height};
    bool overlaps = false;
    for (const auto& q : placed)
      overlaps = overlaps || (q.wall == cand.wall && cand.a0 < q.a1 + 0.1 && q.a0 < cand.a1 + 0.1 &&
                              cand.z0 < q.z1 + 0.1 && q.z0 < cand.z1 + 0.1);
    if (overlaps) continue;
    placed.push_back(cand);
    const V3 along = walls[w].along.normalized();
    const V3 inward = along.cross(V3::UnitZ());  // walls face into the room
    const V3 origin = walls[w].origin + along * static_cast<float>(a0) +
                      V3(0, 0, static_cast<float>(cand.z0)) + inward * 0.005f;
    Surface s =
        surface("poster " + std::to_string(p), material(TextureKind::kPoster, {1, 1, 1}, seedOf()));
    s.mesh.addQuad(origin, along * static_cast<float>(width), V3(0, 0, static_cast<float>(height)),
                   0.0);
    out.push_back(std::move(s));
    ++p;
  }
}

}  // namespace

std::vector<Surface> buildStaticScene(const Scene& scene) {
  std::vector<Surface> out;
  MaterialSeeds seeds(scene.seed);
  addRoom(scene, seeds, out);
  addFurniture(scene, seeds, out);
  addPosters(scene, seeds, out);
  return out;
}

std::vector<Surface> buildRobotModel(const RobotParams& robot, std::uint64_t seed) {
  std::vector<Surface> out;
  Surface base = surface("robot base", material(robot.texture, rgb(robot.color), mixSeed(seed, 1)));
  base.mesh.addCylinder({0, 0}, static_cast<float>(kRobotRadiusM),
                        static_cast<float>(kRobotBottomM), 0.098f, 0.5, 48);
  out.push_back(std::move(base));
  Surface plates =
      surface("robot plates", material(TextureKind::kPlain, {0.12, 0.12, 0.13}, mixSeed(seed, 2)));
  for (float z : {0.125f, 0.25f, 0.37f})
    plates.mesh.addCylinder({0, 0}, 0.165f, z, 0.012f, 1.0, 48);
  plates.mesh.addBox({-0.02f, 0, 0.147f}, {0.2f, 0.26f, 0.02f}, 0.0, 1.0);  // laptop
  out.push_back(std::move(plates));
  Surface posts =
      surface("robot posts", material(TextureKind::kPlain, {0.78, 0.78, 0.8}, mixSeed(seed, 3)));
  for (int i = 0; i < 4; ++i) {
    const float a = static_cast<float>(M_PI) * (0.25f + 0.5f * i);
    posts.mesh.addCylinder({0.13f * std::cos(a), 0.13f * std::sin(a)}, 0.008f, 0.11f, 0.26f, 1.0,
                           8);
  }
  out.push_back(std::move(posts));
  Surface kinect =
      surface("robot kinect", material(TextureKind::kPlain, {0.08, 0.08, 0.08}, mixSeed(seed, 4)));
  kinect.mesh.addBox({0.0f, 0, 0.392f}, {0.04f, 0.06f, 0.02f}, 0.0, 1.0);
  kinect.mesh.addBox({0.03f, 0, 0.435f}, {0.065f, 0.28f, 0.07f}, 0.0, 1.0);
  out.push_back(std::move(kinect));
  if (robot.tag) {
    // Seen from behind (from -x, z up) the image's columns run along -y and its rows downwards;
    // the quad's texture t grows along dv = +z with the image's first row at the top.
    Surface tag = surface("robot tag", material(TextureKind::kPlain, {1, 1, 1}, mixSeed(seed, 5)));
    tag.material.tag36h11_id = robot.id;
    tag.material.specular = 0.0;
    const float h = static_cast<float>(kTagPanelM) / 2;
    tag.mesh.addQuad({static_cast<float>(kTagCentreXM), h, static_cast<float>(kTagCentreZM) - h},
                     {0, -2 * h, 0}, {0, 0, 2 * h}, 0.0);
    out.push_back(std::move(tag));
  }
  return out;
}

void writeMeshPly(const std::vector<Surface>& surfaces, const std::string& path) {
  std::size_t vertices = 0, faces = 0;
  for (const auto& s : surfaces) {
    vertices += s.mesh.points.size();
    faces += s.mesh.triangles.size();
  }
  std::string data =
      "ply\nformat binary_little_endian 1.0\ncomment mapfuse simulator scene, "
      "world frame, metres\nelement vertex " +
      std::to_string(vertices) +
      "\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face " +
      std::to_string(faces) + "\nproperty list uchar int vertex_indices\nend_header\n";
  auto raw = [&data](const void* p, std::size_t n) { data.append(static_cast<const char*>(p), n); };
  for (const auto& s : surfaces) {
    std::uint8_t c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<std::uint8_t>(std::lround(std::clamp(s.material.tint[k], 0.0, 1.0) * 255));
    for (std::size_t i = 0; i < s.mesh.points.size(); ++i) {
      raw(s.mesh.points[i].data(), 12);
      raw(s.mesh.normals[i].data(), 12);
      raw(c, 3);
    }
  }
  int base = 0;
  for (const auto& s : surfaces) {
    for (const auto& t : s.mesh.triangles) {
      const std::uint8_t three = 3;
      raw(&three, 1);
      const int idx[3] = {t[0] + base, t[1] + base, t[2] + base};
      raw(idx, 12);
    }
    base += static_cast<int>(s.mesh.points.size());
  }
  writeFileAtomically(path, data);
}

}  // namespace mapfuse::sim
