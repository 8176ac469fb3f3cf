#include "mapfuse/pipeline/provenance.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "mapfuse/core/error.hpp"
#include "mapfuse_build_info.hpp"  // generated at build time: kMapfuseVersion, kMapfuseGitCommit

namespace mapfuse {
namespace fs = std::filesystem;

std::string mapfuseVersion() {
  return kMapfuseVersion;
}
std::string mapfuseGitCommit() {
  return kMapfuseGitCommit;
}

namespace {

/// The registered types by name; a name several interfaces use maps to all of them.
std::multimap<std::string, TypeDescription> typesByName(const PluginRegistry& registry) {
  std::multimap<std::string, TypeDescription> out;
  for (auto& d : registry.describeAll()) out.emplace(d.type, std::move(d));
  return out;
}

bool isStageNode(const YAML::Node& n) {
  if (!n.IsMap() || !n["type"] || !n["type"].IsScalar()) return false;
  for (const auto& kv : n) {
    const auto key = kv.first.as<std::string>();
    if (key != "type" && key != "params") return false;
  }
  return true;
}

/// The description of stage node `n`: the one type of that name, or among several of the same
/// name the one whose parameters include every key written; nullptr when ambiguous or unknown.
const TypeDescription* describeStage(const std::multimap<std::string, TypeDescription>& types,
                                     const YAML::Node& n) {
  const auto [lo, hi] = types.equal_range(n["type"].as<std::string>());
  const TypeDescription* found = nullptr;
  for (auto it = lo; it != hi; ++it) {
    bool fits = true;
    if (n["params"] && n["params"].IsMap())
      for (const auto& kv : n["params"]) {
        bool known = false;
        const std::string key = kv.first.as<std::string>();
        for (const auto& p : it->second.params)  // a section's keys are "section.key"
          known = known || p.name == key || p.name.rfind(key + ".", 0) == 0;
        fits = fits && known;
      }
    if (!fits) continue;
    if (found) return nullptr;
    found = &it->second;
  }
  return found;
}

/// A path parameter of a grabber (path, folder, file) made absolute against the working folder.
bool isDataPathParam(const std::string& interface_name, const std::string& name) {
  if (interface_name != "grabber") return false;
  for (const char* suffix : {"path", "folder", "file", "dir"})
    if (name.size() >= std::string(suffix).size() &&
        name.compare(name.size() - std::string(suffix).size(), std::string::npos, suffix) == 0)
      return true;
  return false;
}

void completeStage(YAML::Node stage, const TypeDescription& d, std::vector<std::string>& data) {
  if (!stage["params"] || stage["params"].IsNull())
    stage["params"] = YAML::Node(YAML::NodeType::Map);
  for (const auto& p : d.params) {
    // A section's parameters are described as "section.key" (params.hpp); in YAML they are a
    // nested map, which is what the stage reads back.
    YAML::Node params = stage["params"];
    std::string key = p.name;
    for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.')) {
      const std::string section = key.substr(0, dot);
      if (!params[section] || !params[section].IsMap())
        params[section] = YAML::Node(YAML::NodeType::Map);
      params.reset(params[section]);  // rebind, not assign (assigning would copy into it)
      key = key.substr(dot + 1);
    }
    if (!params[key]) params[key] = YAML::Load(p.default_value);
    if (isDataPathParam(d.interface_name, p.name) && params[key].IsScalar()) {
      const std::string v = params[key].as<std::string>();
      if (v.empty()) continue;
      const std::string abs = fs::absolute(v).lexically_normal().string();
      params[key] = abs;
      data.push_back(abs);
    }
  }
}

void completeTree(YAML::Node n, const std::multimap<std::string, TypeDescription>& types,
                  std::vector<std::string>& data) {
  if (isStageNode(n)) {
    if (const TypeDescription* d = describeStage(types, n)) completeStage(n, *d, data);
    return;
  }
  if (n.IsMap())
    for (auto kv : n) completeTree(kv.second, types, data);
  else if (n.IsSequence())
    for (auto item : n) completeTree(item, types, data);
}

/// A YAML scalar as JSON: numbers and booleans as such, everything else a string.
nlohmann::json scalarToJson(const std::string& text) {
  if (text == "true") return true;
  if (text == "false") return false;
  if (!text.empty() && text.find_first_not_of("0123456789+-.eE") == std::string::npos) {
    char* end = nullptr;
    if (text.find_first_of(".eE") == std::string::npos) {
      const long long i = std::strtoll(text.c_str(), &end, 10);
      if (*end == '\0') return i;
    }
    const double d = std::strtod(text.c_str(), &end);
    if (*end == '\0') return d;
  }
  return text;
}

nlohmann::json toJson(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      nlohmann::json j = nlohmann::json::object();
      for (const auto& kv : n) j[kv.first.as<std::string>()] = toJson(kv.second);
      return j;
    }
    case YAML::NodeType::Sequence: {
      nlohmann::json j = nlohmann::json::array();
      for (const auto& item : n) j.push_back(toJson(item));
      return j;
    }
    case YAML::NodeType::Scalar:
      // A quoted scalar stays a string ("1" for a name), a plain one may be a number.
      return n.Tag() == "!" ? nlohmann::json(n.Scalar()) : scalarToJson(n.Scalar());
    default:
      return nullptr;
  }
}

