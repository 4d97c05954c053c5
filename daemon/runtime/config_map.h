// The daemon config's stream/model sections mapped onto the streaming stages' own config structs.
#pragma once

#include "daemon/daemon_config.h"
#include "pipeline/stream/calibration.h"
#include "pipeline/stream/estimator.h"
#include "pipeline/stream/resampler.h"
#include "pipeline/stream/tokenizer.h"

namespace ego4o::runtime {

// Values were range-checked by load_daemon_config (errors there name file:line:key); these also
// call the stage's validate(), so a struct built in code is checked the same way.
stream::ResamplerConfig resampler_config(const daemon::DaemonConfig& c);
stream::CalibrationConfig calibration_config(const daemon::DaemonConfig& c);
stream::TokenizerConfig tokenizer_config(const daemon::DaemonConfig& c);
stream::EstimatorSpec estimator_spec(const daemon::DaemonConfig& c);

// Location bit mask of a list of codes (H, LW, RW, LP, RP); throws std::invalid_argument on others.
core::ImuMask mask_of_codes(const std::vector<std::string>& codes);
// "H,LW,RW" (empty string for 0).
std::string codes_of_mask(core::ImuMask m);

}  // namespace ego4o::runtime
