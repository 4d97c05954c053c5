// SeqTracker: gaps, reordering that fills a gap, duplicates refused, counter restarts, the window's edge.
#include <catch2/catch.hpp>

#include <vector>

#include "pipeline/stream/seq_tracker.h"

using ego4o::stream::SeqTracker;

namespace {

using Arrival = SeqTracker::Arrival;

// True for each sample passed on (new or a reset), false for each refused.
std::vector<bool> feed(SeqTracker& t, const std::vector<uint64_t>& seqs) {
  std::vector<bool> accepted;
  for (const auto s : seqs) accepted.push_back(t.accept(s) != Arrival::kDuplicate);
  return accepted;
}

}  // namespace

TEST_CASE("a swap is reordering, not loss; a real gap stays counted", "[seq]") {
  SeqTracker t;
  feed(t, {17, 18, 19, 21, 20, 22, 25});
  CHECK(t.counts().gaps == 2);  // 23 and 24
  CHECK(t.counts().reordered == 1);
  CHECK(t.counts().duplicates == 0);
  CHECK(t.newest() == 25);
  // The missing ones arriving late take their gaps back.
  feed(t, {24, 23});
  CHECK(t.counts().gaps == 0);
  CHECK(t.counts().reordered == 3);
}

TEST_CASE("a number seen before is refused, newest or older", "[seq]") {
  SeqTracker t;
  const auto accepted = feed(t, {30, 31, 31, 32, 30, 33});
  CHECK(accepted == std::vector<bool>{true, true, false, true, false, true});
  CHECK(t.counts().duplicates == 2);
  CHECK(t.counts().gaps == 0);
  CHECK(t.counts().reordered == 0);
}

TEST_CASE("numbers before the first one are reordering without a gap to undo", "[seq]") {
  SeqTracker t;
  feed(t, {10, 9, 8, 11});
  CHECK(t.counts().gaps == 0);
  CHECK(t.counts().reordered == 2);
  CHECK(t.accept(9) == Arrival::kDuplicate);
  CHECK(t.counts().duplicates == 1);
}

TEST_CASE("a counter restart is one reset, followed from there", "[seq]") {
  SeqTracker t;
  feed(t, {1'000'000, 1'000'001});
  CHECK(t.accept(5) == Arrival::kReset);
  CHECK(t.counts().resets == 1);
  CHECK(t.counts().gaps == 0);
  CHECK(t.accept(6) == Arrival::kNew);
  CHECK(t.accept(8) == Arrival::kNew);
  CHECK(t.counts().gaps == 1);
  // A jump ahead beyond kResetJump is a reset too, not 65536 lost samples.
  CHECK(t.accept(8 + SeqTracker::kResetJump + 1) == Arrival::kReset);
  CHECK(t.counts().resets == 2);
  CHECK(t.counts().gaps == 1);
}

TEST_CASE("beyond the 64-number window a late sample is accepted and its gap cannot be told", "[seq]") {
  SeqTracker t;
  feed(t, {0, 2});  // 1 is missing
  for (uint64_t s = 3; s < 3 + SeqTracker::kWindow; ++s) t.accept(s);
  CHECK(t.counts().gaps == 1);
  CHECK(t.accept(1) == Arrival::kNew);  // 65 behind the newest
  CHECK(t.counts().reordered == 1);
  CHECK(t.counts().gaps == 1);
  // A jump of more than the window forgets it: every number in between is a gap until it comes.
  t.accept(t.newest() + 100);
  CHECK(t.counts().gaps == 1 + 99);
  CHECK(t.accept(t.newest() - 1) == Arrival::kNew);
  CHECK(t.counts().gaps == 1 + 98);
}
