// Tokenizer: masking, the 36-float slot layout, and the alignment rotation.
#include "pipeline/stream/tokenizer.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace ego4o::stream {

namespace {

int64_t floor_mod(int64_t a, int64_t b) {
  const int64_t m = a % b;
  return m < 0 ? m + b : m;
}

}  // namespace

void TokenizerConfig::validate() const {
  if (!(acc_scale > 0.0)) throw std::invalid_argument("TokenizerConfig.acc_scale: must be > 0");
}

void rotate_step(std::span<float, kStepValues> values, const core::Mat3& R) {
  for (int s = 1; s < core::kNumSlots; ++s) {  // slot 0 (root) is always zeros
    for (int f = 0; f < kFramesPerToken; ++f) {
      float* v = values.data() + s * kTokenValues + f * kValuesPerFrame;
      const core::Vec3 acc(v[0], v[1], v[2]);
      core::Mat3 M;
      M.row(0) = Eigen::RowVector3d(v[3], v[4], v[5]);
      M.row(1) = Eigen::RowVector3d(v[6], v[7], v[8]);
      M.row(2) = M.row(0).cross(M.row(1));  // rows of a rotation: r2 = r0 x r1 (zero stays zero)
      const core::Vec3 acc2 = R * acc;
      const core::Mat3 M2 = R * M;
      for (int i = 0; i < 3; ++i) v[i] = static_cast<float>(acc2(i));
      for (int i = 0; i < 3; ++i) {
        v[3 + i] = static_cast<float>(M2(0, i));
        v[6 + i] = static_cast<float>(M2(1, i));
      }
    }
  }
}

Tokenizer::Tokenizer(TokenizerConfig cfg) : cfg_(cfg) { cfg_.validate(); }

void Tokenizer::reset() { pending_count_ = 0; }

std::optional<TokenStep> Tokenizer::push(const CalibratedFrame& f) {
  ++stats_.frames;
  const int64_t pos = floor_mod(f.index, kFramesPerToken);
  const int64_t step = (f.index - pos) / kFramesPerToken;
  // A frame that does not continue the partial step (frames skipped upstream) drops it.
  if (pending_count_ > 0 && (step != pending_step_ || pos != pending_count_)) {
    stats_.frames_discarded += pending_count_;
    pending_count_ = 0;
  }
  if (pending_count_ == 0 && pos != 0) {  // joined mid-step: wait for the next step's first frame
    ++stats_.frames_discarded;
    return std::nullopt;
  }
  pending_step_ = step;
  pending_[pending_count_++] = f;
  if (pending_count_ < kFramesPerToken) return std::nullopt;
  pending_count_ = 0;

  TokenStep out;
  out.step = step;
  out.t_ns = pending_.back().t_ns;
  for (const auto& fr : pending_) out.newest_sample_t_ns = std::max(out.newest_sample_t_ns, fr.newest_sample_t_ns);
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    bool present = true;
    for (const auto& fr : pending_) present = present && fr.imus[loc].present;
    if (!present) continue;  // the whole slot stays zeros
    out.present |= 1u << loc;
    float* slot = out.values.data() + core::slot_of(static_cast<core::ImuLocation>(loc)) * kTokenValues;
    for (int k = 0; k < kFramesPerToken; ++k) {
      const CalibratedImu& imu = pending_[k].imus[loc];
      float* v = slot + k * kValuesPerFrame;
      const core::Vec3 a = imu.acc_world_mps2 * cfg_.acc_scale;
      const core::Sixd r = core::to_6d_rows(imu.R_world_bone);
      for (int i = 0; i < 3; ++i) v[i] = static_cast<float>(a(i));
      for (int i = 0; i < 6; ++i) v[3 + i] = static_cast<float>(r[i]);
    }
  }
  ++stats_.steps;
  return out;
}

}  // namespace ego4o::stream
