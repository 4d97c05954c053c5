// Importers of outside motion files (Acclaim ASF/AMC, BVH, CMU exp-map CSV) into one skeleton-agnostic form.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/motion.h"
#include "pipeline/core/rotation.h"

namespace ego4o::mocap {

enum class Format { kAsfAmc, kBvh, kExpmapCsv };

// A parsed source skeleton and its motion, in the source's own joints (docs/DATA.md).
// Every format is brought to one convention, that of BVH: joint j sits at p_world_m(t, j) and
//   p(t, j) = p(t, parent) + R_world_joint(t, parent) * local_offset(t, j),
// where local_offset is rest_offset_m[j] unless the joint has position channels; at the rest pose (all motion
// values zero) every R_world_joint is identity. Acclaim bones become joints at the bone's start (the parent
// bone's end), named after the bone, plus "<bone>_end" for leaf bones. Lengths are converted to metres; the
// axes are the source's (Y up for every format here; retarget() turns them into ours).
struct SourceMotion {
  std::string file;
  Format format = Format::kBvh;
  double fps = 0.0;
  double metres_per_unit = 1.0;  // the length unit found (or stated) for the file
  std::string unit_rule;         // how it was found, for logs and the manifest
  std::vector<std::string> joint_names;
  std::vector<int> parents;               // parents[j] < j; -1 for the root
  std::vector<core::Vec3> rest_offset_m;  // offset from the parent at rest, in the parent's frame
  core::JointSeq p_world_m;               // frames x joints
  std::vector<core::Mat3> R_world_joint;  // frames * joints, row-major like p_world_m

  int frames() const { return p_world_m.frames; }
  int joints() const { return p_world_m.joints; }
  const core::Mat3& rot(int t, int j) const { return R_world_joint[static_cast<size_t>(t) * joints() + j]; }
  core::Mat3& rot(int t, int j) { return R_world_joint[static_cast<size_t>(t) * joints() + j]; }
  int find_joint(std::string_view name) const;  // -1 if absent (exact, case-sensitive)
};

// A malformed input: what() reads "file:line: message" (line 0 when no line applies).
class ParseError : public std::runtime_error {
 public:
  ParseError(std::string file, int line, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

// The frame rates a file may state (BVH Frame Time, descriptions.tsv): capture runs at 30-480 Hz. Outside, it
// is a unit slip (a Frame Time in ms) or damage, and resampling it would allocate hours of frames.
constexpr double kMinFileFps = 1.0;
constexpr double kMaxFileFps = 1000.0;

// What one file may hold (docs/DATA.md "Limits"). Joints without channels or dofs cost a file no bytes per
// frame, and each joint-frame costs 96 B of positions and rotations, so a 100 kB file could ask for gigabytes.
// The largest skeleton in ../shared/data has 57 joints and the largest file 208,080 joint-frames (CMU 135_02);
// the frame cap (about 1.9 GB) is 96x that, 46 min of a 60-joint skeleton at 120 Hz.
constexpr int kMaxJoints = 1000;
constexpr long kMaxJointFrames = 20'000'000;
// Throws ParseError(file, line) when joints or frames x joints exceed the caps above.
void check_import_size(const std::string& file, int line, long frames, int joints);

// Loads any supported motion file, choosing the parser by extension and content: .amc (its .asf found
// beside it or in an asf/ folder above), .bvh, and .txt/.csv rows of 3 + 3*38 comma-separated numbers.
// Frame rate: BVH from Frame Time, AMC from descriptions.tsv, exp-map 120 Hz; a descriptions.tsv entry wins
// over Frame Time when they disagree (CMU 16_01/16_02 carry 30 Hz but are 120 Hz), and fps_hint > 0
// overrides everything. Throws ParseError on malformed input, std::runtime_error on missing files.
SourceMotion load_motion(const std::string& path, double fps_hint = 0.0);

// The explicit parsers. fps <= 0 means: look it up as load_motion does.
SourceMotion load_amc(const std::string& asf_path, const std::string& amc_path, double fps = 0.0);
// BVH length unit: metres_per_unit > 0 forces it; otherwise detect_bvh_unit() decides.
SourceMotion load_bvh(const std::string& path, double fps = 0.0, double metres_per_unit = 0.0);
// skeleton_json empty: the nearest cmu-expmap/skeleton.json above the file (or in the shared data).
SourceMotion load_expmap_csv(const std::string& path, const std::string& skeleton_json = "", double fps = 0.0);

// The .asf that goes with an .amc: <prefix>.asf for the longest '_'-prefix of the stem (07_03 -> 07.asf,
// HDM_bd_x_001_120 -> HDM_bd.asf) in the AMC's folder, an asf/ folder beside it or one or two levels up;
// else the only .asf in the AMC's folder. nullopt if none.
std::optional<std::string> find_asf_for(const std::string& amc_path);

// BVH unit rule (docs/DATA.md): the longest root-to-leaf chain of rest offsets, in file units, is
// compared with a human's (about 1.2 m: pelvis to fingertip, or floor root to head); the candidate unit
// (m, cm, mm, inch, Acclaim unit 0.0254/0.45 m) that makes it closest in log scale wins.
struct UnitGuess {
  double metres_per_unit = 1.0;
  std::string name;
  double chain_length_units = 0.0;
};
UnitGuess detect_bvh_unit(const std::vector<int>& parents, const std::vector<core::Vec3>& rest_offsets_units);

// descriptions.tsv: "stem<TAB>fps<TAB>description<TAB>text", '#' comments (data README "Descriptions").
struct Description {
  std::string stem;
  double fps = 0.0;  // 0 when the column is empty
  std::string description;
  std::string text;
};

class Descriptions {
 public:
  static Descriptions load(const std::string& tsv_path);  // throws ParseError
  // The descriptions.tsv in the folder of `motion_path` or the nearest ancestor (none: empty table).
  static Descriptions find_near(const std::string& motion_path);
  // The entry for a motion file (its stem) from find_near(); nullopt when there is none.
  static std::optional<Description> for_file(const std::string& motion_path);

  const Description* lookup(const std::string& stem) const;
  size_t size() const { return rows_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<Description> rows_;
};

}  // namespace ego4o::mocap
