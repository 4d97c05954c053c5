// CMU exp-map CSV parser (3 + 3*38 floats a row) and the published row-vector forward kinematics.
#include <nlohmann/json.hpp>

#include <filesystem>

#include "pipeline/core/paths.h"
#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/text.h"

namespace ego4o::mocap {

namespace fs = std::filesystem;
using core::Mat3;
using core::Vec3;

namespace {

// The exp-map set is in Acclaim units of the CMU subjects (skeleton.json "units"): 0.0254 / 0.45 m.
constexpr double kAsfUnitM = 0.0254 / 0.45;
// Native rate of the set (skeleton.json "frame"; data README table): every frame of the 120 Hz capture.
constexpr double kExpmapFps = 120.0;

struct ExpmapSkeleton {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Vec3> offsets;  // ASF units
};

ExpmapSkeleton read_skeleton(const std::string& path) {
  const std::string buf = text::read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(buf);
  } catch (const nlohmann::json::exception& e) {  // also out_of_range: a number like 1e400
    throw ParseError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  ExpmapSkeleton s;
  try {
    const auto& joints = j.at("joints");
    for (size_t i = 0; i < joints.size(); ++i) {
      const auto& e = joints[i];
      // get<int>() truncates 0.7 to 0 and is undefined for 1e30: whole numbers only.
      for (const char* key : {"index", "parent"}) {
        const auto& v = e.at(key);
        if (!v.is_number_integer() || v.get<int64_t>() < -1 || v.get<int64_t>() > 100000) {
          throw ParseError(path, 0,
                           "joint " + std::to_string(i) + ": '" + key + "' must be a whole number, got " + v.dump());
        }
      }
      if (e.at("index").get<int>() != static_cast<int>(i)) throw ParseError(path, 0, "joints out of index order");
      const int parent = e.at("parent").get<int>();
      if (parent >= static_cast<int>(i) || (parent < 0 && i != 0) || (i == 0 && parent != -1)) {
        throw ParseError(path, 0, "joint " + std::to_string(i) + " has an invalid parent " + std::to_string(parent));
      }
      const auto& o = e.at("offset");
      if (o.size() != 3) throw ParseError(path, 0, "joint " + std::to_string(i) + ": offset needs 3 numbers");
      s.names.push_back(e.at("name").get<std::string>());
      s.parents.push_back(parent);
      s.offsets.emplace_back(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
    }
  } catch (const nlohmann::json::exception& e) {
    throw ParseError(path, 0, std::string("unexpected skeleton layout: ") + e.what());
  }
  if (s.names.empty()) throw ParseError(path, 0, "no joints");
  return s;
}

std::optional<std::string> find_skeleton_json(const std::string& csv_path) {
  std::error_code ec;
  fs::path d = fs::absolute(fs::path(csv_path), ec).parent_path();
  for (int up = 0; up < 8 && !d.empty(); ++up) {
    for (const fs::path& c : {d / "skeleton.json", d / "cmu-expmap" / "skeleton.json"}) {
      if (fs::is_regular_file(c, ec)) return c.string();
    }
    if (d == d.parent_path()) break;
    d = d.parent_path();
  }
  if (auto shared = core::find_shared_data()) {
    const fs::path c = fs::path(*shared) / "cmu-expmap" / "skeleton.json";
    if (fs::is_regular_file(c, ec)) return c.string();
  }
  return std::nullopt;
}

}  // namespace

SourceMotion load_expmap_csv(const std::string& path, const std::string& skeleton_json, double fps) {
  std::string skel_path = skeleton_json;
  if (skel_path.empty()) {
    auto found = find_skeleton_json(path);
    if (!found) throw std::runtime_error(path + ": no cmu-expmap/skeleton.json found above it or in the shared data");
    skel_path = *found;
  }
  const ExpmapSkeleton s = read_skeleton(skel_path);
  const int J = static_cast<int>(s.names.size());
  const int per_row = 3 + 3 * J;

  const std::string buf = text::read_file(path);
  text::LineReader r(buf, path);
  std::vector<double> values;
  std::vector<std::string_view> tok;
  std::string_view line;
  int frames = 0;
  while (r.next(line)) {
    line = text::trim(line);
    if (line.empty()) continue;
    text::split_char(line, ',', tok);
    if (static_cast<int>(tok.size()) != per_row) {
      r.fail("row has " + std::to_string(tok.size()) + " values, expected " + std::to_string(per_row) +
             " (root position + 3 per joint of " + skel_path + ")");
    }
    for (size_t i = 0; i < tok.size(); ++i) {
      double v;
      if (!text::parse_double(tok[i], v))
        r.fail("bad number " + text::quoted(tok[i]) + " in column " + std::to_string(i + 1));
      values.push_back(v);
    }
    ++frames;
  }
  if (frames == 0) r.fail("no rows");

  SourceMotion m;
  m.file = path;
  m.format = Format::kExpmapCsv;
  m.fps = fps > 0 ? fps : kExpmapFps;
  m.metres_per_unit = kAsfUnitM;
  m.unit_rule = "Acclaim units (skeleton.json)";
  m.joint_names = s.names;
  m.parents = s.parents;
  for (const auto& o : s.offsets) m.rest_offset_m.push_back(o * kAsfUnitM);
  m.p_world_m = core::JointSeq(frames, J);
  m.R_world_joint.assign(static_cast<size_t>(frames) * J, Mat3::Identity());

  // skeleton.json "forward_kinematics", row-vector form: R_i = expmap(r_i) * R_parent, x_i = offset_i * R_parent +
  // x_parent. In column form the world rotation is its transpose: Rc_i = Rc_parent * expmap(r_i)^T, and
  // x_i = x_parent + Rc_parent * offset_i, which is the BVH convention of SourceMotion.
  for (int t = 0; t < frames; ++t) {
    const double* v = values.data() + static_cast<size_t>(t) * per_row;
    const Vec3 root(v[0], v[1], v[2]);
    for (int j = 0; j < J; ++j) {
      const Vec3 rotvec(v[3 + 3 * j], v[4 + 3 * j], v[5 + 3 * j]);
      const Mat3 local = core::axis_angle_to_matrix(rotvec).transpose();
      const int p = s.parents[j];
      if (p < 0) {
        m.p_world_m.at(t, j) = (s.offsets[j] + root) * kAsfUnitM;
        m.rot(t, j) = local;
      } else {
        m.p_world_m.at(t, j) = m.p_world_m.at(t, p) + m.rot(t, p) * m.rest_offset_m[j];
        m.rot(t, j) = m.rot(t, p) * local;
      }
    }
  }
  return m;
}

}  // namespace ego4o::mocap
