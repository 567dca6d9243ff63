// ThreadTeam: a fixed team of threads that runs one data-parallel task at a time, for the
// engine's per-step loops.
//
// Why not OpenMP: libgomp's threads spin-wait at every barrier by default, and its wait
// policy can only be set by environment variable before the library loads. In a daemon that
// runs several jobs on few cores, spinning teams starve each other: the 7,500-clump bench on
// 2 threads fell from 1.4e7 to 4.5e5 sphere-steps/s on a loaded machine (7.0e6 with
// OMP_WAIT_POLICY=passive). This team spins briefly, then sleeps on a futex (C++20
// atomic wait), and the caller's thread is member 0, so a team of 1 is a plain call.
//
// Determinism: Range() gives each member a fixed contiguous slice, so for a fixed team size
// every member always handles the same iterations.
//
// Thread safety: Run() from one thread at a time (the team's owner). The task runs on all
// members concurrently and must not call Run() itself.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace triax {

class ThreadTeam {
 public:
  // REQUIRES: size >= 1. Starts size - 1 worker threads.
  explicit ThreadTeam(int size);
  ~ThreadTeam();
  ThreadTeam(const ThreadTeam&) = delete;
  ThreadTeam& operator=(const ThreadTeam&) = delete;

  int size() const { return size_; }
  // Runs task(member) on every member (the caller is member 0); returns when all are done.
  void Run(const std::function<void(int)>& task);

  // The slice [begin, end) of [0, n) for `member` of a team of `size`: contiguous,
  // in member order, sizes differing by at most one.
  static void Range(int64_t n, int member, int size, int64_t& begin, int64_t& end) {
    const int64_t base = n / size, extra = n % size;
    begin = member * base + std::min<int64_t>(member, extra);
    end = begin + base + (member < extra ? 1 : 0);
  }

 private:
  void WorkerLoop(int member);

  const int size_;
  std::vector<std::thread> workers_;
  const std::function<void(int)>* task_ = nullptr;  // valid during Run()
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> remaining_{0};
  std::atomic<bool> quit_{false};
};

}  // namespace triax
