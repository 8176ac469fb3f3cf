#include "mapfuse/io/g2o.hpp"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "text_parse.hpp"

namespace mapfuse::io {
namespace {

using detail::parseDouble;
using detail::parseUnsigned;
using detail::where;

constexpr int kSymbolIndexBits = 56;
constexpr std::uint64_t kSymbolIndexMask = (std::uint64_t{1} << kSymbolIndexBits) - 1;

bool isSymbolKey(std::uint64_t key) {
  const auto letter = static_cast<char>(key >> kSymbolIndexBits);
  return letter >= 'a' && letter <= 'z';
}

struct RawVertex {
  std::uint64_t key = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::string at;  // "file:line: "
};

struct RawEdge {
  std::uint64_t from = 0, to = 0;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();
  std::string at;
  std::size_t file = 0;
};

struct RawFile {
  std::vector<RawVertex> vertices;
  std::vector<RawEdge> edges;
  std::vector<std::pair<std::uint64_t, std::string>> fixed;
};

/// Parses x y z qx qy qz qw starting at fields[first]; the quaternion is normalised, and must
/// have been close to unit length (files print ~6 digits).
Eigen::Isometry3d parsePose(const std::vector<std::string_view>& f, std::size_t first,
                            const std::string& file, std::size_t line) {
  static const char* names[] = {"x", "y", "z", "qx", "qy", "qz", "qw"};
  double v[7];
  for (int i = 0; i < 7; ++i) v[i] = parseDouble(f[first + i], file, line, names[i]);
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-2)
    throw IoError(where(file, line) + "quaternion (" + std::string(f[first + 3]) + ", " +
                  std::string(f[first + 4]) + ", " + std::string(f[first + 5]) + ", " +
                  std::string(f[first + 6]) + ") has norm " + std::to_string(norm) +
                  ", expected 1");
  q.normalize();
  return poseFromTranslationQuaternion({v[0], v[1], v[2]}, q);
}

void expectFields(const std::vector<std::string_view>& f, std::size_t n, const std::string& file,
                  std::size_t line) {
  if (f.size() != n)
    throw IoError(where(file, line) + std::string(f[0]) + " has " + std::to_string(f.size() - 1) +
                  " values, expected " + std::to_string(n - 1) +
                  (f.size() < n ? " (truncated line?)" : ""));
}

RawFile parseFile(const std::string& path) {
  std::string text;
  try {
    text = readFile(path);
  } catch (const IoError&) {
    throw IoError("cannot read g2o file '" + path + "': it does not exist or is not readable");
  }
  RawFile out;
  detail::forEachLine(text, [&](std::size_t line, std::string_view content) {
    const auto f = detail::splitFields(content);
    if (f.empty() || f[0][0] == '#') return;
    const std::string_view tag = f[0];
    if (tag == "VERTEX_SE3:QUAT") {
      expectFields(f, 9, path, line);
      out.vertices.push_back({parseUnsigned(f[1], path, line, "vertex id"),
                              parsePose(f, 2, path, line), where(path, line)});
    } else if (tag == "EDGE_SE3:QUAT") {
      expectFields(f, 31, path, line);
      RawEdge e;
      e.from = parseUnsigned(f[1], path, line, "first vertex id");
      e.to = parseUnsigned(f[2], path, line, "second vertex id");
      e.T_from_to = parsePose(f, 3, path, line);
      std::size_t k = 10;
      for (int i = 0; i < 6; ++i)
        for (int j = i; j < 6; ++j) {
          e.information(i, j) = e.information(j, i) =
              parseDouble(f[k++], path, line, "information entry");
        }
      e.at = where(path, line);
      out.edges.push_back(std::move(e));
    } else if (tag == "FIX") {
      if (f.size() < 2) throw IoError(where(path, line) + "FIX without a vertex id");
      for (std::size_t i = 1; i < f.size(); ++i)
        out.fixed.emplace_back(parseUnsigned(f[i], path, line, "fixed vertex id"),
                               where(path, line));
    } else {
      throw IoError(where(path, line) + "unsupported g2o record '" + std::string(tag) +
                    "' (mapfuse reads VERTEX_SE3:QUAT, EDGE_SE3:QUAT and FIX)");
    }
  });
  return out;
}

EdgeKind kindOf(const NodeId& a, const NodeId& b) {
  if (a.robot != b.robot) return EdgeKind::kLink;
  return std::abs(a.index - b.index) == 1 ? EdgeKind::kOdometry : EdgeKind::kLoopClosure;
}

}  // namespace

