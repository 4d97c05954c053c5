// BVH parser (any joint names, channel orders, 3 or 6 channels per joint), its forward kinematics and unit rule.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/text.h"

namespace ego4o::mocap {

using core::Mat3;
using core::Vec3;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

struct BvhJoint {
  std::string name;
  int parent = -1;
  Vec3 offset = Vec3::Zero();
  bool has_offset = false;
  bool end_site = false;
  // Channels in file order: kind 0..2 = X/Y/Z position, 3..5 = X/Y/Z rotation.
  std::vector<int> channels;
  int first_channel = 0;  // index of this joint's first value in a frame line
  int line = 0;
};

}  // namespace

UnitGuess detect_bvh_unit(const std::vector<int>& parents, const std::vector<Vec3>& rest_offsets_units) {
  // Path length from the root to every joint; the longest is the chain pelvis -> fingertip for most
  // skeletons (floor root -> head or fingertip where the root sits on the floor, as in Bandai's files).
  const size_t n = parents.size();
  std::vector<double> path(n, 0.0);
  double longest = 0.0;
  for (size_t j = 0; j < n; ++j) {
    path[j] = parents[j] < 0 ? 0.0 : path[parents[j]] + rest_offsets_units[j].norm();
    longest = std::max(longest, path[j]);
  }
  struct Candidate {
    double mpu;
    const char* name;
  };
  static constexpr Candidate kCandidates[] = {
      {1.0, "m"}, {0.01, "cm"}, {0.001, "mm"}, {0.0254, "inch"}, {0.0254 / 0.45, "Acclaim unit (length 0.45)"}};
  constexpr double kHumanChainM = 1.2;  // pelvis -> fingertip of an adult, about 1.0-1.4 m
  UnitGuess best;
  best.chain_length_units = longest;
  double best_err = 1e300;
  for (const auto& c : kCandidates) {
    const double err = longest > 0 ? std::abs(std::log(longest * c.mpu / kHumanChainM)) : 0.0;
    if (err < best_err) {
      best_err = err;
      best.metres_per_unit = c.mpu;
      best.name = c.name;
    }
  }
  return best;
}

