// Acclaim ASF (skeleton) and AMC (motion) parsers and their forward kinematics (docs/DATA.md).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <unordered_map>

#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/text.h"

namespace ego4o::mocap {

namespace fs = std::filesystem;
using core::Mat3;
using core::Vec3;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

// One rotation about a coordinate axis; a sequence of them is applied in listed order (Acclaim).
Mat3 apply_in_order(const int* axes, const double* angles_rad, int n) {
  Mat3 M = Mat3::Identity();
  for (int i = 0; i < n; ++i) M = core::axis_rotation(static_cast<char>('X' + axes[i]), angles_rad[i]) * M;
  return M;
}

int axis_of(char c) {
  switch (c) {
    case 'x':
    case 'X':
      return 0;
    case 'y':
    case 'Y':
      return 1;
    case 'z':
    case 'Z':
      return 2;
    default:
      return -1;
  }
}

struct AsfBone {
  std::string name;
  Vec3 dir = Vec3::Zero();
  double length = -1.0;
  Vec3 axis_angles = Vec3::Zero();
  std::string axis_order;
  bool has_dir = false, has_axis = false;
  std::vector<int> dof_axes;  // 0/1/2 for rx/ry/rz, in listed (= application) order
  Mat3 C = Mat3::Identity();  // R_world_rest_axisframe: the bone's local axis frame in the rest pose
  int parent = -1;            // bone index; -1 = the root
  bool placed = false;        // named as a child in :hierarchy
  int line = 0;
};

// A channel of the AMC root line: translation or rotation about an axis.
struct RootChannel {
  bool rotation;
  int axis;
};

struct AsfSkeleton {
  std::string file;
  double length_unit = 1.0;  // ":units length": file values * (1 / length_unit) are inches
  int length_line = 0;       // where it was given (0: not given)
  bool angle_deg = true;
  std::vector<RootChannel> root_channels;
  std::vector<int> root_rot_axes;
  Mat3 C_root = Mat3::Identity();
  Vec3 root_position = Vec3::Zero();
  std::vector<AsfBone> bones;
  std::vector<int> topo;  // bone indices, parents first
  std::unordered_map<std::string, int> index;
};

AsfSkeleton parse_asf(const std::string& path) {
  const std::string buf = text::read_file(path);
  text::LineReader r(buf, path);
  AsfSkeleton s;
  s.file = path;
  std::string section;
  std::string root_axis_order = "XYZ";
  Vec3 root_orientation = Vec3::Zero();
  bool have_root_order = false, have_bonedata = false, have_hierarchy = false, in_bone = false, in_hier = false;
  bool hier_done = false;
  std::vector<std::string_view> tok;
  std::string_view line;
  while (r.next(line)) {
    line = text::trim(line);
    if (line.empty() || line.front() == '#') continue;
    text::split_ws(line, tok);
    if (tok[0].front() == ':') {
      if (in_bone) r.fail("new section " + text::quoted(tok[0]) + " inside a bone's begin/end");
      if (in_hier) r.fail("new section " + text::quoted(tok[0]) + " before :hierarchy's end");
      section = std::string(tok[0]);
      if (section == ":bonedata") have_bonedata = true;
      if (section == ":hierarchy") have_hierarchy = true;
      // ":units" and friends may carry values on the same line in some writers; only the keyword matters here.
      continue;
    }
    const std::string_view key = tok[0];
    if (section == ":units") {
      if (tok.size() < 2) r.fail("unit " + text::quoted(key) + " without a value");
      if (key == "length") {
        s.length_unit = text::need_double(r, tok[1], "units length");
        s.length_line = r.line_no();
        if (!(s.length_unit > 0)) r.fail("units length must be > 0");
      } else if (key == "angle") {
        if (text::iequals(tok[1], "deg") || text::iequals(tok[1], "degree") || text::iequals(tok[1], "degrees")) {
          s.angle_deg = true;
        } else if (text::iequals(tok[1], "rad") || text::iequals(tok[1], "radian") ||
                   text::iequals(tok[1], "radians")) {
          s.angle_deg = false;
        } else {
          r.fail("units angle must be deg or rad, got " + text::quoted(tok[1]));
        }
      }  // mass and anything else: irrelevant to kinematics
    } else if (section == ":root") {
      if (key == "order") {
        s.root_channels.clear();
        s.root_rot_axes.clear();
        int seen_t = 0, seen_r = 0;
        for (size_t i = 1; i < tok.size(); ++i) {
          const std::string_view c = tok[i];
          if (c.size() != 2 || (c[0] != 'T' && c[0] != 't' && c[0] != 'R' && c[0] != 'r') || axis_of(c[1]) < 0) {
            r.fail("root order entry must be TX..RZ, got " + text::quoted(c));
          }
          const bool rot = c[0] == 'R' || c[0] == 'r';
          const int ax = axis_of(c[1]);
          int& seen = rot ? seen_r : seen_t;
          if (seen & (1 << ax)) r.fail("root order repeats " + text::quoted(c));
          seen |= 1 << ax;
          s.root_channels.push_back({rot, ax});
          if (rot) s.root_rot_axes.push_back(ax);
        }
        have_root_order = true;
      } else if (key == "axis") {
        if (tok.size() != 2) r.fail("root axis needs one order string such as XYZ");
        try {
          root_axis_order = core::normalize_euler_order(tok[1]);
        } catch (const std::exception&) {
          r.fail("root axis must be a permutation of XYZ, got " + text::quoted(tok[1]));
        }
      } else if (key == "position" || key == "orientation") {
        if (tok.size() != 4) r.fail("root " + std::string(key) + " needs 3 numbers");
        Vec3 v(text::need_double(r, tok[1], "root " + std::string(key)), text::need_double(r, tok[2], "root"),
               text::need_double(r, tok[3], "root"));
        (key == "position" ? s.root_position : root_orientation) = v;
      } else {
        r.fail("unknown :root entry " + text::quoted(key));
      }
    } else if (section == ":bonedata") {
      if (key == "begin") {
        if (in_bone) r.fail("begin inside a bone");
        in_bone = true;
        s.bones.emplace_back();
        s.bones.back().line = r.line_no();
        check_import_size(path, r.line_no(), 0, static_cast<int>(s.bones.size()) + 1);  // + the root
        continue;
      }
      if (!in_bone) r.fail("bone data " + text::quoted(key) + " outside begin/end");
      AsfBone& b = s.bones.back();
      if (key == "end") {
        if (b.name.empty()) r.fail("bone without a name");
        if (!b.has_dir) r.fail("bone '" + b.name + "' has no direction");
        if (b.length < 0) r.fail("bone '" + b.name + "' has no length");
        if (!b.has_axis) r.fail("bone '" + b.name + "' has no axis");
        if (s.index.count(b.name) || b.name == "root") r.fail("bone name '" + b.name + "' used twice");
        s.index[b.name] = static_cast<int>(s.bones.size()) - 1;
        in_bone = false;
      } else if (key == "id") {
        // ids are informational; names link the hierarchy
      } else if (key == "name") {
        if (tok.size() != 2) r.fail("bone name must be one token");
        b.name = std::string(tok[1]);
      } else if (key == "direction") {
        if (tok.size() != 4) r.fail("direction needs 3 numbers");
        b.dir = Vec3(text::need_double(r, tok[1], "direction"), text::need_double(r, tok[2], "direction"),
                     text::need_double(r, tok[3], "direction"));
        b.has_dir = true;
      } else if (key == "length") {
        if (tok.size() != 2) r.fail("length needs 1 number");
        b.length = text::need_double(r, tok[1], "length");
        if (b.length < 0) r.fail("negative bone length");
      } else if (key == "axis") {
        if (tok.size() != 5) r.fail("axis needs 3 angles and an order such as XYZ");
        b.axis_angles = Vec3(text::need_double(r, tok[1], "axis"), text::need_double(r, tok[2], "axis"),
                             text::need_double(r, tok[3], "axis"));
        try {
          b.axis_order = core::normalize_euler_order(tok[4]);
        } catch (const std::exception&) {
          r.fail("axis order must be a permutation of XYZ, got " + text::quoted(tok[4]));
        }
        b.has_axis = true;
      } else if (key == "dof") {
        if (!b.dof_axes.empty()) r.fail("a second dof line in bone '" + b.name + "'");
        int seen = 0;
        for (size_t i = 1; i < tok.size(); ++i) {
          const std::string_view d = tok[i];
          const int ax = d.size() == 2 && (d[0] == 'r' || d[0] == 'R') ? axis_of(d[1]) : -1;
          if (ax < 0) r.fail("unsupported dof " + text::quoted(d) + " (only rx, ry, rz)");
          if (seen & (1 << ax)) r.fail("dof " + text::quoted(d) + " repeated");
          seen |= 1 << ax;
          b.dof_axes.push_back(ax);
        }
      } else if (key == "limits" || key.front() == '(' || key == "bodymass" || key == "cofmass") {
        // Joint limits (and their continuation lines) and masses do not enter the kinematics.
      } else {
        r.fail("unknown bone entry " + text::quoted(key));
      }
    } else if (section == ":hierarchy") {
      if (key == "begin") {
        in_hier = true;
        continue;
      }
      if (key == "end") {
        in_hier = false;
        hier_done = true;
        continue;
      }
      if (!in_hier) r.fail("hierarchy line outside begin/end");
      int parent = -1;
      if (key != "root") {
        auto it = s.index.find(std::string(key));
        if (it == s.index.end()) r.fail("unknown bone " + text::quoted(key) + " in :hierarchy");
        parent = it->second;
      }
      for (size_t i = 1; i < tok.size(); ++i) {
        auto it = s.index.find(std::string(tok[i]));
        if (it == s.index.end()) r.fail("unknown bone " + text::quoted(tok[i]) + " in :hierarchy");
        AsfBone& c = s.bones[it->second];
        if (c.placed) r.fail("bone '" + c.name + "' given a parent twice");
        if (it->second == parent) r.fail("bone '" + c.name + "' is its own parent");
        c.parent = parent;
        c.placed = true;
      }
    }
    // :version, :name, :documentation and unknown sections carry nothing we need.
  }
  if (in_bone) r.fail("file ends inside a bone's begin/end (truncated?)");
  if (in_hier || (have_hierarchy && !hier_done)) r.fail("file ends inside :hierarchy (truncated?)");
  if (!have_bonedata) r.fail("no :bonedata section");
  if (!have_hierarchy) r.fail("no :hierarchy section");
  if (!have_root_order) r.fail("no root order in :root");
  for (const auto& b : s.bones) {
    if (!b.placed) throw ParseError(path, b.line, "bone '" + b.name + "' does not appear in :hierarchy");
  }
  // Topological order from the root; a bone whose parent chain never reaches the root is a cycle.
  std::vector<std::vector<int>> children(s.bones.size() + 1);
  for (size_t i = 0; i < s.bones.size(); ++i) children[s.bones[i].parent + 1].push_back(static_cast<int>(i));
  std::vector<int> queue = children[0];
  for (size_t q = 0; q < queue.size(); ++q) {
    s.topo.push_back(queue[q]);
    for (int c : children[queue[q] + 1]) queue.push_back(c);
  }
  if (s.topo.size() != s.bones.size()) r.fail("the :hierarchy has a cycle not connected to the root");

  const double to_rad = s.angle_deg ? kDegToRad : 1.0;
  int ax[3];
  double ang[3];
  for (auto& b : s.bones) {
    const double n = b.dir.norm();
    if (n > 1e-12) {
      b.dir /= n;  // ASF directions are unit vectors; some writers round them
    } else if (b.length > 0) {
      throw ParseError(path, b.line, "bone '" + b.name + "' has a zero direction but length > 0");
    }
    for (int i = 0; i < 3; ++i) {
      ax[i] = axis_of(b.axis_order[i]);
      ang[i] = b.axis_angles[ax[i]] * to_rad;  // values are about x, y, z; the order string is application order
    }
    b.C = apply_in_order(ax, ang, 3);
  }
  for (int i = 0; i < 3; ++i) {
    ax[i] = axis_of(root_axis_order[i]);
    ang[i] = root_orientation[ax[i]] * to_rad;
  }
  s.C_root = apply_in_order(ax, ang, 3);
  return s;
}

}  // namespace

