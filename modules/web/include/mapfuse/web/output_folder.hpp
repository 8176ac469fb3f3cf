#pragma once
// What the viewer shows of one output folder (`mapfuse run --out DIR`, or the folder a live
// `mapfuse serve` refreshes atomically): report.json, the fused map, each robot's trajectory, the
// link-nodes as pairs of poses, the map's up direction, and a version that changes whenever one
// of these files is replaced. Every file is resolved inside the folder: a name that is a symlink
// leading out of it is refused (AccessError), so the viewer never serves anything else.
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace mapfuse::web {

/// The parts of a folder the page loads separately; each has its own version stamp.
struct FolderStamps {
  std::string report, map, trajectories, links;
  /// Changes whenever any part does; also carries report.json's own "version" when it has one.
  std::string combined() const;
};

class OutputFolder {
 public:
  /// `point_budget`: most points /api/map sends. Throws IoError when `dir` is not a folder.
  OutputFolder(std::string dir, std::size_t point_budget);
  ~OutputFolder();

  const std::string& dir() const { return dir_; }

  /// Stats the files (cheap): what the page polls.
  FolderStamps stamps() const;
  /// {"version", "report_version", "parts": {...}}.
  nlohmann::json versionJson() const;

  /// report.json as it is ({} when the folder has none yet).
  nlohmann::json report() const;
  /// The binary map payload (map_payload.hpp), re-encoded only when the map file changed.
  /// Empty map (header only) when the folder has no map yet.
  std::shared_ptr<const std::string> mapPayload() const;
  /// {"robots": [{"name", "id", "color": "#rrggbb", "poses": [[t,x,y,z,qx,qy,qz,qw], ...]}]}.
  nlohmann::json trajectories() const;
  /// {"links": [{"observer", "observed", "accepted", "cue", "a": [x,y,z], "b": [x,y,z]}]}:
  /// report.json's fusion links placed at their nodes' poses in graph_fused.g2o.
  nlohmann::json links() const;
  /// {"up": [x,y,z], "up_source": "report" | "floor" | "cameras" | "default"}.
  nlohmann::json scene() const;

 private:
  struct Cache;
  std::string dir_;
  std::size_t budget_;
  std::unique_ptr<Cache> cache_;
};

/// The colour of the i-th robot (0-based) on the page: "#rrggbb".
std::string robotColor(std::size_t i);

}  // namespace mapfuse::web
