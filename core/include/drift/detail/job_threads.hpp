// Host threads that live as long as their owner and run the jobs handed to them, in the
// order given, each job's result (or what it threw) through a future: the reads ahead of a
// grid series (grid_engine.hpp). A job's future is ready as soon as the job returns. (A
// future of std::async is ready only once its thread has ended, and a thread that ends
// also tears down what the CUDA runtime holds for it: time the steps would wait.)
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace drift::detail {

class JobThreads {
 public:
  /// n threads (none for n = 0: then submit runs nothing and must not be called).
  explicit JobThreads(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) threads_.emplace_back([this] { work(); });
  }
  /// Runs the jobs still queued, then ends the threads.
  ~JobThreads() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    ready_.notify_all();
    for (auto& t : threads_) t.join();
  }
  JobThreads(const JobThreads&) = delete;
  JobThreads& operator=(const JobThreads&) = delete;

  std::size_t size() const { return threads_.size(); }

  /// Queues fn() for the next free thread; its result, or what it throws, comes through
  /// the future.
  template <class Fn>
  std::future<std::invoke_result_t<Fn&>> submit(Fn fn) {
    using R = std::invoke_result_t<Fn&>;
    auto task = std::make_shared<std::packaged_task<R()>>(std::move(fn));
    std::future<R> result = task->get_future();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.emplace_back([task] { (*task)(); });
    }
    ready_.notify_one();
    return result;
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
        if (jobs_.empty()) return;  // stopped, and nothing left to run
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();  // a packaged_task: what the job throws goes to its future
    }
  }

  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  std::vector<std::thread> threads_;  ///< last: they start once the rest is built
};

}  // namespace drift::detail
