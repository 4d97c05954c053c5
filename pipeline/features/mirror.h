// Left/right mirroring of joint positions for augmentation (conventions.md "Training data and augmentation").
#pragma once

#include "pipeline/core/motion.h"

namespace ego4o::features {

// HumanML3D's mirror (humanml3d.md §1 "Mirroring"): negate x, then swap each left joint with its right
// partner (core::kSmplMirror). Works on any JointSeq of up to 24 SMPL joints whose partners are all present
// (22 or 24); throws std::invalid_argument otherwise. Applying it twice gives the input back exactly.
core::JointSeq mirror_joints(const core::JointSeq& joints);

}  // namespace ego4o::features
