// SeqTracker: a 64-number window of arrivals below the newest sequence number.
#include "pipeline/stream/seq_tracker.h"

namespace ego4o::stream {

SeqTracker::Arrival SeqTracker::accept(uint64_t seq) {
  const bool restart = started_ && (seq > newest_ + kResetJump || seq + kResetJump < newest_);
  if (!started_ || restart) {
    if (restart) ++counts_.resets;
    started_ = true;
    newest_ = oldest_ = seq;
    seen_ = 1;
    return restart ? Arrival::kReset : Arrival::kNew;
  }
  if (seq > newest_) {
    const uint64_t d = seq - newest_;
    counts_.gaps += d - 1;
    seen_ = d >= kWindow ? 1 : (seen_ << d) | 1;
    newest_ = seq;
    return Arrival::kNew;
  }
  const uint64_t d = newest_ - seq;
  if (d >= kWindow) {
    ++counts_.reordered;
    return Arrival::kNew;
  }
  const uint64_t bit = uint64_t{1} << d;
  if (seen_ & bit) {
    ++counts_.duplicates;
    return Arrival::kDuplicate;
  }
  seen_ |= bit;
  ++counts_.reordered;
  if (seq > oldest_ && counts_.gaps > 0)
    --counts_.gaps;  // it was counted missing when a later one came
  else if (seq < oldest_)
    oldest_ = seq;
  return Arrival::kNew;
}

}  // namespace ego4o::stream
