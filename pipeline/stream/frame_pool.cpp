// BufferPool: buffers handed out as shared_ptrs whose deleter gives them back to the pool.
#include "pipeline/stream/frame_pool.h"

#include <mutex>
#include <stdexcept>

namespace ego4o::stream {

using Buffer = std::vector<uint8_t>;

struct BufferPool::State {
  std::mutex mu;
  std::vector<std::unique_ptr<Buffer>> free;
  size_t buffer_bytes = 0;
  size_t capacity = 0;
  uint64_t exhausted = 0;
};

// Returns a buffer to its pool if the pool still exists, else frees it: a handle may outlive the
// pool (a frame still queued at shutdown), so the deleter holds the pool only weakly.
struct BufferPool::ReturnToPool {
  std::weak_ptr<State> pool;
  void operator()(Buffer* raw) const;
};

BufferPool::BufferPool(size_t buffer_bytes, size_t count) : state_(std::make_shared<State>()) {
  if (buffer_bytes == 0 || count == 0) throw std::invalid_argument("BufferPool: buffer_bytes and count must be > 0");
  state_->buffer_bytes = buffer_bytes;
  state_->capacity = count;
  state_->free.reserve(count);
  for (size_t i = 0; i < count; ++i) state_->free.push_back(std::make_unique<Buffer>(buffer_bytes));
}

BufferPool::~BufferPool() = default;

void BufferPool::ReturnToPool::operator()(Buffer* raw) const {
  std::unique_ptr<Buffer> owned(raw);
  if (auto s = pool.lock()) {
    std::lock_guard lock(s->mu);
    s->free.push_back(std::move(owned));
  }
}

PooledBuffer BufferPool::acquire() {
  std::unique_ptr<Buffer> b;
  {
    std::lock_guard lock(state_->mu);
    if (state_->free.empty()) {
      ++state_->exhausted;
      return {};
    }
    b = std::move(state_->free.back());
    state_->free.pop_back();
  }
  return PooledBuffer(std::shared_ptr<Buffer>(b.release(), ReturnToPool{state_}));
}

size_t BufferPool::buffer_bytes() const { return state_->buffer_bytes; }
size_t BufferPool::capacity() const { return state_->capacity; }
size_t BufferPool::available() const {
  std::lock_guard lock(state_->mu);
  return state_->free.size();
}
uint64_t BufferPool::exhausted() const {
  std::lock_guard lock(state_->mu);
  return state_->exhausted;
}

}  // namespace ego4o::stream
