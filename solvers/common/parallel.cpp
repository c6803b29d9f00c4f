#include "solvers/common/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace blend::solvers {

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return static_cast<int>(std::clamp(hw, 1u, 8u));
}

namespace detail {
namespace {

/// Workers never exceed this, whatever a caller asks for.
constexpr int kMaxWorkers = 255;

/// One parallel loop: its blocks, handed out by an atomic counter, and the
/// bookkeeping of the workers that help with it (guarded by the pool's
/// mutex). Lives on the caller's stack for the duration of the loop.
struct Loop {
  void (*task)(const void*, std::size_t) = nullptr;
  const void* context = nullptr;
  std::size_t blocks = 0;
  std::atomic<std::size_t> next{0};
  int open_slots = 0;  ///< workers that may still join
  int helping = 0;     ///< workers running its blocks now
  std::condition_variable helpers_done;
  std::mutex error_mutex;
  std::exception_ptr error;  ///< the first exception a block threw

  /// Runs blocks until none is left. A block that throws ends the loop:
  /// the blocks nobody has taken are skipped and the exception is kept.
  void work() {
    try {
      for (std::size_t b; (b = next.fetch_add(1, std::memory_order_relaxed)) < blocks;)
        task(context, b);
    } catch (...) {
      next.store(blocks, std::memory_order_relaxed);
      std::lock_guard<std::mutex> lk(error_mutex);
      if (!error) error = std::current_exception();
    }
  }
};

class Pool {
 public:
  /// The process-wide pool. Never destroyed: workers wait on a condition
  /// variable until the process exits, so no static destructor can meet a
  /// pool that is already gone.
  static Pool& instance() {
    static Pool* pool = new Pool;
    return *pool;
  }

  void run(Loop& loop, int helpers) {
    {
      std::lock_guard<std::mutex> lk(m_);
      while (static_cast<int>(workers_.size()) < helpers)
        workers_.emplace_back([this] { serve(); });
      loop.open_slots = helpers;
      open_.push_back(&loop);
    }
    if (helpers == 1) {
      wake_.notify_one();
    } else {
      wake_.notify_all();
    }
    loop.work();  // every block is taken when this returns
    std::unique_lock<std::mutex> lk(m_);
    if (loop.open_slots > 0) {  // no latecomers: close the loop
      open_.erase(std::find(open_.begin(), open_.end(), &loop));
      loop.open_slots = 0;
    }
    loop.helpers_done.wait(lk, [&] { return loop.helping == 0; });
    lk.unlock();
    if (loop.error) std::rethrow_exception(loop.error);
  }

 private:
  void serve() {
    std::unique_lock<std::mutex> lk(m_);
    for (;;) {
      wake_.wait(lk, [&] { return !open_.empty(); });
      Loop* loop = open_.front();
      if (--loop->open_slots == 0) open_.pop_front();
      ++loop->helping;
      lk.unlock();
      loop->work();
      lk.lock();
      // Notified under the lock: the caller cannot see helping == 0, return
      // and destroy the loop before this thread has released the mutex.
      if (--loop->helping == 0) loop->helpers_done.notify_one();
    }
  }

  std::mutex m_;
  std::condition_variable wake_;
  std::deque<Loop*> open_;  ///< loops that take more workers, oldest first
  std::vector<std::thread> workers_;
};

}  // namespace

void run_blocks(int threads, std::size_t num_blocks, void (*task)(const void*, std::size_t),
                const void* context) {
  Loop loop;
  loop.task = task;
  loop.context = context;
  loop.blocks = num_blocks;
  if (threads <= 1 || num_blocks <= 1) {
    for (std::size_t b = 0; b < num_blocks; ++b) task(context, b);
    return;
  }
  const std::size_t wanted =
      std::min<std::size_t>(static_cast<std::size_t>(threads), num_blocks) - 1;
  Pool::instance().run(loop, static_cast<int>(std::min<std::size_t>(wanted, kMaxWorkers)));
}

}  // namespace detail
}  // namespace blend::solvers
