#pragma once
// g2o pose graphs (VERTEX_SE3:QUAT, EDGE_SE3:QUAT, FIX) to and from mapfuse::PoseGraph.
//
//   VERTEX_SE3:QUAT id x y z qx qy qz qw                 node-to-world pose
//   EDGE_SE3:QUAT id1 id2 x y z qx qy qz qw I11 I12 .. I16 I22 .. I66
//                                                        T_id1_id2 and the upper triangle of the
//                                                        6x6 information, translation first
//   FIX id                                               node held constant
//
// The information's rotation block is taken as it is, as information on the rotation vector
// (the convention of Ceres' pose_graph_3d and GTSAM's readG2o: residual [t; 2 q_vec] ~ [t; Log R]).
// Ids: plain integers (the robot comes from the caller) or GTSAM Symbol keys (robot letter in
// the top 8 bits, 'a' -> robot 1, 'b' -> robot 2, ..., pose index in the low 56 bits), as in the
// per-robot files of distributed-mapper. See docs/formats.md.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::io {

enum class G2oIds {
  kPlain,   ///< id = node index; robot given by the options
  kSymbol,  ///< GTSAM Symbol: robot = letter - 'a' + 1, index = low 56 bits
  kAuto,    ///< reading only: Symbol when every vertex id has a letter 'a'..'z' in its top byte
};

struct G2oReadOptions {
  G2oIds ids = G2oIds::kAuto;
  int robot = 1;  ///< robot of every node for plain ids
  /// An edge whose vertex is in no file read is an IoError unless this is set; then it is dropped
  /// and counted (a single robot's file of a multi-robot set has such inter-robot edges).
  bool drop_dangling_edges = false;
};

struct G2oWriteOptions {
  G2oIds ids = G2oIds::kPlain;  ///< kAuto means kSymbol when the graph has more than one robot
  /// Write only this robot's nodes and the edges touching them (-1: all), like one robot's file
  /// of a multi-robot set; inter-robot edges then appear in both robots' files.
  int robot = -1;
};

/// What a read found beyond the graph itself.
struct G2oReadResult {
  PoseGraph graph;
  std::vector<PoseEdge> dangling_edges;  ///< dropped edges (drop_dangling_edges only)
  std::size_t duplicate_edges = 0;       ///< edges seen in an earlier file and not added again
  G2oIds ids = G2oIds::kPlain;           ///< the id convention actually used
};

/// Reads one g2o file. Throws IoError "file:line: what is wrong" on a malformed or truncated line.
PoseGraph readG2o(const std::string& path, const G2oReadOptions& options = {});

/// Reads several files into one graph: vertices of all files first, then edges. An edge between
/// the same two vertices (either direction) as an edge of an earlier file is a duplicate and is
/// added once (inter-robot edges appear in both robots' files).
PoseGraph readG2oFiles(const std::vector<std::string>& paths, const G2oReadOptions& options = {});

/// As readG2oFiles, with the dropped and duplicate edges reported.
G2oReadResult readG2oDetailed(const std::vector<std::string>& paths,
                              const G2oReadOptions& options = {});

/// Writes atomically (temporary file, then rename). Throws InputError when the graph cannot be
/// expressed with the chosen ids (plain ids and several robots, Symbol and robot outside 1..26).
void writeG2o(const PoseGraph& graph, const std::string& path, const G2oWriteOptions& options = {});

/// The g2o text of a graph, as writeG2o would write it.
std::string formatG2o(const PoseGraph& graph, const G2oWriteOptions& options = {});

/// GTSAM Symbol key of a node (robot 1 -> 'a'); throws InputError outside 'a'..'z' or 2^56.
std::uint64_t symbolKey(const NodeId& id);
/// Inverse of symbolKey; throws InputError when the top byte is not 'a'..'z'.
NodeId nodeFromSymbolKey(std::uint64_t key);

}  // namespace mapfuse::io