SourceMotion load_bvh(const std::string& path, double fps, double metres_per_unit) {
  const std::string buf = text::read_file(path);
  text::LineReader r(buf, path);
  std::vector<BvhJoint> joints;
  std::vector<int> stack;  // open joints
  int pending = -1;        // declared joint whose '{' has not been seen
  int total_channels = 0;
  bool seen_hierarchy = false, seen_motion = false;
  std::vector<std::string_view> tok;
  std::string_view line;
  std::unordered_set<std::string> names;

  auto open_brace = [&]() {
    if (pending < 0) r.fail("'{' without a ROOT, JOINT or End Site before it");
    stack.push_back(pending);
    pending = -1;
  };
  auto current = [&]() -> BvhJoint& {
    if (pending >= 0) r.fail("OFFSET/CHANNELS before the joint's '{'");
    if (stack.empty()) r.fail("OFFSET/CHANNELS outside any joint");
    return joints[stack.back()];
  };

  while (r.next(line)) {
    line = text::trim(line);
    if (line.empty()) continue;
    text::split_ws(line, tok);
    const std::string_view key = tok[0];
    if (key == "HIERARCHY") {
      seen_hierarchy = true;
      continue;
    }
    if (!seen_hierarchy) r.fail("expected HIERARCHY, got " + text::quoted(line));
    if (key == "ROOT" || key == "JOINT" || key == "End") {
      if (pending >= 0) r.fail("a joint declared before the previous one's '{'");
      if (!stack.empty() && joints[stack.back()].end_site) r.fail(std::string(key) + " inside an End Site");
      BvhJoint j;
      j.line = r.line_no();
      if (key == "End") {
        if (tok.size() < 2 || tok[1] != "Site") r.fail("expected 'End Site'");
        if (stack.empty()) r.fail("End Site outside any joint");
        j.end_site = true;
        j.name = joints[stack.back()].name + "_end";
      } else {
        // Names may hold spaces ("Bip01 Pelvis"): the rest of the line, less a trailing '{'.
        std::string_view name = text::trim(line.substr(key.size()));
        bool brace = false;
        if (!name.empty() && name.back() == '{') {
          name = text::trim(name.substr(0, name.size() - 1));
          brace = true;
        }
        if (name.empty()) r.fail(std::string(key) + " without a name");
        if (key == "ROOT" && !joints.empty()) r.fail("a second ROOT (only one skeleton per file is supported)");
        if (key == "JOINT" && stack.empty()) r.fail("JOINT outside the ROOT");
        j.name = std::string(name);
        if (brace) {
          j.parent = stack.empty() ? -1 : stack.back();
          joints.push_back(std::move(j));
          if (!names.insert(joints.back().name).second) r.fail("joint name '" + joints.back().name + "' used twice");
          check_import_size(path, r.line_no(), 0, static_cast<int>(joints.size()));
          stack.push_back(static_cast<int>(joints.size()) - 1);
          continue;
        }
      }
      j.parent = stack.empty() ? -1 : stack.back();
      joints.push_back(std::move(j));
      if (!names.insert(joints.back().name).second) r.fail("joint name '" + joints.back().name + "' used twice");
      check_import_size(path, r.line_no(), 0, static_cast<int>(joints.size()));
      pending = static_cast<int>(joints.size()) - 1;
      if (tok.back() == "{" && key == "End") open_brace();
      continue;
    }
    if (key == "{") {
      open_brace();
      if (tok.size() > 1) r.fail("text after '{'");
      continue;
    }
    if (key == "}") {
      if (pending >= 0) r.fail("'}' before the joint's '{'");
      if (stack.empty()) r.fail("unbalanced '}'");
      stack.pop_back();
      if (tok.size() > 1) r.fail("text after '}'");
      continue;
    }
    if (key == "OFFSET") {
      BvhJoint& j = current();
      if (tok.size() != 4) r.fail("OFFSET needs 3 numbers, got " + std::to_string(tok.size() - 1));
      if (j.has_offset) r.fail("second OFFSET for '" + j.name + "'");
      j.offset = Vec3(text::need_double(r, tok[1], "OFFSET x"), text::need_double(r, tok[2], "OFFSET y"),
                      text::need_double(r, tok[3], "OFFSET z"));
      j.has_offset = true;
      continue;
    }
    if (key == "CHANNELS") {
      BvhJoint& j = current();
      if (j.end_site) r.fail("CHANNELS in an End Site");
      if (!j.channels.empty()) r.fail("second CHANNELS for '" + j.name + "'");
      if (tok.size() < 2) r.fail("CHANNELS without a count");
      const long n = text::need_int(r, tok[1], "CHANNELS count");
      if (n < 0 || n > 6) r.fail("CHANNELS count must be 0..6, got " + std::to_string(n));
      if (static_cast<long>(tok.size()) - 2 != n) {
        r.fail("CHANNELS says " + std::to_string(n) + " but names " + std::to_string(tok.size() - 2));
      }
      int seen = 0;
      for (long i = 0; i < n; ++i) {
        const std::string_view c = tok[2 + i];
        int kind = -1;
        if (c.size() == 9 && text::iequals(c.substr(1), "position")) kind = 0;
        if (c.size() == 9 && text::iequals(c.substr(1), "rotation")) kind = 3;
        const char a = c.empty() ? '?' : c[0];
        const int axis = (a == 'X' || a == 'x') ? 0 : (a == 'Y' || a == 'y') ? 1 : (a == 'Z' || a == 'z') ? 2 : -1;
        if (kind < 0 || axis < 0) r.fail("unknown channel " + text::quoted(c));
        kind += axis;
        if (seen & (1 << kind)) r.fail("channel " + text::quoted(c) + " repeated");
        seen |= 1 << kind;
        j.channels.push_back(kind);
      }
      j.first_channel = total_channels;
      total_channels += static_cast<int>(n);
      continue;
    }
    if (key == "MOTION") {
      if (pending >= 0 || !stack.empty()) r.fail("MOTION before every joint is closed with '}'");
      seen_motion = true;
      break;
    }
    r.fail("unknown keyword " + text::quoted(key) + " in HIERARCHY");
  }
  if (!seen_hierarchy) r.fail("not a BVH file: no HIERARCHY");
  if (!seen_motion) r.fail("no MOTION section (truncated?)");
  if (joints.empty()) r.fail("no joints");
  for (const auto& j : joints) {
    if (!j.has_offset) throw ParseError(path, j.line, "joint '" + j.name + "' has no OFFSET");
  }

  // Frames: and Frame Time: lines (the colon may be detached).
  long declared_frames = -1;
  int frames_line = 0;
  double frame_time = 0.0;
  while ((declared_frames < 0 || frame_time <= 0.0) && r.next(line)) {
    line = text::trim(line);
    if (line.empty()) continue;
    text::split_ws(line, tok);
    if (declared_frames < 0) {
      // Exactly "Frames: N" or "Frames : N": a stray token would leave it unclear which number is meant.
      if (!((tok[0] == "Frames:" && tok.size() == 2) || (tok[0] == "Frames" && tok.size() == 3 && tok[1] == ":"))) {
        r.fail("expected 'Frames: N', got " + text::quoted(line));
      }
      declared_frames = text::need_int(r, tok.back(), "Frames");
      frames_line = r.line_no();
      if (declared_frames < 0) r.fail("bad Frames line " + text::quoted(line));
    } else {
      const bool attached = tok.size() == 3 && tok[0] == "Frame" && tok[1] == "Time:";
      const bool detached = tok.size() == 4 && tok[0] == "Frame" && tok[1] == "Time" && tok[2] == ":";
      if (!attached && !detached) r.fail("expected 'Frame Time: dt', got " + text::quoted(line));
      frame_time = text::need_double(r, tok.back(), "Frame Time");
      if (!(frame_time >= 1.0 / kMaxFileFps && frame_time <= 1.0 / kMinFileFps)) {
        r.fail("Frame Time " + std::string(tok.back()) + " s is outside [0.001, 1] (1 to 1000 frames per second)");
      }
    }
  }
  if (declared_frames < 0) r.fail("no 'Frames:' line after MOTION (truncated?)");
  if (!(frame_time > 0)) r.fail("no 'Frame Time:' line after MOTION (truncated?)");
  if (declared_frames == 0) r.fail("the file declares 0 frames");

  std::vector<double> values;
  // Reserve no more than the rest of the file can hold (a value takes at least two bytes), whatever Frames says.
  values.reserve(std::min(static_cast<size_t>(declared_frames) * std::max(total_channels, 1), buf.size() / 2 + 1));
  long frames = 0;
  while (r.next(line)) {
    line = text::trim(line);
    if (line.empty()) continue;
    if (frames == declared_frames) r.fail("more frame lines than 'Frames: " + std::to_string(declared_frames) + "'");
    text::split_ws(line, tok);
    if (static_cast<int>(tok.size()) != total_channels) {
      r.fail("frame " + std::to_string(frames) + " has " + std::to_string(tok.size()) + " values, the channels need " +
             std::to_string(total_channels));
    }
    for (const auto& t : tok) {
      double v;
      if (!text::parse_double(t, v)) r.fail("bad number " + text::quoted(t) + " in frame " + std::to_string(frames));
      values.push_back(v);
    }
    ++frames;
  }
  if (frames != declared_frames) {
    r.fail("'Frames: " + std::to_string(declared_frames) + "' but only " + std::to_string(frames) +
           " frame lines (truncated?)");
  }

  SourceMotion m;
  m.file = path;
  m.format = Format::kBvh;
  const int J = static_cast<int>(joints.size());
  std::vector<Vec3> offsets_units(J);
  for (int j = 0; j < J; ++j) {
    m.joint_names.push_back(joints[j].name);
    m.parents.push_back(joints[j].parent);
    offsets_units[j] = joints[j].offset;
  }
  if (metres_per_unit > 0) {
    m.metres_per_unit = metres_per_unit;
    m.unit_rule = "given by the caller";
  } else {
    const UnitGuess g = detect_bvh_unit(m.parents, offsets_units);
    m.metres_per_unit = g.metres_per_unit;
    m.unit_rule = "detected " + g.name + " (longest rest chain " + std::to_string(g.chain_length_units) + " units)";
  }
  const double s = m.metres_per_unit;
  for (int j = 0; j < J; ++j) m.rest_offset_m.push_back(offsets_units[j] * s);

  // Frame rate: the caller's, else descriptions.tsv where it names this file, else Frame Time.
  const double file_fps = 1.0 / frame_time;
  if (fps > 0) {
    m.fps = fps;
  } else {
    m.fps = file_fps;
    const auto d = Descriptions::for_file(path);
    if (d && d->fps > 0 && std::abs(d->fps - file_fps) > 0.01 * d->fps) {
      spdlog::warn("{}: Frame Time says {:.3f} Hz, descriptions.tsv says {:.3f} Hz; using descriptions.tsv", path,
                   file_fps, d->fps);
      m.fps = d->fps;
    }
  }

  // Forward kinematics: local = translation (OFFSET, or the position channels where present) and the
  // rotation channels composed in file order (Rz * Rx * Ry for "Zrotation Xrotation Yrotation").
  check_import_size(path, frames_line, frames, J);
  m.p_world_m = core::JointSeq(static_cast<int>(frames), J);
  m.R_world_joint.assign(static_cast<size_t>(frames) * J, Mat3::Identity());
  for (long t = 0; t < frames; ++t) {
    const double* v = values.data() + static_cast<size_t>(t) * total_channels;
    for (int j = 0; j < J; ++j) {
      const BvhJoint& bj = joints[j];
      Vec3 local_t = bj.offset;
      Mat3 local_R = Mat3::Identity();
      for (size_t c = 0; c < bj.channels.size(); ++c) {
        const int kind = bj.channels[c];
        const double x = v[bj.first_channel + c];
        if (kind < 3) {
          local_t[kind] = x;
        } else {
          local_R = local_R * core::axis_rotation(static_cast<char>('X' + kind - 3), x * kDegToRad);
        }
      }
      local_t *= s;
      const int p = bj.parent;
      if (p < 0) {
        m.p_world_m.at(static_cast<int>(t), j) = local_t;
        m.rot(static_cast<int>(t), j) = local_R;
      } else {
        const Mat3& Rp = m.rot(static_cast<int>(t), p);
        m.p_world_m.at(static_cast<int>(t), j) = m.p_world_m.at(static_cast<int>(t), p) + Rp * local_t;
        m.rot(static_cast<int>(t), j) = Rp * local_R;
      }
    }
  }
  return m;
}

}  // namespace ego4o::mocap
