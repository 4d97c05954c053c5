// Loading a built dataset: manifest.json plus raw little-endian float32 tensors (docs/DATA.md).
#include "pipeline/dataset/dataset.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pipeline/dataset/sha256.h"
#include "pipeline/features/stats.h"

namespace ego4o::dataset {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error(p.string() + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<float> read_f32(const fs::path& p, int64_t expected_values) {
  std::ifstream in(p, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(p.string() + ": cannot open");
  const auto bytes = static_cast<int64_t>(in.tellg());
  if (bytes != expected_values * 4) {
    throw std::runtime_error(p.string() + ": holds " + std::to_string(bytes) + " bytes, the manifest says " +
                             std::to_string(expected_values * 4));
  }
  std::vector<float> v(static_cast<size_t>(expected_values));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), bytes);
  if (!in) throw std::runtime_error(p.string() + ": short read");
  // The builder writes finite values only (inspect checks the physics): a NaN here is damage, and it would come
  // out as NaN metrics or a NaN training loss far from its cause.
  const auto bad = std::find_if(v.begin(), v.end(), [](float x) { return !std::isfinite(x); });
  if (bad != v.end()) {
    throw std::runtime_error(p.string() + ": value " + std::to_string(bad - v.begin()) + " is " +
                             (std::isnan(*bad) ? "NaN" : "infinite") + ": the file is damaged; rebuild the dataset");
  }
  return v;
}

// Every id a window holds indexes the manifest's lists (inspect, the evaluations' per-description tables), so
// one out of range is refused here rather than read past a vector's end later.
void check_ids(const fs::path& file, const char* key, const std::vector<int>& ids, size_t count) {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || static_cast<size_t>(ids[i]) >= count) {
      throw std::runtime_error(file.string() + ": " + key + "[" + std::to_string(i) + "] = " + std::to_string(ids[i]) +
                               " is not one of the manifest's " + std::to_string(count) + " " + key + "s");
    }
  }
}

void load_split(const fs::path& dir, const std::string& name, const json& m, Split& s, bool tensors,
                const fs::path& manifest, const Dataset& d) {
  if (!m.contains("splits") || !m["splits"].contains(name)) {
    throw std::runtime_error(manifest.string() + ": no split '" + name + "'");
  }
  const json& j = m["splits"][name];
  s.windows = j.at("windows").get<int64_t>();
  s.frames = m.at("frames_per_window").get<int>();
  const fs::path windows_file = dir / name / "windows.json";
  try {
    const json w = json::parse(read_text(windows_file));
    s.clip_id = w.at("clip").get<std::vector<int>>();
    s.description_id = w.at("description").get<std::vector<int>>();
    s.subject = w.at("subject").get<std::vector<std::string>>();
    s.start = w.at("start").get<std::vector<int>>();
    s.mirrored = w.at("mirrored").get<std::vector<bool>>();
    // Datasets built before speed copies existed have no "speed": every window is as recorded.
    s.speed =
        w.contains("speed") ? w.at("speed").get<std::vector<double>>() : std::vector<double>(s.mirrored.size(), 1.0);
  } catch (const json::exception& e) {
    throw std::runtime_error(windows_file.string() + ": " + e.what());
  }
  for (const size_t n : {s.clip_id.size(), s.description_id.size(), s.subject.size(), s.start.size(), s.mirrored.size(),
                         s.speed.size()}) {
    if (static_cast<int64_t>(n) != s.windows) {
      throw std::runtime_error(windows_file.string() + ": an array holds " + std::to_string(n) +
                               " entries, the manifest says " + std::to_string(s.windows) + " windows");
    }
  }
  check_ids(windows_file, "clip", s.clip_id, d.clips.size());
  check_ids(windows_file, "description", s.description_id, d.descriptions.size());
  if (!tensors) return;
  const int64_t wf = s.windows * s.frames;
  s.features = read_f32(dir / name / "features.f32", wf * kFeatureDim);
  s.joints = read_f32(dir / name / "joints.f32", wf * kJoints * 3);
  s.imu = read_f32(dir / name / "imu.f32", wf * kImuLocations * kImuValues);
  if (j.at("files").contains("imu_noisy")) {
    s.imu_noisy = read_f32(dir / name / "imu_noisy.f32", wf * kImuLocations * kImuValues);
  }
}

}  // namespace

