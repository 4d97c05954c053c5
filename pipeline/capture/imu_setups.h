// The IMU setups of the evaluation (the seed's Table 5: IMUPoser's 24) and "all five", as named masks (no libtorch).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "pipeline/core/imu_location.h"

namespace ego4o::capture {

// A set of worn sensors. mask bit i = core::ImuLocation i (H 0, LW 1, RW 2, LP 3, RP 4), the order of the
// dataset's imu tensors; slot = location + 1 (conventions.md "Body parts = IMU slots").
struct ImuSetup {
  std::string name;  // canonical: locations in the order LW, RW, LP, RP, H joined by '+', e.g. "LW+RW+H"; "all"
  core::ImuMask mask = 0;
};

// The 24 setups of Table 5 in its row order: 5 singles, 10 pairs and the 9 triples of IMUPoser's
// combos (LP+RP+H is absent; imu-synthesis.md §4, ego4o-code.md §5).
const std::vector<ImuSetup>& paper_setups();
// All five sensors ("all", IMUPoser's and the code's 'global').
ImuSetup all_five_setup();
// What training draws from uniformly: the 24 plus all five (ego4o-code.md §2, conventions.md).
const std::vector<ImuSetup>& training_setups();

// Canonical name of a mask ("all" for all five; "none" for 0).
std::string setup_name(core::ImuMask mask);
// One setup: "LW+RW", "rw+h" (any order, case-insensitive), "all"/"global"/"all5". Throws
// std::invalid_argument naming the text for unknown codes, duplicates or an empty set.
ImuSetup parse_setup(std::string_view text);
// A comma-separated list; the words "paper" (or "24") and "train" (or "25") expand to the lists above.
// Duplicates are dropped, the first occurrence keeps its place.
std::vector<ImuSetup> parse_setups(std::string_view text);

// Is it one of the 24?
bool is_paper_setup(core::ImuMask mask);
int sensor_count(core::ImuMask mask);

}  // namespace ego4o::capture
