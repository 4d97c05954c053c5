// Latency percentiles per status period (newest sample -> pose published; model time per token step).
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <vector>

namespace ego4o::runtime {

struct LatencySummary {
  float p50_ms = 0.0f;
  float p90_ms = 0.0f;
  float p99_ms = 0.0f;
  float max_ms = 0.0f;
  uint64_t count = 0;  // values recorded in the period (may exceed the values kept, see LatencyTracker)
};

// Nearest-rank percentiles (the smallest value with at least p % of the values at or below it) of
// `values_ns`; `count` is reported as is. Empty input: all zeros.
LatencySummary summarize_latency(std::vector<int64_t> values_ns, uint64_t count);

// Collects latencies of one status period; roll() closes the period. Thread-safe: the inference
// and publisher threads record, the status builder rolls and reads. Memory is bounded: at most
// `max_values` values are kept per period (the first ones; at 30 poses/s that is minutes), the
// rest are counted only.
class LatencyTracker {
 public:
  explicit LatencyTracker(size_t max_values = 1 << 16);

  void record_ns(int64_t latency_ns);
  LatencySummary current() const;  // the open period
  LatencySummary roll();           // closes the period, returns its summary (kept as last())
  LatencySummary last() const;     // the last closed period; zeros before the first roll()

 private:
  size_t max_values_;
  mutable std::mutex mu_;
  std::vector<int64_t> values_;
  uint64_t count_ = 0;
  LatencySummary last_;
};

}  // namespace ego4o::runtime
