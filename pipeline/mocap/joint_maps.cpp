// The source-skeleton -> SMPL-22 joint maps (docs/DATA.md "Joint maps" explains each choice).
#include "pipeline/mocap/joint_maps.h"

namespace ego4o::mocap::maps {

namespace {

// Rest distance between two joints of the source, metres (-1 if either is absent).
double rest_distance(const SourceMotion& s, std::string_view a, std::string_view b) {
  const int ia = s.find_joint(a), ib = s.find_joint(b);
  if (ia < 0 || ib < 0) return -1.0;
  std::vector<core::Vec3> rest(s.joints());
  for (int j = 0; j < s.joints(); ++j)
    rest[j] = (s.parents[j] < 0 ? core::Vec3::Zero() : rest[s.parents[j]]) + s.rest_offset_m[j];
  return (rest[ib] - rest[ia]).norm();
}

// CMU/HDM05 ASF skeletons have a thorax bone (about 0.12 m); the cgspeed BVH conversions of subject 16 keep the
// Acclaim names but give the thorax zero length (neck and clavicles start where the thorax starts).
bool acclaim_full(const SourceMotion& s) { return rest_distance(s, "thorax", "lowerneck") > 0.01; }
bool acclaim_collapsed(const SourceMotion& s) {
  const double d = rest_distance(s, "thorax", "lowerneck");
  return d >= 0 && d <= 0.01;
}

// SMPL spine2 sits 70 % of the way from spine1 to spine3 (smpl-skeleton.md §2: 0.135 m then 0.059 m); skeletons
// with only one segment there place it at that fraction.
constexpr double kSpine2 = 0.7;
// SMPL's collar joint is lateral of the spine; Acclaim clavicles start at the spine: take the clavicle's midpoint.
constexpr double kCollar = 0.5;

constexpr JointMap kMaps[] = {
    {"cmu-asf",
     "CMU and HDM05 ASF/AMC (Acclaim bone names, bones as joints at their start)",
     {{{"#root"},
       {"lfemur"},
       {"rfemur"},
       {"upperback"},
       {"ltibia"},
       {"rtibia"},
       {"thorax"},
       {"lfoot"},
       {"rfoot"},
       {"lowerneck", {}, 0, "thorax"},
       {"ltoes"},
       {"rtoes"},
       {"upperneck"},
       {"lclavicle", "lhumerus", kCollar},
       {"rclavicle", "rhumerus", kCollar},
       {"head"},
       {"lhumerus"},
       {"rhumerus"},
       {"lradius", {}, 0, {}, "lwrist"},
       {"rradius", {}, 0, {}, "rwrist"},
       {"lhand"},
       {"rhand"}}},
     Reference::kRest,
     0,
     {1, 0, 0, 0, 1, 0, 0, 0, 1},
     acclaim_full},
    {"cmu-bvh-acclaim",
     "CMU BVH with Acclaim names and a zero-length thorax (cmu-bvh-daz/16/16_0x.bvh)",
     {{{"#root"},
       {"lfemur"},
       {"rfemur"},
       {"upperback"},
       {"ltibia"},
       {"rtibia"},
       {"upperback", "thorax", kSpine2},
       {"lfoot"},
       {"rfoot"},
       {"thorax"},
       {"ltoes"},
       {"rtoes"},
       {"upperneck"},
       {"lclavicle", "lhumerus", kCollar},
       {"rclavicle", "rhumerus", kCollar},
       {"head"},
       {"lhumerus"},
       {"rhumerus"},
       {"lradius", {}, 0, {}, "lwrist"},
       {"rradius", {}, 0, {}, "rwrist"},
       {"lhand"},
       {"rhand"}}},
     Reference::kRest,
     0,
     {1, 0, 0, 0, 1, 0, 0, 0, 1},
     acclaim_collapsed},
    {"cmu-bvh-max",
     "CMU BVH, cgspeed 3ds Max flavour (Hips, LHipJoint, LeftHip, ...; thorax folded into Chest2)",
     {{{"Hips"},
       {"LeftHip"},
       {"RightHip"},
       {"Chest"},
       {"LeftKnee"},
       {"RightKnee"},
       {"Chest", "Chest2", kSpine2},
       {"LeftAnkle"},
       {"RightAnkle"},
       {"Chest2"},
       {"LeftToe"},
       {"RightToe"},
       {"Neck"},
       {"LeftCollar", "LeftShoulder", kCollar},
       {"RightCollar", "RightShoulder", kCollar},
       {"Head"},
       {"LeftShoulder"},
       {"RightShoulder"},
       {"LeftElbow"},
       {"RightElbow"},
       {"LeftWrist"},
       {"RightWrist"}}},
     Reference::kRest},
    {"cmu-bvh-daz",
     "CMU BVH, cgspeed Daz flavour (hip, abdomen, chest, lThigh, lShin, ...; one generic skeleton; frame 0 a T-pose)",
     // The root `hip` sits 2.6 cm below the thigh joints; SMPL's pelvis is 9 cm above them: 55 % up to abdomen.
     // spine3: 40 % from chest to neck puts it at SMPL's height between spine2 and neck.
     {{{"hip", "abdomen", 0.55},
       {"lThigh"},
       {"rThigh"},
       {"abdomen"},
       {"lShin"},
       {"rShin"},
       {"chest"},
       {"lFoot"},
       {"rFoot"},
       {"chest", "neck", 0.4},
       {"lFoot_end"},
       {"rFoot_end"},
       {"neck"},
       {"lCollar"},
       {"rCollar"},
       {"head"},
       {"lShldr"},
       {"rShldr"},
       {"lForeArm", {}, 0, {}, "lHand"},
       {"rForeArm", {}, 0, {}, "rHand"},
       {"lHand"},
       {"rHand"}}},
     // Frame 0 is the T-pose the converter adds and frames 1-3 blend out of it (measured against the AMC
     // originals 07_03, 07_05, 09_06: limb directions 35, 25, 17 degrees off, then a steady 14). The blend
     // overshoots and settles over frames 4-8: the largest channel step is 5-9 degrees from frame 4 to 5 and
     // 2-3 up to frame 8, against a steady 1-1.5 after it (02_01 ... 03_02), which the 120 Hz acceleration
     // stencil turned into 700-850 m/s^2 at the clips' first kept frame. Frames 0-8 are dropped.
     Reference::kRest,
     9},
    {"smpl-bvh",
     "SMPL-22 BVH (the HumanML3D/MoMask template: Hips, LeftUpLeg, Spine, Spine1, Spine2, ...)",
     {{{"Hips"},        {"LeftUpLeg"},    {"RightUpLeg"},    {"Spine"},    {"LeftLeg"}, {"RightLeg"},
       {"Spine1"},      {"LeftFoot"},     {"RightFoot"},     {"Spine2"},   {"LeftToe"}, {"RightToe"},
       {"Neck"},        {"LeftShoulder"}, {"RightShoulder"}, {"Head"},     {"LeftArm"}, {"RightArm"},
       {"LeftForeArm"}, {"RightForeArm"}, {"LeftHand"},      {"RightHand"}}},
     Reference::kRest},
    {"bandai-bvh",
     "Bandai Namco Research Motiondataset (joint_Root, Hips, Spine, Chest, UpperLeg_L, ...; 6 channels a joint)",
     // Every joint's local X runs along its bone; knees and elbows hinge about the local Y they share with the
     // thigh or upper arm; the head's local Y and the hips' local Z point forward (read off a standing frame,
     // e.g. bow 137).
     {{{"Hips", {}, 0, {}, {}, 'z'},
       {"UpperLeg_L", {}, 0, {}, {}, 'y'},
       {"UpperLeg_R", {}, 0, {}, {}, 'y'},
       {"Spine"},
       {"LowerLeg_L", {}, 0, {}, {}, 'y'},
       {"LowerLeg_R", {}, 0, {}, {}, 'y'},
       {"Spine", "Chest", kSpine2},
       {"Foot_L"},
       {"Foot_R"},
       {"Chest"},
       {"Toes_L"},
       {"Toes_R"},
       {"Neck"},
       {"Shoulder_L"},
       {"Shoulder_R"},
       {"Head", {}, 0, {}, {}, 'y'},
       {"UpperArm_L", {}, 0, {}, {}, 'y'},
       {"UpperArm_R", {}, 0, {}, {}, 'y'},
       {"LowerArm_L", {}, 0, {}, {}, 'y'},
       {"LowerArm_R", {}, 0, {}, {}, 'y'},
       {"Hand_L"},
       {"Hand_R"}}},
     Reference::kNeutralFrame},
    {"cmu-expmap",
     "CMU exp-map CSV (skeleton.json joint names, derived from anatomy; thorax folded into chest)",
     {{{"pelvis"},
       {"L_hip"},
       {"R_hip"},
       {"mid_spine"},
       {"L_knee"},
       {"R_knee"},
       {"mid_spine", "chest", kSpine2},
       {"L_ankle"},
       {"R_ankle"},
       {"chest"},
       {"L_toe_base"},
       {"R_toe_base"},
       {"neck"},
       {"chest(zero offset, L clavicle rotation)", "L_shoulder", kCollar},
       {"chest(zero offset, R clavicle rotation)", "R_shoulder", kCollar},
       {"head_base"},
       {"L_shoulder"},
       {"R_shoulder"},
       {"L_elbow", {}, 0, {}, "L_wrist"},
       {"R_elbow", {}, 0, {}, "R_wrist"},
       {"L_wrist(zero offset)"},
       {"R_wrist(zero offset)"}}},
     // Row 0 of every file is the same template pose (all 38 files hold identical row-0 maps), 1.0-1.5 rad
     // from row 1 while later rows move about 0.04 rad a row: not motion, and 8000 m/s^2 of synthetic
     // acceleration at frame 0. It is dropped.
     Reference::kRest,
     1},
};

}  // namespace

std::span<const JointMap> all() { return kMaps; }

}  // namespace ego4o::mocap::maps
