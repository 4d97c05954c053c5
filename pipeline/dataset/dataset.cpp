// Loading a built dataset: manifest.json plus raw little-endian float32 tensors (docs/DATA.md).
#include "pipeline/dataset/dataset.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pipeline/dataset/sha256.h"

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
  return v;
}

void load_split(const fs::path& dir, const std::string& name, const json& m, Split& s, bool tensors,
                const fs::path& manifest) {
  if (!m.contains("splits") || !m["splits"].contains(name)) {
    throw std::runtime_error(manifest.string() + ": no split '" + name + "'");
  }
  const json& j = m["splits"][name];
  s.windows = j.at("windows").get<int64_t>();
  s.frames = m.at("frames_per_window").get<int>();
  const json w = json::parse(read_text(dir / name / "windows.json"));
  s.clip_id = w.at("clip").get<std::vector<int>>();
  s.description_id = w.at("description").get<std::vector<int>>();
  s.subject = w.at("subject").get<std::vector<std::string>>();
  s.start = w.at("start").get<std::vector<int>>();
  s.mirrored = w.at("mirrored").get<std::vector<bool>>();
  // Datasets built before speed copies existed have no "speed": every window is as recorded.
  s.speed = w.contains("speed") ? w.at("speed").get<std::vector<double>>() : std::vector<double>(s.mirrored.size(), 1.0);
  if (static_cast<int64_t>(s.clip_id.size()) != s.windows) {
    throw std::runtime_error((dir / name / "windows.json").string() + ": window count differs from the manifest");
  }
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
  } catch (const json::parse_error& e) {
    throw std::runtime_error(manifest.string() + ": not valid JSON: " + e.what());
  }
  Dataset d;
  d.dir = dir_str;
  d.manifest_sha256 = sha256_hex(text);
  try {
    if (m.at("format").get<std::string>() != "ego4o-dataset") throw std::runtime_error("format is not ego4o-dataset");
    d.fps = m.at("fps").get<double>();
    d.window = m.at("window").get<int>();
    const auto mean = m.at("stats").at("mean").get<std::vector<float>>();
    const auto stdv = m.at("stats").at("std").get<std::vector<float>>();
    if (mean.size() != kFeatureDim || stdv.size() != kFeatureDim) throw std::runtime_error("stats must have 263 values");
    std::copy(mean.begin(), mean.end(), d.mean.begin());
    std::copy(stdv.begin(), stdv.end(), d.std.begin());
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
    load_split(dir, "train", m, d.train, load_tensors, manifest);
    load_split(dir, "val", m, d.val, load_tensors, manifest);
  } catch (const json::exception& e) {
    throw std::runtime_error(manifest.string() + ": " + e.what());
  }
  return d;
}

}  // namespace ego4o::dataset