SourceMotion load_amc(const std::string& asf_path, const std::string& amc_path, double fps) {
  const AsfSkeleton s = parse_asf(asf_path);
  const std::string buf = text::read_file(amc_path);
  text::LineReader r(buf, amc_path);

  const int nb = static_cast<int>(s.bones.size());
  // Per-frame value block: root channels first, then each bone's dofs.
  std::vector<int> offset(nb + 1, 0);  // offset[0] = root; offset[b + 1] = bone b
  int per_frame = static_cast<int>(s.root_channels.size());
  for (int b = 0; b < nb; ++b) {
    offset[b + 1] = per_frame;
    per_frame += static_cast<int>(s.bones[b].dof_axes.size());
  }
  std::unordered_map<std::string_view, int> lookup;  // name -> slot (0 root, b + 1 bone)
  lookup["root"] = 0;
  for (int b = 0; b < nb; ++b) lookup[s.bones[b].name] = b + 1;
  auto dofs_of = [&](int slot) {
    return slot == 0 ? static_cast<int>(s.root_channels.size()) : static_cast<int>(s.bones[slot - 1].dof_axes.size());
  };

  std::vector<double> values;
  std::vector<int> seen(nb + 1, -1);  // frame index at which each slot was last given
  bool angle_deg = s.angle_deg;
  long frame_number = 0;
  int frames = 0;
  int frame_line = 0;
  auto close_frame = [&]() {
    for (int slot = 0; slot <= nb; ++slot) {
      if (dofs_of(slot) > 0 && seen[slot] != frames - 1) {
        throw ParseError(amc_path, r.line_no(),
                         "frame " + std::to_string(frame_number) + " (line " + std::to_string(frame_line) +
                             ") has no values for '" + (slot == 0 ? std::string("root") : s.bones[slot - 1].name) +
                             "' (truncated or not :FULLY-SPECIFIED?)");
      }
    }
  };
  std::vector<std::string_view> tok;
  std::string_view line;
  int guess = 0;  // bones come in the same order every frame: try the slot after the previous one first
  bool truncated_tail = false;
  while (r.next(line)) {
    line = text::trim(line);
    if (line.empty() || line.front() == '#') continue;
    if (line.front() == ':') {
      if (text::iequals(line, ":DEGREES"))
        angle_deg = true;
      else if (text::iequals(line, ":RADIANS"))
        angle_deg = false;
      continue;  // :FULLY-SPECIFIED and others
    }
    text::split_ws(line, tok);
    long num;
    if (tok.size() == 1 && text::parse_int(tok[0], num)) {
      // Bounded first: "frame_number + 1" below must not overflow.
      if (num < -1'000'000'000 || num > 1'000'000'000) r.fail("frame number " + std::to_string(num) + " out of range");
      if (frames > 0) {
        close_frame();
        if (num != frame_number + 1) {
          r.fail("frame number " + std::to_string(num) + " follows " + std::to_string(frame_number));
        }
      }
      frame_number = num;
      frame_line = r.line_no();
      ++frames;
      values.resize(static_cast<size_t>(frames) * per_frame, 0.0);
      continue;
    }
    if (frames == 0) r.fail("values before the first frame number: " + text::quoted(line));
    int slot = -1;
    if (guess <= nb && tok[0] == (guess == 0 ? std::string_view("root") : std::string_view(s.bones[guess - 1].name))) {
      slot = guess;
    } else {
      auto it = lookup.find(tok[0]);
      if (it == lookup.end()) r.fail("unknown bone " + text::quoted(tok[0]) + " (not in " + asf_path + ")");
      slot = it->second;
    }
    guess = slot + 1;
    const int n = dofs_of(slot);
    if (static_cast<int>(tok.size()) - 1 < n && r.at_end()) {
      truncated_tail = true;  // the file stops inside its last line
      break;
    }
    if (static_cast<int>(tok.size()) - 1 != n) {
      r.fail("bone '" + std::string(tok[0]) + "' needs " + std::to_string(n) + " values, got " +
             std::to_string(tok.size() - 1));
    }
    if (seen[slot] == frames - 1) r.fail("bone '" + std::string(tok[0]) + "' given twice in one frame");
    seen[slot] = frames - 1;
    double* dst = values.data() + static_cast<size_t>(frames - 1) * per_frame + offset[slot];
    for (int i = 0; i < n; ++i) dst[i] = text::need_double(r, tok[i + 1], "bone '" + std::string(tok[0]) + "'");
  }
  if (frames == 0) r.fail("no frames");
  // AMC files state no frame count, so a file that stops inside its last frame (CMU 64_03 as staged) loses
  // only that frame; an incomplete frame followed by another stays an error (close_frame above).
  bool last_complete = !truncated_tail;
  for (int slot = 0; slot <= nb && last_complete; ++slot)
    last_complete = dofs_of(slot) == 0 || seen[slot] == frames - 1;
  if (!last_complete) {
    if (frames == 1) r.fail("the only frame is incomplete (truncated file)");
    spdlog::warn("{}:{}: the file ends inside frame {}; that frame is dropped", amc_path, r.line_no(), frame_number);
    --frames;
    values.resize(static_cast<size_t>(frames) * per_frame);
  }

  SourceMotion m;
  m.file = amc_path;
  m.format = Format::kAsfAmc;
  m.metres_per_unit = 0.0254 / s.length_unit;
  m.unit_rule = "ASF :units length " + std::to_string(s.length_unit) + " (inches * length)";
  {
    // A person's longest chain from the root (pelvis -> fingertip) is about 1.0-1.4 m. A length unit off by
    // 10x or more gives a body that the uniform skeleton hides and IMUs of 1e6 m/s^2 that nothing else would.
    std::vector<double> chain_m(s.bones.size(), 0.0);
    double longest_m = 0.0;
    for (int b : s.topo) {
      const AsfBone& bone = s.bones[b];
      chain_m[b] = (bone.parent < 0 ? 0.0 : chain_m[bone.parent]) + bone.length * m.metres_per_unit;
      longest_m = std::max(longest_m, chain_m[b]);
    }
    if (!(longest_m >= 0.3 && longest_m <= 4.0)) {
      throw ParseError(asf_path, s.length_line,
                       fmt::format(":units length {:g} makes the longest chain from the root {:.3g} m; a person's "
                                   "is about 1.0-1.4 m (0.3-4 m accepted)",
                                   s.length_unit, longest_m));
    }
  }
  if (fps > 0) {
    m.fps = fps;
  } else {
    const auto d = Descriptions::for_file(amc_path);
    if (!d || !(d->fps > 0)) {
      throw std::runtime_error(amc_path +
                               ": AMC files carry no frame rate and no descriptions.tsv entry gives one; "
                               "pass the rate");
    }
    m.fps = d->fps;
  }

  // Joints: root, each bone at its start (its parent's end), then each leaf bone's end.
  std::vector<int> joint_of_bone(nb, -1);
  m.joint_names.push_back("root");
  m.parents.push_back(-1);
  m.rest_offset_m.push_back(s.root_position * m.metres_per_unit);
  std::vector<bool> has_child(nb, false);
  for (int b : s.topo) {
    const AsfBone& bone = s.bones[b];
    joint_of_bone[b] = static_cast<int>(m.joint_names.size());
    m.joint_names.push_back(bone.name);
    if (bone.parent < 0) {
      m.parents.push_back(0);
      m.rest_offset_m.push_back(Vec3::Zero());
    } else {
      const AsfBone& pb = s.bones[bone.parent];
      has_child[bone.parent] = true;
      m.parents.push_back(joint_of_bone[bone.parent]);
      m.rest_offset_m.push_back(pb.dir * pb.length * m.metres_per_unit);
    }
  }
  std::vector<int> end_of_bone(nb, -1);
  for (int b : s.topo) {
    if (has_child[b]) continue;
    end_of_bone[b] = static_cast<int>(m.joint_names.size());
    m.joint_names.push_back(s.bones[b].name + "_end");
    m.parents.push_back(joint_of_bone[b]);
    m.rest_offset_m.push_back(s.bones[b].dir * s.bones[b].length * m.metres_per_unit);
  }
  const int J = static_cast<int>(m.joint_names.size());
  check_import_size(amc_path, frame_line, frames, J);
  m.p_world_m = core::JointSeq(frames, J);
  m.R_world_joint.assign(static_cast<size_t>(frames) * J, Mat3::Identity());

  // Forward kinematics of the Acclaim convention: L = L_parent * C * M * C^-1, end = start + L * dir * length.
  const double to_rad = angle_deg ? kDegToRad : 1.0;
  std::vector<Mat3> L(nb);
  std::vector<Vec3> end(nb);
  std::vector<Mat3> Ct(nb);
  for (int b = 0; b < nb; ++b) Ct[b] = s.bones[b].C.transpose();
  std::vector<Vec3> bone_vec(nb);
  for (int b = 0; b < nb; ++b) bone_vec[b] = s.bones[b].dir * s.bones[b].length * m.metres_per_unit;
  double ang[3];
  for (int t = 0; t < frames; ++t) {
    const double* v = values.data() + static_cast<size_t>(t) * per_frame;
    Vec3 root_t = s.root_position;
    int nr = 0;
    for (size_t c = 0; c < s.root_channels.size(); ++c) {
      if (s.root_channels[c].rotation)
        ang[nr++] = v[c] * to_rad;
      else
        root_t[s.root_channels[c].axis] = s.root_position[s.root_channels[c].axis] + v[c];
    }
    const Mat3 L_root = s.C_root * apply_in_order(s.root_rot_axes.data(), ang, nr) * s.C_root.transpose();
    const Vec3 p_root = root_t * m.metres_per_unit;
    m.p_world_m.at(t, 0) = p_root;
    m.rot(t, 0) = L_root;
    for (int b : s.topo) {
      const AsfBone& bone = s.bones[b];
      const int nd = static_cast<int>(bone.dof_axes.size());
      for (int i = 0; i < nd; ++i) ang[i] = v[offset[b + 1] + i] * to_rad;
      const Mat3& Lp = bone.parent < 0 ? L_root : L[bone.parent];
      const Vec3& start = bone.parent < 0 ? p_root : end[bone.parent];
      L[b] = nd == 0 ? Lp : Mat3(Lp * bone.C * apply_in_order(bone.dof_axes.data(), ang, nd) * Ct[b]);
      end[b] = start + L[b] * bone_vec[b];
      m.p_world_m.at(t, joint_of_bone[b]) = start;
      m.rot(t, joint_of_bone[b]) = L[b];
      if (end_of_bone[b] >= 0) {
        m.p_world_m.at(t, end_of_bone[b]) = end[b];
        m.rot(t, end_of_bone[b]) = L[b];
      }
    }
  }
  return m;
}

std::optional<std::string> find_asf_for(const std::string& amc_path) {
  const fs::path p(amc_path);
  const std::string stem = p.stem().string();
  std::vector<std::string> prefixes;  // longest first
  for (size_t i = stem.size(); i-- > 0;) {
    if (stem[i] == '_') prefixes.push_back(stem.substr(0, i));
  }
  prefixes.push_back(stem);
  std::vector<fs::path> dirs = {p.parent_path(), p.parent_path() / "asf", p.parent_path().parent_path(),
                                p.parent_path().parent_path() / "asf",
                                p.parent_path().parent_path().parent_path() / "asf"};
  std::error_code ec;
  for (const auto& pre : prefixes) {
    for (const auto& d : dirs) {
      const fs::path c = d / (pre + ".asf");
      if (fs::is_regular_file(c, ec)) return c.string();
    }
  }
  std::optional<std::string> only;
  int count = 0;
  for (const auto& e : fs::directory_iterator(p.parent_path().empty() ? fs::path(".") : p.parent_path(), ec)) {
    if (e.path().extension() == ".asf" || e.path().extension() == ".ASF") {
      only = e.path().string();
      ++count;
    }
  }
  if (count == 1) return only;
  return std::nullopt;
}

}  // namespace ego4o::mocap