std::uint64_t symbolKey(const NodeId& id) {
  if (id.robot < 1 || id.robot > 26)
    throw InputError("node " + id.str() +
                     ": a GTSAM Symbol id needs a robot in 1..26 (letters 'a'..'z')");
  if (id.index < 0 || static_cast<std::uint64_t>(id.index) > kSymbolIndexMask)
    throw InputError("node " + id.str() + ": a GTSAM Symbol index must be in 0..2^56-1");
  const auto letter = static_cast<std::uint64_t>('a' + id.robot - 1);
  return (letter << kSymbolIndexBits) | static_cast<std::uint64_t>(id.index);
}

NodeId nodeFromSymbolKey(std::uint64_t key) {
  if (!isSymbolKey(key))
    throw InputError("id " + std::to_string(key) +
                     " is not a GTSAM Symbol with a letter 'a'..'z' in its top 8 bits");
  const auto letter = static_cast<char>(key >> kSymbolIndexBits);
  return {letter - 'a' + 1, static_cast<std::int64_t>(key & kSymbolIndexMask)};
}

G2oReadResult readG2oDetailed(const std::vector<std::string>& paths,
                              const G2oReadOptions& options) {
  if (paths.empty()) throw InputError("readG2oFiles: no files given");
  std::vector<RawFile> files;
  files.reserve(paths.size());
  for (const auto& p : paths) files.push_back(parseFile(p));

  G2oReadResult result;
  result.ids = options.ids;
  if (result.ids == G2oIds::kAuto) {
    // Symbol ids only when every vertex looks like one (plain ids are small integers).
    bool any = false, all = true;
    for (const auto& f : files)
      for (const auto& v : f.vertices) {
        any = true;
        all = all && isSymbolKey(v.key);
      }
    result.ids = any && all ? G2oIds::kSymbol : G2oIds::kPlain;
  }
  auto toNode = [&](std::uint64_t key, const std::string& at) -> NodeId {
    if (result.ids == G2oIds::kSymbol) {
      if (!isSymbolKey(key))
        throw IoError(at + "id " + std::to_string(key) +
                      " is not a GTSAM Symbol key (letter 'a'..'z' in the top 8 bits)");
      return nodeFromSymbolKey(key);
    }
    if (key > static_cast<std::uint64_t>(INT64_MAX))
      throw IoError(at + "id " + std::to_string(key) + " is too large for a plain id");
    return {options.robot, static_cast<std::int64_t>(key)};
  };

  PoseGraph& graph = result.graph;
  for (const auto& f : files)
    for (const auto& v : f.vertices) {
      PoseNode node;
      node.id = toNode(v.key, v.at);
      if (graph.hasNode(node.id)) continue;  // the same vertex listed by two files: first wins
      node.T_world_node = v.pose;
      graph.addNode(node);
    }
  for (const auto& f : files)
    for (const auto& [key, at] : f.fixed) {
      const NodeId id = toNode(key, at);
      if (!graph.hasNode(id))
        throw IoError(at + "FIX names vertex " + std::to_string(key) + " which no file defines");
      graph.node(id).fixed = true;
    }

  // Pairs seen per file, to drop an edge another file already contributed.
  std::map<std::pair<NodeId, NodeId>, std::size_t> first_file;
  for (std::size_t fi = 0; fi < files.size(); ++fi) {
    for (const auto& raw : files[fi].edges) {
      PoseEdge e;
      e.from = toNode(raw.from, raw.at);
      e.to = toNode(raw.to, raw.at);
      e.T_from_to = raw.T_from_to;
      e.information = raw.information;
      e.kind = kindOf(e.from, e.to);
      if (!graph.hasNode(e.from) || !graph.hasNode(e.to)) {
        if (!options.drop_dangling_edges)
          throw IoError(raw.at + "edge " + std::to_string(raw.from) + " -> " +
                        std::to_string(raw.to) + " refers to a vertex that no file defines");
        result.dangling_edges.push_back(e);
        continue;
      }
      const auto key = e.to < e.from ? std::make_pair(e.to, e.from) : std::make_pair(e.from, e.to);
      auto [it, inserted] = first_file.emplace(key, fi);
      if (!inserted && it->second != fi) {
        ++result.duplicate_edges;
        continue;
      }
      graph.addEdge(e);
    }
  }
  return result;
}

