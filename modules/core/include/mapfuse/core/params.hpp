#pragma once
// One Params struct per stage (STYLE §2): every field has a default, a unit and a doc line, and
// validate() explains what is wrong. A struct lists its fields once, in visit(); the same list
// parses YAML strictly (unknown keys are errors), describes the parameters for `mapfuse describe`
// and writes the resolved values back to YAML.
//
//   struct VoxelParams {
//     double leaf_size_m = 0.01;
//     template <class V> void visit(V& v) {
//       v.param("leaf_size_m", leaf_size_m, "m", "Edge length of one voxel.");
//     }
//     std::string validate() const { return leaf_size_m > 0 ? "" : "leaf_size_m must be > 0"; }
//   };
//
// Enums are written by name: v.choice("norm", norm, {{"hamming", Norm::kHamming}, ...}, "doc").
// A group of fields with a Params struct of its own is a nested map: v.section("loop_gate", gate,
// "doc") (described as loop_gate.min_inliers, ...). A renamed key stays readable for old files:
// v.deprecated("loop_min_inliers", gate.min_inliers, "loop_gate.min_inliers") reads it (with a
// warning) but describes and writes only the new name.
#include <cstdint>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse {

struct ParamInfo {
  std::string name;
  std::string type;           ///< "double", "int", "bool", "string", "list<double>", "enum", ...
  std::string default_value;  ///< as it would be written in YAML
  std::string unit;           ///< "m", "rad", "px", "" for none
  std::string doc;
  std::vector<std::string> choices;  ///< for enums
};

template <class E>
using EnumTable = std::vector<std::pair<const char*, E>>;

namespace detail {

template <class T>
struct ParamType;
template <>
struct ParamType<bool> {
  static const char* name() { return "bool"; }
};
template <>
struct ParamType<int> {
  static const char* name() { return "int"; }
};
template <>
struct ParamType<std::int64_t> {
  static const char* name() { return "int"; }
};
template <>
struct ParamType<double> {
  static const char* name() { return "double"; }
};
template <>
struct ParamType<float> {
  static const char* name() { return "float"; }
};
template <>
struct ParamType<std::string> {
  static const char* name() { return "string"; }
};
template <>
struct ParamType<std::vector<double>> {
  static const char* name() { return "list<double>"; }
};
template <>
struct ParamType<std::vector<int>> {
  static const char* name() { return "list<int>"; }
};
template <>
struct ParamType<std::vector<std::string>> {
  static const char* name() { return "list<string>"; }
};

/// Logs that a deprecated parameter was read (once per call; the message names the new key).
void warnDeprecated(const std::string& message);

template <class T>
std::string toYamlText(const T& value) {
  YAML::Emitter out;
  out << YAML::Flow << value;
  return out.c_str();
}

/// Parses one scalar or sequence strictly; throws ConfigError with position on a wrong type.
template <class T>
T decodeStrict(const Config& cfg, const YAML::Node& node, const std::string& key,
               const std::string& owner) {
  auto fail = [&]() -> ConfigError {
    return ConfigError(cfg.where(node) + ": parameter '" + key + "' of " + owner + " expects " +
                       ParamType<T>::name() + ", got '" + describeNode(node) + "'");
  };
  if constexpr (std::is_same_v<T, std::vector<double>> || std::is_same_v<T, std::vector<int>> ||
                std::is_same_v<T, std::vector<std::string>>) {
    if (!node.IsSequence()) throw fail();
    T out;
    for (const auto& item : node) {
      if (!item.IsScalar()) throw fail();
      try {
        out.push_back(item.as<typename T::value_type>());
      } catch (const YAML::Exception&) {
        throw fail();
      }
    }
    return out;
  } else {
    if (!node.IsScalar()) throw fail();
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      throw fail();
    }
  }
}

}  // namespace detail

/// Reads a Params struct from a YAML map, remembering which keys were used.
class ParamReader {
 public:
  ParamReader(const Config& cfg, const YAML::Node& map, std::string owner)
      : cfg_(cfg), map_(map), owner_(std::move(owner)) {}

  template <class T>
  void param(const char* key, T& value, const char* /*unit*/, const char* /*doc*/) {
    known_.emplace_back(key);
    if (!map_ || !map_.IsMap()) return;
    const YAML::Node node = map_[key];
    if (!node.IsDefined() || node.IsNull()) return;
    value = detail::decodeStrict<T>(cfg_, node, key, owner_);
  }

  template <class E>
  void choice(const char* key, E& value, const EnumTable<E>& table, const char* /*doc*/) {
    known_.emplace_back(key);
    if (!map_ || !map_.IsMap()) return;
    const YAML::Node node = map_[key];
    if (!node.IsDefined() || node.IsNull()) return;
    const auto name = detail::decodeStrict<std::string>(cfg_, node, key, owner_);
    std::vector<std::string> names;
    for (const auto& [n, e] : table) {
      if (name == n) {
        value = e;
        return;
      }
      names.emplace_back(n);
    }
    throw ConfigError(cfg_.where(node) + ": parameter '" + key + "' of " + owner_ + " is '" + name +
                      "'; valid values: " + joinNames(names));
  }

  template <class S>
  void section(const char* key, S& value, const char* /*doc*/);

