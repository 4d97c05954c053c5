// Per-sensor sequence numbers: losses, reordering, duplicates and counter restarts, told apart.
#pragma once

#include <cstdint>

namespace ego4o::stream {

struct SeqCounts {
  uint64_t gaps = 0;        // numbers skipped and not (yet) seen: samples lost before the sink
  uint64_t reordered = 0;   // arrived after a higher number (accepted; fills a gap counted earlier)
  uint64_t duplicates = 0;  // a number already seen (a retransmission): refused
  uint64_t resets = 0;      // jumps of more than kResetJump either way: a restarted counter, followed from there
};

// Remembers which of the last kWindow numbers below the newest one have arrived, so a late sample
// (19, 21, 20) undoes the gap it was counted in and a second copy of one is refused, while a
// counter that restarts (a device reset, a second driver instance) is neither a loss nor a flood of
// duplicates. Numbers older than the window are accepted as reordered; whether they fill a gap can
// no longer be told, so the gap stays counted.
class SeqTracker {
 public:
  // 65536 samples is 11 minutes at 100 Hz, beyond any gap a ring could produce.
  static constexpr uint64_t kResetJump = uint64_t{1} << 16;
  static constexpr uint64_t kWindow = 64;

  enum class Arrival {
    kNew,        // pass it on (in order, after a gap, or reordered)
    kReset,      // pass it on: the counter restarted here (counts().resets)
    kDuplicate,  // drop it: this number has arrived before
  };
  Arrival accept(uint64_t seq);

  const SeqCounts& counts() const { return counts_; }
  uint64_t newest() const { return newest_; }

 private:
  bool started_ = false;
  uint64_t newest_ = 0;
  uint64_t oldest_ = 0;  // the first number since the start or the last reset: nothing before it was missed
  uint64_t seen_ = 0;    // bit d: newest_ - d has arrived (bit 0 is newest_ itself)
  SeqCounts counts_;
};

}  // namespace ego4o::stream