Dataset load_dataset(const std::string& dir_str, bool load_tensors) {
  const fs::path dir(dir_str);
  const fs::path manifest = dir / "manifest.json";
  const std::string text = read_text(manifest);
  json m;
  try {
    m = json::parse(text);
  } catch (const json::exception& e) {
    throw std::runtime_error(manifest.string() + ": not valid JSON: " + e.what());
  }
  Dataset d;
  d.dir = dir_str;
  d.manifest_sha256 = sha256_hex(text);
  auto bad = [&](const std::string& what) { return std::runtime_error(manifest.string() + ": " + what); };
  try {
    if (m.at("format").get<std::string>() != "ego4o-dataset") throw bad("format is not ego4o-dataset");
    // nlohmann reads true as 1: counts must be integers in the file, not merely convertible to one.
    auto integer = [&](const char* key) {
      if (!m.at(key).is_number_integer()) throw bad(std::string(key) + " must be an integer");
      return m.at(key).get<int>();
    };
    const int version = integer("version");
    if (version != kDatasetVersion) {
      throw bad("version " + std::to_string(version) + ", this build reads version " + std::to_string(kDatasetVersion));
    }
    if (const int feature_dim = integer("feature_dim"); feature_dim != kFeatureDim) {
      throw bad("feature_dim " + std::to_string(feature_dim) + ", the features have " + std::to_string(kFeatureDim));
    }
    d.fps = m.at("fps").get<double>();
    d.window = integer("window");
    if (!(d.fps > 0) || !std::isfinite(d.fps)) throw bad("fps " + std::to_string(d.fps) + " must be > 0");
    if (integer("frames_per_window") < 1) throw bad("frames_per_window must be >= 1");
    const auto mean = m.at("stats").at("mean").get<std::vector<float>>();
    const auto stdv = m.at("stats").at("std").get<std::vector<float>>();
    if (mean.size() != kFeatureDim || stdv.size() != kFeatureDim) throw bad("stats must have 263 values");
    features::FeatureStats stats;
    std::copy(mean.begin(), mean.end(), stats.mean.begin());
    std::copy(stdv.begin(), stdv.end(), stats.std.begin());
    stats.check(manifest.string() + ": stats");  // training divides by std: a zero or NaN would train on inf
    d.mean = stats.mean;
    d.std = stats.std;
    for (const auto& desc : m.at("descriptions")) {
      d.descriptions.push_back(desc.at("description").get<std::string>());
      d.texts.push_back(desc.value("text", ""));
    }
    for (const auto& c : m.at("clips")) {
      ClipInfo ci;
      ci.source = c.at("source").get<std::string>();
      ci.subject = c.at("subject").get<std::string>();
      ci.split = c.at("split").get<std::string>();
      ci.source_fps = c.at("source_fps").get<double>();
      ci.frames = c.at("frames").get<int>();
      ci.description_id = c.at("description").get<int>();
      d.clips.push_back(std::move(ci));
    }
    for (size_t i = 0; i < d.clips.size(); ++i) {
      const int id = d.clips[i].description_id;
      if (id < 0 || static_cast<size_t>(id) >= d.descriptions.size()) {
        throw bad("clips[" + std::to_string(i) + "].description = " + std::to_string(id) + " is not one of the " +
                  std::to_string(d.descriptions.size()) + " descriptions");
      }
    }
    load_split(dir, "train", m, d.train, load_tensors, manifest, d);
    load_split(dir, "val", m, d.val, load_tensors, manifest, d);
  } catch (const json::exception& e) {
    throw std::runtime_error(manifest.string() + ": " + e.what());
  }
  return d;
}

}  // namespace ego4o::dataset