PoseGraph readG2oFiles(const std::vector<std::string>& paths, const G2oReadOptions& options) {
  return readG2oDetailed(paths, options).graph;
}

PoseGraph readG2o(const std::string& path, const G2oReadOptions& options) {
  return readG2oDetailed({path}, options).graph;
}

std::string formatG2o(const PoseGraph& graph, const G2oWriteOptions& options) {
  G2oIds ids = options.ids;
  const auto robots = graph.robots();
  if (ids == G2oIds::kAuto) ids = robots.size() > 1 ? G2oIds::kSymbol : G2oIds::kPlain;
  if (ids == G2oIds::kPlain && robots.size() > 1 && options.robot < 0)
    throw InputError("cannot write a graph of " + std::to_string(robots.size()) +
                     " robots with plain g2o ids (they would collide): use Symbol ids or write "
                     "one robot per file");
  auto key = [&](const NodeId& id) -> std::string {
    if (ids == G2oIds::kSymbol) return std::to_string(symbolKey(id));
    if (id.index < 0) throw InputError("node " + id.str() + " has a negative index");
    return std::to_string(id.index);
  };
  auto pose = [](std::ostringstream& out, const Eigen::Isometry3d& T) {
    const Eigen::Vector3d t = T.translation();
    Eigen::Quaterniond q(T.rotation());
    q.normalize();
    for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()})
      out << ' ' << detail::formatDouble(v);
  };
  const bool all = options.robot < 0;
  std::ostringstream out;
  for (const auto& [id, node] : graph.nodes()) {
    if (!all && id.robot != options.robot) continue;
    out << "VERTEX_SE3:QUAT " << key(id);
    pose(out, node.T_world_node);
    out << '\n';
  }
  for (const auto& e : graph.edges()) {
    if (!all && e.from.robot != options.robot && e.to.robot != options.robot) continue;
    if (ids == G2oIds::kPlain && e.from.robot != e.to.robot)
      throw InputError("edge " + e.from.str() + " -> " + e.to.str() +
                       " joins two robots: plain g2o ids cannot express it, use Symbol ids");
    out << "EDGE_SE3:QUAT " << key(e.from) << ' ' << key(e.to);
    pose(out, e.T_from_to);
    for (int i = 0; i < 6; ++i)
      for (int j = i; j < 6; ++j) out << ' ' << detail::formatDouble(e.information(i, j));
    out << '\n';
  }
  for (const auto& [id, node] : graph.nodes())
    if (node.fixed && (all || id.robot == options.robot)) out << "FIX " << key(id) << '\n';
  return out.str();
}

void writeG2o(const PoseGraph& graph, const std::string& path, const G2oWriteOptions& options) {
  writeFileAtomically(path, formatG2o(graph, options));
}

}  // namespace mapfuse::io
