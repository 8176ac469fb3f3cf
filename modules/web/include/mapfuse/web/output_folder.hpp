#pragma once
// What the viewer shows of one output folder (`mapfuse run --out DIR`, `mapfuse serve --out DIR`):
// report.json, the fused map, each robot's trajectory, the link-nodes as pairs of poses, the map's
// up direction, and a version that changes whenever one of these files is replaced.
//
// A live run publishes into DIR/live (fusion.live.folder), replacing that whole folder at once
// per version, and writes DIR's own outputs at the end. The folder shown is the current one:
// DIR/live while its report.json is newer than DIR/report.json (or DIR has none), else DIR itself;
// so a page follows a run from its first live version to its final outputs.
//
// Every file is resolved inside the folder: a name (or a live folder) that is a symlink leading
// out of it is refused (AccessError), so the viewer never serves anything else.
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace mapfuse::web {

/// The parts of a folder the page loads separately; each has its own version stamp.
struct FolderStamps {
  std::string folder;  ///< the folder they were taken in (OutputFolder::current())
  std::string report, map, trajectories, links;
  /// Changes whenever any part does; also carries report.json's own "version" when it has one.
  std::string combined() const;
};

class OutputFolder {
 public:
  /// `point_budget`: most points /api/map sends; `live_name`: the live folder inside `dir`
  /// ("" = never follow one). Throws IoError when `dir` is not a folder.
  OutputFolder(std::string dir, std::size_t point_budget, std::string live_name = "live");
  ~OutputFolder();

  const std::string& dir() const { return dir_; }
  /// The folder read now: dir()/live during a live run, else dir().
  std::string current() const;

  /// Stats the files (cheap): what the page polls.
  FolderStamps stamps() const;
  /// {"version", "report_version", "live", "parts": {...}}; "live" is true while the live folder
  /// is shown.
  nlohmann::json versionJson() const;

  /// report.json as it is ({} when the folder has none yet).
  nlohmann::json report() const;
  /// The binary map payload (map_payload.hpp), re-encoded only when the map file changed.
  /// Empty map (header only) when the folder has no map yet.
  std::shared_ptr<const std::string> mapPayload() const;
  /// The map as a delta from version `since` (a payload's "version", the same as versionJson's
  /// parts.map) when that version is one of the last 16 read; else the whole map.
  std::shared_ptr<const std::string> mapPayload(const std::string& since) const;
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
  std::string live_name_;
  std::unique_ptr<Cache> cache_;
};

/// The colour of the i-th robot (0-based) on the page: "#rrggbb".
std::string robotColor(std::size_t i);

}  // namespace mapfuse::web
