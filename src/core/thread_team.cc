#include "core/thread_team.h"

#include <algorithm>

namespace triax {
namespace {

constexpr int kSpins = 2000;  // ~ a few microseconds before sleeping

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

}  // namespace

ThreadTeam::ThreadTeam(int size) : size_(std::max(1, size)) {
  for (int m = 1; m < size_; ++m) workers_.emplace_back([this, m] { WorkerLoop(m); });
}

ThreadTeam::~ThreadTeam() {
  quit_.store(true, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ThreadTeam::Run(const std::function<void(int)>& task) {
  if (size_ == 1) {
    task(0);
    return;
  }
  task_ = &task;
  remaining_.store(size_ - 1, std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  task(0);
  for (int i = 0; i < kSpins; ++i) {
    if (remaining_.load(std::memory_order_acquire) == 0) return;
    CpuRelax();
  }
  for (int left = remaining_.load(std::memory_order_acquire); left != 0;
       left = remaining_.load(std::memory_order_acquire))
    remaining_.wait(left, std::memory_order_acquire);
}

void ThreadTeam::WorkerLoop(int member) {
  uint64_t seen = 0;
  while (true) {
    uint64_t g = generation_.load(std::memory_order_acquire);
    for (int i = 0; i < kSpins && g == seen; ++i) {
      CpuRelax();
      g = generation_.load(std::memory_order_acquire);
    }
    while (g == seen) {
      generation_.wait(seen, std::memory_order_acquire);
      g = generation_.load(std::memory_order_acquire);
    }
    seen = g;
    if (quit_.load(std::memory_order_acquire)) return;
    (*task_)(member);
    if (remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) remaining_.notify_one();
  }
}

}  // namespace triax