  template <class T>
  void deprecated(const char* key, T& value, const char* replacement) {
    known_.emplace_back(key);
    if (!map_ || !map_.IsMap()) return;
    const YAML::Node node = map_[key];
    if (!node.IsDefined() || node.IsNull()) return;
    value = detail::decodeStrict<T>(cfg_, node, key, owner_);
    detail::warnDeprecated(cfg_.where(node) + ": parameter '" + key + "' of " + owner_ +
                           " is deprecated; write '" + replacement + "'");
  }

  const std::vector<std::string>& knownKeys() const { return known_; }

 private:
  const Config& cfg_;
  YAML::Node map_;
  std::string owner_;
  std::vector<std::string> known_;
};

/// Collects ParamInfo from a default-constructed Params struct.
class ParamDescriber {
 public:
  template <class T>
  void param(const char* key, T& value, const char* unit, const char* doc) {
    infos_.push_back({key, detail::ParamType<T>::name(), detail::toYamlText(value), unit, doc, {}});
  }
  template <class E>
  void choice(const char* key, E& value, const EnumTable<E>& table, const char* doc) {
    ParamInfo info{key, "enum", "", "", doc, {}};
    for (const auto& [n, e] : table) {
      info.choices.emplace_back(n);
      if (e == value) info.default_value = n;
    }
    infos_.push_back(std::move(info));
  }
  template <class S>
  void section(const char* key, S& value, const char* doc) {
    ParamDescriber inner;
    value.visit(inner);
    for (ParamInfo& info : inner.take()) {
      info.name = std::string(key) + "." + info.name;
      if (info.doc.rfind("...", 0) != 0) info.doc = std::string(doc) + ": " + info.doc;
      infos_.push_back(std::move(info));
    }
  }
  template <class T>
  void deprecated(const char*, T&, const char*) {}
  std::vector<ParamInfo> take() { return std::move(infos_); }

 private:
  std::vector<ParamInfo> infos_;
};

/// Writes the resolved values of a Params struct into a YAML map (for report.json / logs).
class ParamWriter {
 public:
  template <class T>
  void param(const char* key, T& value, const char*, const char*) {
    node_[key] = value;
  }
  template <class E>
  void choice(const char* key, E& value, const EnumTable<E>& table, const char*) {
    for (const auto& [n, e] : table)
      if (e == value) node_[key] = n;
  }
  template <class S>
  void section(const char* key, S& value, const char*) {
    ParamWriter inner;
    value.visit(inner);
    node_[key] = inner.node();
  }
  template <class T>
  void deprecated(const char*, T&, const char*) {}
  YAML::Node node() const { return node_; }

 private:
  YAML::Node node_{YAML::NodeType::Map};
};

/// Parses `params` (a YAML map or null) into P, strictly: unknown keys and wrong types throw
/// ConfigError with file:line:column and the valid names; then P::validate() must return "".
namespace detail {
/// Reads `params` into `p` through visit(), then fails on any key visit() did not name.
template <class P>
void readStrictly(const Config& cfg, const YAML::Node& params, const std::string& owner, P& p) {
  if (params.IsDefined() && !params.IsNull() && !params.IsMap())
    throw ConfigError(cfg.where(params) + ": params of " + owner + " must be a map, got '" +
                      describeNode(params) + "'");
  ParamReader reader(cfg, params, owner);
  p.visit(reader);
  if (params.IsDefined() && params.IsMap()) {
    for (const auto& kv : params) {
      const auto key = kv.first.as<std::string>();
      bool found = false;
      for (const auto& k : reader.knownKeys()) found = found || k == key;
      if (!found)
        throw ConfigError(cfg.where(kv.first) + ": unknown parameter '" + key + "' for " + owner +
                          suggestion(key, reader.knownKeys()) +
                          "; valid parameters: " + joinNames(reader.knownKeys()));
    }
  }
}
}  // namespace detail

template <class S>
void ParamReader::section(const char* key, S& value, const char*) {
  known_.emplace_back(key);
  if (!map_ || !map_.IsMap()) return;
  const YAML::Node node = map_[key];
  if (!node.IsDefined() || node.IsNull()) return;
  const std::string owner = owner_ + " (section " + key + ")";
  detail::readStrictly(cfg_, node, owner, value);
  const std::string problem = value.validate();
  if (!problem.empty())
    throw ConfigError(cfg_.where(node) + ": invalid params of " + owner + ": " + problem);
}

template <class P>
P parseParams(const Config& cfg, const YAML::Node& params, const std::string& owner) {
  P p;
  detail::readStrictly(cfg, params, owner, p);
  const std::string problem = p.validate();
  if (!problem.empty())
    throw ConfigError(cfg.where(params) + ": invalid params of " + owner + ": " + problem);
  return p;
}

/// Parses a Params struct with no YAML at all (defaults) and validates it.
template <class P>
std::vector<ParamInfo> describeParams() {
  P p;
  ParamDescriber d;
  p.visit(d);
  return d.take();
}

template <class P>
YAML::Node paramsToYaml(const P& params) {
  P copy = params;
  ParamWriter w;
  copy.visit(w);
  return w.node();
}

}  // namespace mapfuse
