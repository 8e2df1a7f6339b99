// A fixed pool of worker threads made once (at agent creation) that runs a batch of
// independent tasks and waits for them: the parallel parts of a gradient step (the twin
// critics) without creating threads or allocating in the step. Task i always computes the
// same thing whichever thread runs it, so results do not depend on scheduling.
#ifndef CAC_CORE_THREAD_POOL_H
#define CAC_CORE_THREAD_POOL_H

#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace cac {

class ThreadPool {
  public:
    explicit ThreadPool(int threads);  // threads - 1 workers; the caller is the last one
    ~ThreadPool();
    ThreadPool(const ThreadPool &) = delete;
    ThreadPool &operator=(const ThreadPool &) = delete;

    int threads() const { return int(workers_.size()) + 1; }
    using TaskFn = void (*)(void *context, int task);
    // Runs fn(context, 0..n-1), spread over the threads, and returns when all are done.
    // The tasks must not throw. A plain function and context rather than std::function so
    // that dispatching allocates nothing.
    void run(int n, TaskFn fn, void *context);
    template <class F>
    void run(int n, F &task) {
        run(
            n, [](void *c, int i) { (*static_cast<F *>(c))(i); }, &task);
    }

  private:
    void stop_workers();  // wakes every worker to stop and joins it
    void worker_loop();
    // Takes the next task of the current batch under the lock; false when none is left.
    bool claim(TaskFn *fn, void **context, int *index);
    void finish_one();

    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable wake_, done_;
    TaskFn fn_ = nullptr;
    void *context_ = nullptr;
    int n_tasks_ = 0, next_task_ = 0, pending_ = 0;
    unsigned generation_ = 0;
    bool stop_ = false;
};

}  // namespace cac

#endif
