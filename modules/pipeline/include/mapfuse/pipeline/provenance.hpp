#pragma once
// What a run was, so that it can be repeated: report.json's "provenance" section holds the
// resolved pipeline (every stage's parameters written out, defaults included, data paths
// absolute), the --set overrides, the mapfuse version and git commit it was built from, and the
// data folders it read. `mapfuse run --from report.json` runs the same configuration again.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse {

/// The mapfuse version and the git commit of the source tree it was built from ("unknown"
/// outside git; "-dirty" appended when the tree had uncommitted changes).
std::string mapfuseVersion();
std::string mapfuseGitCommit();

/// The pipeline as it ran: `cfg`'s tree with every stage node's params completed from the
/// registry's defaults and relative data paths made absolute (against the working directory).
YAML::Node resolvedPipeline(const Config& cfg, const PluginRegistry& registry);

/// report.json's "provenance": {mapfuse_version, git_commit, config_file, working_directory,
/// overrides, data_folders, pipeline}.
nlohmann::json runProvenance(const Config& cfg, const PluginRegistry& registry,
                             const std::vector<std::string>& overrides);

/// The pipeline a report.json recorded (its "provenance.pipeline"), with `overrides` applied on
/// top; positions in messages name the original pipeline file. Throws IoError when the file
/// cannot be read, ConfigError when it is not a report of a run.
Config configFromReport(const std::string& report_path,
                        const std::vector<std::string>& overrides = {});

}  // namespace mapfuse
