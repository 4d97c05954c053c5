// Nearest-rank latency percentiles and the per-period tracker.
#include "daemon/runtime/latency.h"

#include <algorithm>
#include <cmath>

namespace ego4o::runtime {

namespace {

float to_ms(int64_t ns) { return static_cast<float>(static_cast<double>(ns) * 1e-6); }

// Nearest rank: index ceil(p * n) - 1 of the sorted values.
int64_t rank(const std::vector<int64_t>& sorted, double p) {
  const auto n = static_cast<double>(sorted.size());
  auto i = static_cast<size_t>(std::ceil(p * n));
  i = std::clamp<size_t>(i, 1, sorted.size());
  return sorted[i - 1];
}

}  // namespace

LatencySummary summarize_latency(std::vector<int64_t> values_ns, uint64_t count) {
  LatencySummary s;
  s.count = count;
  if (values_ns.empty()) return s;
  std::sort(values_ns.begin(), values_ns.end());
  s.p50_ms = to_ms(rank(values_ns, 0.50));
  s.p90_ms = to_ms(rank(values_ns, 0.90));
  s.p99_ms = to_ms(rank(values_ns, 0.99));
  s.max_ms = to_ms(values_ns.back());
  return s;
}

LatencyTracker::LatencyTracker(size_t max_values) : max_values_(max_values) {
  values_.reserve(std::min<size_t>(max_values, 1024));
}

void LatencyTracker::record_ns(int64_t latency_ns) {
  std::lock_guard lock(mu_);
  ++count_;
  if (values_.size() < max_values_) values_.push_back(latency_ns);
}

LatencySummary LatencyTracker::current() const {
  std::vector<int64_t> copy;
  uint64_t count = 0;
  {
    std::lock_guard lock(mu_);
    copy = values_;
    count = count_;
  }
  return summarize_latency(std::move(copy), count);
}

LatencySummary LatencyTracker::roll() {
  std::vector<int64_t> taken;
  uint64_t count = 0;
  {
    std::lock_guard lock(mu_);
    taken.swap(values_);
    count = count_;
    count_ = 0;
    values_.reserve(std::min<size_t>(max_values_, std::max<size_t>(taken.size(), 16)));
  }
  const LatencySummary s = summarize_latency(std::move(taken), count);
  std::lock_guard lock(mu_);
  last_ = s;
  return s;
}

LatencySummary LatencyTracker::last() const {
  std::lock_guard lock(mu_);
  return last_;
}

}  // namespace ego4o::runtime
