#pragma once
// A loaded YAML pipeline (DESIGN §3): ${VAR} / ${VAR:-default} expansion in scalars, --set
// overrides, and positions (file:line:column) for every error message.
#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace mapfuse {

class Config {
 public:
  /// Loads a YAML file; `overrides` are "key.path=value" strings applied after expansion
  /// (list items by index: robots.0.grabber.params.last=99). Throws IoError / ConfigError.
  static Config load(const std::string& path, const std::vector<std::string>& overrides = {});
  /// Parses YAML text; `name` stands for the file in messages.
  static Config fromString(const std::string& text, const std::string& name = "<string>",
                           const std::vector<std::string>& overrides = {});

  const YAML::Node& root() const { return root_; }
  const std::string& file() const { return file_; }
  /// "file:line:column" of a node (1-based), or "file (--set)" for nodes made by overrides.
  std::string where(const YAML::Node& node) const;

 private:
  std::string file_;
  YAML::Node root_;
  std::vector<YAML::Node> overridden_;  ///< nodes set by --set (their marks mean nothing)
};

/// Expands ${VAR} and ${VAR:-default} with `lookup` (the environment by default).
/// Throws ConfigError naming the variable when it is unset and has no default.
std::string expandVariables(
    const std::string& text,
    const std::function<std::optional<std::string>(const std::string&)>& lookup = {});

/// Throws ConfigError at the first key of `map` not in `allowed`, with the valid names.
void checkKeys(const Config& cfg, const YAML::Node& map, const std::vector<std::string>& allowed,
               const std::string& what);

/// Returns map[key] or throws ConfigError "missing key" with the map's position.
YAML::Node require(const Config& cfg, const YAML::Node& map, const std::string& key,
                   const std::string& what);

/// A stage as written in YAML: {type: NAME, params: {...}}.
struct StageSpec {
  std::string type;
  YAML::Node params;  ///< map or null
  YAML::Node node;    ///< the whole stage node, for positions

  StageSpec() = default;
  StageSpec(std::string t, YAML::Node p, YAML::Node n)
      : type(std::move(t)), params(std::move(p)), node(std::move(n)) {}
  StageSpec(const StageSpec&) = default;
  // yaml-cpp's Node::operator= writes into the referenced node (and throws when either side is
  // undefined); a StageSpec is a handle, so assignment rebinds instead.
  StageSpec& operator=(const StageSpec& other) {
    type = other.type;
    params.reset(other.params);
    node.reset(other.node);
    return *this;
  }
};
/// Parses and checks a stage node (must be a map with `type` and optional `params`).
StageSpec parseStageSpec(const Config& cfg, const YAML::Node& node, const std::string& what);

/// "a, b, c"
std::string joinNames(const std::vector<std::string>& names);
/// " (did you mean 'x'?)" when a close name exists, "" otherwise.
std::string suggestion(const std::string& name, const std::vector<std::string>& candidates);
/// Short text of a node for messages (scalar value, "a map", "a list").
std::string describeNode(const YAML::Node& node);

}  // namespace mapfuse
