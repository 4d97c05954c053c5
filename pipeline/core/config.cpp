// YAML configuration reading with file/line/key error reporting.
#include "pipeline/core/config.h"

#include <map>

namespace ego4o::core {

ConfigError::ConfigError(const std::string& file, int line, const std::string& key, const std::string& what)
    : std::runtime_error(file + ":" + std::to_string(line) + ": key '" + key + "' " + what),
      file_(file),
      line_(line),
      key_(key) {}

ConfigReader::ConfigReader(YAML::Node node, std::string file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {
  if (node_ && !node_.IsNull() && !node_.IsMap()) {
    throw ConfigError(file_, node_.Mark().line + 1, path_.empty() ? "<root>" : path_, "must be a mapping");
  }
}

namespace {

// Aliases make the parsed tree a graph: `a: &x {b: *x}` contains itself, and a few lines of aliases
// that repeat each other expand to billions of values. Every config here is a few levels deep and a
// few hundred values large, so a walk past these bounds is refused rather than followed.
constexpr int kMaxConfigDepth = 32;
constexpr size_t kMaxConfigValues = 100000;

struct TreeCheck {
  const std::string& file;
  size_t values = 0;

  // yaml-cpp keeps both entries of a key given twice and node[key] finds the first, so a later edit of the
  // same key would be ignored without a word. Refused instead, at the second one's line.
  void walk(const YAML::Node& n, const std::string& path, int depth) {
    const std::string where = path.empty() ? "<root>" : path;
    if (depth > kMaxConfigDepth) {
      throw ConfigError(
          file, n.Mark().line + 1, where,
          "nests deeper than " + std::to_string(kMaxConfigDepth) + " levels (an alias that refers to itself?)");
    }
    if (++values > kMaxConfigValues) {
      throw ConfigError(file, n.Mark().line + 1, where,
                        "makes the file expand to more than " + std::to_string(kMaxConfigValues) +
                            " values (aliases that repeat each other?)");
    }
    if (n.IsMap()) {
      std::map<std::string, int> first_line;
      for (const auto& kv : n) {
        const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string();
        const std::string full = path.empty() ? key : path + "." + key;
        if (kv.first.IsScalar()) {
          const int line = kv.first.Mark().line + 1;
          const auto [it, fresh] = first_line.emplace(key, line);
          if (!fresh)
            throw ConfigError(file, line, full, "is given twice (first at line " + std::to_string(it->second) + ")");
        }
        walk(kv.second, full, depth + 1);
      }
    } else if (n.IsSequence()) {
      for (size_t i = 0; i < n.size(); ++i) walk(n[i], path + "[" + std::to_string(i) + "]", depth + 1);
    }
  }
};

void check_tree(const YAML::Node& root, const std::string& file) { TreeCheck{file}.walk(root, "", 0); }

}  // namespace

ConfigReader ConfigReader::load_file(const std::string& file) {
  try {
    YAML::Node root = YAML::LoadFile(file);
    check_tree(root, file);
    return ConfigReader(root, file);
  } catch (const YAML::BadFile&) {
    throw ConfigError(file, 0, "<root>", "cannot be read: file missing or unreadable");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file, e.mark.line + 1, "<root>", "is not valid YAML: " + e.msg);
  }
}

ConfigReader ConfigReader::from_string(const std::string& text, const std::string& name) {
  try {
    YAML::Node root = YAML::Load(text);
    check_tree(root, name);
    return ConfigReader(root, name);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(name, e.mark.line + 1, "<root>", "is not valid YAML: " + e.msg);
  }
}

bool ConfigReader::has(const std::string& key) const { return node_.IsMap() && node_[key]; }

int ConfigReader::line_of(const std::string& key) const {
  if (has(key)) {
    const auto m = node_[key].Mark();
    if (m.line >= 0) return m.line + 1;
  }
  const auto m = node_.Mark();
  return m.line >= 0 ? m.line + 1 : 0;
}

void ConfigReader::fail(const std::string& key, const std::string& what) const {
  throw ConfigError(file_, line_of(key), full_key(key), what);
}

ConfigReader ConfigReader::child(const std::string& key) {
  read_.insert(key);
  if (!has(key)) return ConfigReader(YAML::Node(YAML::NodeType::Map), file_, full_key(key));
  if (!node_[key].IsMap()) fail(key, "must be a mapping");
  return ConfigReader(node_[key], file_, full_key(key));
}

std::vector<ConfigReader> ConfigReader::sequence(const std::string& key) {
  read_.insert(key);
  std::vector<ConfigReader> out;
  if (!has(key)) return out;
  const YAML::Node seq = node_[key];
  if (!seq.IsSequence()) fail(key, "must be a list");
  for (size_t i = 0; i < seq.size(); ++i) {
    out.emplace_back(seq[i], file_, full_key(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

YAML::Node ConfigReader::raw(const std::string& key) {
  read_.insert(key);
  return has(key) ? node_[key] : YAML::Node();
}

void ConfigReader::finish() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar()) throw ConfigError(file_, kv.first.Mark().line + 1, full_key("?"), "a key must be a name");
    const std::string k = kv.first.as<std::string>();
    if (!read_.count(k)) {
      throw ConfigError(file_, kv.first.Mark().line + 1, full_key(k), "is not a known setting");
    }
  }
}

}  // namespace ego4o::core
