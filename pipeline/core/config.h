// YAML configuration: typed structs filled from a file, validated once at load, errors naming file:line:key.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace ego4o::core {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, int line, const std::string& key, const std::string& what);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

// Reads one YAML mapping into struct fields; each read records the key so that unknown keys (typos)
// are reported by finish(). Errors carry the file, the 1-based line and the dotted key path.
class ConfigReader {
 public:
  ConfigReader(YAML::Node node, std::string file, std::string path = "");

  static ConfigReader load_file(const std::string& file);
  static ConfigReader from_string(const std::string& text, const std::string& name = "<string>");

  bool has(const std::string& key) const;
  template <typename T>
  void get(const std::string& key, T& out);  // optional: keeps `out` (the default) when absent
  template <typename T>
  void require(const std::string& key, T& out);
  ConfigReader child(const std::string& key);                  // a nested mapping (empty when absent)
  std::vector<ConfigReader> sequence(const std::string& key);  // a list of mappings
  YAML::Node raw(const std::string& key);                      // for driver-specific blocks validated by the driver

  // Throws on any key that was never read.
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  void check(bool ok, const std::string& key, const std::string& what) const {
    if (!ok) fail(key, what);
  }
  const std::string& file() const { return file_; }
  const YAML::Node& node() const { return node_; }
  // The line of `key` (of this mapping when the key is absent): for errors found after loading.
  int line_of(const std::string& key) const;

 private:
  std::string full_key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::set<std::string> read_;
};

namespace detail {
template <typename T>
struct is_float_vector : std::false_type {};
template <typename F>
struct is_float_vector<std::vector<F>> : std::is_floating_point<F> {};
}  // namespace detail

template <typename T>
void ConfigReader::get(const std::string& key, T& out) {
  read_.insert(key);
  if (!node_.IsMap() || !node_[key]) return;
  try {
    out = node_[key].as<T>();
  } catch (const YAML::Exception& e) {
    fail(key, "has the wrong type (" + std::string(e.what()) + ")");
  }
  // YAML spells infinity and NaN as .inf and .nan; no setting means either, and one would pass a
  // "> 0" range check and fail much later without naming this key.
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(out)) fail(key, "must be a finite number");
  } else if constexpr (detail::is_float_vector<T>::value) {
    for (const auto v : out) {
      if (!std::isfinite(v)) fail(key, "must hold finite numbers only");
    }
  }
}

template <typename T>
void ConfigReader::require(const std::string& key, T& out) {
  if (!has(key)) fail(key, "is required");
  get(key, out);
}

}  // namespace ego4o::core
