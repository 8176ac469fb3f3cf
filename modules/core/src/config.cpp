#include "mapfuse/core/config.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/params.hpp"

namespace mapfuse {
namespace {

std::optional<std::string> fromEnvironment(const std::string& name) {
  const char* v = std::getenv(name.c_str());
  if (v == nullptr) return std::nullopt;
  return std::string(v);
}

void expandTree(YAML::Node node, const Config& cfg,
                const std::function<std::optional<std::string>(const std::string&)>& lookup) {
  if (node.IsScalar()) {
    const std::string text = node.Scalar();
    if (text.find("${") == std::string::npos) return;
    try {
      node = expandVariables(text, lookup);
    } catch (const ConfigError& e) {
      throw ConfigError(cfg.where(node) + ": " + e.what());
    }
  } else if (node.IsSequence() || node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (node.IsMap())
        expandTree(it->second, cfg, lookup);
      else
        expandTree(*it, cfg, lookup);
    }
  }
}

YAML::Node applyOverride(YAML::Node root, const std::string& assignment, const std::string& file) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set '" + assignment + "' must look like key.path=value");
  const std::string path = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) {
    if (part.empty()) throw ConfigError("--set '" + assignment + "': empty key in '" + path + "'");
    parts.push_back(part);
  }
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set '" + assignment + "': value is not valid YAML: " + e.msg);
  }
  // Walk with a vector of nodes: yaml-cpp's Node assignment rebinds references, so we keep every
  // level alive and assign into the parent at the end.
  std::vector<YAML::Node> chain{root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node cur = chain.back();
    const std::string& key = parts[i];
    if (cur.IsSequence()) {
      char* end = nullptr;
      const long idx = std::strtol(key.c_str(), &end, 10);
      if (*end != '\0' || idx < 0 || static_cast<std::size_t>(idx) >= cur.size())
        throw ConfigError("--set '" + assignment + "': '" + key +
                          "' is not an index of the list at '" + path + "' in " + file);
      chain.push_back(cur[static_cast<std::size_t>(idx)]);
    } else {
      // yaml-cpp throws its own BadSubscript on a scalar; say what is wrong instead.
      if (!cur.IsMap() && !cur.IsNull())
        throw ConfigError("--set '" + assignment + "': '" + path + "' goes through a scalar value");
      if (!cur[key]) cur[key] = YAML::Node(YAML::NodeType::Map);
      chain.push_back(cur[key]);
    }
  }
  YAML::Node parent = chain.back();
  const std::string& last = parts.back();
  if (parent.IsSequence()) {
    char* end = nullptr;
    const long idx = std::strtol(last.c_str(), &end, 10);
    if (*end != '\0' || idx < 0 || static_cast<std::size_t>(idx) >= parent.size())
      throw ConfigError("--set '" + assignment + "': '" + last + "' is not an index of the list");
    parent[static_cast<std::size_t>(idx)] = parsed;
    return parent[static_cast<std::size_t>(idx)];
  }
  if (parent.IsMap() || parent.IsNull()) {
    parent[last] = parsed;
    return parent[last];
  }
  throw ConfigError("--set '" + assignment + "': '" + path + "' goes through a scalar value");
}

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string expandVariables(
    const std::string& text,
    const std::function<std::optional<std::string>(const std::string&)>& lookup_in) {
  const auto& lookup = lookup_in ? lookup_in : fromEnvironment;
  std::string out;
  std::size_t i = 0;
  while (i < text.size()) {
    if (text.compare(i, 2, "${") != 0) {
      out += text[i++];
      continue;
    }
    const auto close = text.find('}', i + 2);
    if (close == std::string::npos) throw ConfigError("unterminated '${' in '" + text + "'");
    const std::string body = text.substr(i + 2, close - i - 2);
    const auto dflt = body.find(":-");
    const std::string name = body.substr(0, dflt);
    if (name.empty()) throw ConfigError("empty variable name in '" + text + "'");
    const auto value = lookup(name);
    if (value && !value->empty()) {
      out += *value;
    } else if (dflt != std::string::npos) {
      out += body.substr(dflt + 2);
    } else {
      throw ConfigError("environment variable '" + name + "' is not set (write ${" + name +
                        ":-default} for a default)");
    }
    i = close + 1;
  }
  return out;
}

Config Config::load(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open pipeline file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return fromString(ss.str(), path, overrides);
}

Config Config::fromString(const std::string& text, const std::string& name,
                          const std::vector<std::string>& overrides) {
  Config cfg;
  cfg.file_ = name;
  try {
    cfg.root_ = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  }
  if (!cfg.root_ || cfg.root_.IsNull()) cfg.root_ = YAML::Node(YAML::NodeType::Map);
  for (const auto& o : overrides) cfg.overridden_.push_back(applyOverride(cfg.root_, o, name));
  expandTree(cfg.root_, cfg, {});
  return cfg;
}

std::string Config::where(const YAML::Node& node) const {
  if (!node.IsDefined()) return file_;
  const YAML::Mark m = node.Mark();
  for (const auto& o : overridden_)
    if (o.is(node)) return file_ + " (--set)";
  if (m.is_null() || m.line < 0) return file_;
  return file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

void checkKeys(const Config& cfg, const YAML::Node& map, const std::vector<std::string>& allowed,
               const std::string& what) {
  if (!map.IsDefined() || map.IsNull()) return;
  if (!map.IsMap())
    throw ConfigError(cfg.where(map) + ": " + what + " must be a map, got '" + describeNode(map) +
                      "'");
  for (const auto& kv : map) {
    const auto key = kv.first.as<std::string>();
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
      throw ConfigError(cfg.where(kv.first) + ": unknown key '" + key + "' in " + what +
                        suggestion(key, allowed) + "; valid keys: " + joinNames(allowed));
  }
}

YAML::Node require(const Config& cfg, const YAML::Node& map, const std::string& key,
                   const std::string& what) {
  if (!map.IsMap() || !map[key])
    throw ConfigError(cfg.where(map) + ": " + what + " needs the key '" + key + "'");
  return map[key];
}

StageSpec parseStageSpec(const Config& cfg, const YAML::Node& node, const std::string& what) {
  if (!node.IsDefined() || !node.IsMap())
    throw ConfigError(cfg.where(node) + ": " + what +
                      " must be a map {type: NAME, params: {...}}, got '" + describeNode(node) +
                      "'");
  checkKeys(cfg, node, {"type", "params"}, what);
  const YAML::Node type = require(cfg, node, "type", what);
  if (!type.IsScalar()) throw ConfigError(cfg.where(type) + ": " + what + ".type must be a name");
  const YAML::Node params = node["params"];
  return StageSpec{type.Scalar(), params.IsDefined() ? params : YAML::Node(), node};
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "(none)" : out;
}

std::string suggestion(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, name.size() / 3) + 1;
  for (const auto& c : candidates) {
    const std::size_t d = editDistance(name, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

std::string describeNode(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing";
  if (node.IsNull()) return "null";
  if (node.IsScalar()) return node.Scalar();
  if (node.IsSequence()) return "a list";
  return "a map";
}

namespace detail {
void warnDeprecated(const std::string& message) {
  logger().warn("{}", message);
}
}  // namespace detail

}  // namespace mapfuse