/// resolvedPipeline(), and the data paths it made absolute.
YAML::Node resolve(const Config& cfg, const PluginRegistry& registry,
                   std::vector<std::string>& data) {
  YAML::Node root = YAML::Clone(cfg.root());
  completeTree(root, typesByName(registry), data);
  // The simulator's scene is found beside the pipeline file when it is not in the working folder.
  if (root["simulate"] && root["simulate"]["scene"] && root["simulate"]["scene"].IsScalar()) {
    fs::path p(root["simulate"]["scene"].as<std::string>());
    if (p.is_relative() && !fs::exists(p) && !cfg.file().empty())
      p = fs::path(cfg.file()).parent_path() / p;
    root["simulate"]["scene"] = fs::absolute(p).lexically_normal().string();
  }
  return root;
}

}  // namespace

YAML::Node resolvedPipeline(const Config& cfg, const PluginRegistry& registry) {
  std::vector<std::string> data;
  return resolve(cfg, registry, data);
}

nlohmann::json runProvenance(const Config& cfg, const PluginRegistry& registry,
                             const std::vector<std::string>& overrides) {
  std::vector<std::string> data;
  const YAML::Node resolved = resolve(cfg, registry, data);
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  return {
      {"mapfuse_version", mapfuseVersion()},
      {"git_commit", mapfuseGitCommit()},
      {"config_file",
       cfg.file().empty() ? std::string() : fs::absolute(cfg.file()).lexically_normal().string()},
      {"working_directory", cwd.string()},
      {"overrides", overrides},
      {"data_folders", data},
      {"pipeline", toJson(resolved)}};
}

Config configFromReport(const std::string& report_path, const std::vector<std::string>& overrides) {
  std::ifstream in(report_path);
  if (!in) throw IoError("cannot open report '" + report_path + "'");
  nlohmann::json report;
  try {
    in >> report;
  } catch (const nlohmann::json::exception& e) {
    throw IoError(report_path + ": not a JSON report: " + e.what());
  }
  if (!report.is_object() || !report.contains("provenance") ||
      !report["provenance"].contains("pipeline") || !report["provenance"]["pipeline"].is_object())
    throw ConfigError(report_path +
                      ": has no provenance.pipeline (not a report.json of `mapfuse run`, or one "
                      "written before mapfuse recorded its configuration)");
  const nlohmann::json& prov = report["provenance"];
  // JSON is YAML: the recorded tree loads as the pipeline it was. Messages name the original
  // pipeline file, which also anchors paths relative to it.
  const std::string name = prov.value("config_file", report_path);
  return Config::fromString(prov["pipeline"].dump(), name.empty() ? report_path : name, overrides);
}

}  // namespace mapfuse
