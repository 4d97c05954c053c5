// A fixed pool of pixel buffers for camera frames: bounded memory, no allocation per frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace ego4o::stream {

// A shared handle to one pooled buffer. Copies share the buffer; when the last copy goes, the
// buffer returns to its pool (or is freed if the pool is already gone).
class PooledBuffer {
 public:
  PooledBuffer() = default;
  explicit operator bool() const { return static_cast<bool>(buf_); }
  std::span<uint8_t> bytes() { return buf_ ? std::span<uint8_t>(*buf_) : std::span<uint8_t>(); }
  std::span<const uint8_t> bytes() const { return buf_ ? std::span<const uint8_t>(*buf_) : std::span<const uint8_t>(); }
  size_t size() const { return buf_ ? buf_->size() : 0; }
  long use_count() const { return buf_.use_count(); }

 private:
  friend class BufferPool;
  explicit PooledBuffer(std::shared_ptr<std::vector<uint8_t>> b) : buf_(std::move(b)) {}
  std::shared_ptr<std::vector<uint8_t>> buf_;
};

// `count` buffers of `buffer_bytes` each, allocated once. Thread-safe: a camera driver thread
// acquires, any thread may drop the last handle.
class BufferPool {
 public:
  BufferPool(size_t buffer_bytes, size_t count);
  ~BufferPool();
  BufferPool(const BufferPool&) = delete;
  BufferPool& operator=(const BufferPool&) = delete;

  // An empty handle when every buffer is in use: the caller drops the frame (counted here as
  // exhausted()), rather than growing memory without bound.
  PooledBuffer acquire();

  size_t buffer_bytes() const;
  size_t capacity() const;
  size_t available() const;
  uint64_t exhausted() const;

 private:
  struct State;
  struct ReturnToPool;  // the buffers' deleter
  std::shared_ptr<State> state_;
};

}  // namespace ego4o::stream
