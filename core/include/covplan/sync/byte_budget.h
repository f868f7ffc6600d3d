// A budget of bytes that buffers take from while they fill and give back when they are done,
// shared by every request body and upload part a server holds at once: a reservation past what
// is left is refused (the request is answered busy) instead of the process growing with each
// concurrent upload. Lock-free; a reservation is RAII (ByteReservation).
//
//   ByteBudget budget(256 << 20);
//   ByteReservation held(&budget);
//   if (!held.Grow(part.size())) return absl::ResourceExhaustedError("...");
#ifndef COVPLAN_SYNC_BYTE_BUDGET_H_
#define COVPLAN_SYNC_BYTE_BUDGET_H_

#include <atomic>
#include <cstddef>

namespace covplan {

class ByteBudget {
 public:
  explicit ByteBudget(size_t limit) : limit_(limit) {}
  ByteBudget(const ByteBudget&) = delete;
  ByteBudget& operator=(const ByteBudget&) = delete;

  // Takes `n` bytes if that many are left.
  bool TryReserve(size_t n) {
    size_t used = used_.load(std::memory_order_relaxed);
    do {
      if (n > limit_ || used > limit_ - n) return false;
    } while (!used_.compare_exchange_weak(used, used + n, std::memory_order_relaxed));
    return true;
  }
  void Release(size_t n) { used_.fetch_sub(n, std::memory_order_relaxed); }
  size_t used() const { return used_.load(std::memory_order_relaxed); }
  size_t limit() const { return limit_; }

 private:
  const size_t limit_;
  std::atomic<size_t> used_{0};
};

// Bytes held from a budget (none from a null one, which refuses nothing), given back when it goes.
class ByteReservation {
 public:
  explicit ByteReservation(ByteBudget* budget = nullptr) : budget_(budget) {}
  ~ByteReservation() { Reset(); }
  ByteReservation(const ByteReservation&) = delete;
  ByteReservation& operator=(const ByteReservation&) = delete;

  // Holds `n` more bytes; false (holding what it held) when the budget has not that many left.
  bool Grow(size_t n) {
    if (budget_ == nullptr) return true;
    if (!budget_->TryReserve(n)) return false;
    held_ += n;
    return true;
  }
  void Reset() {
    if (budget_ != nullptr && held_ > 0) budget_->Release(held_);
    held_ = 0;
  }
  size_t held() const { return held_; }

 private:
  ByteBudget* budget_;
  size_t held_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_SYNC_BYTE_BUDGET_H_
