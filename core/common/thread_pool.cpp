#include "core/common/thread_pool.h"

#include <string>
#include <system_error>

#include "core/common/error.h"

namespace cac {

ThreadPool::ThreadPool(int threads) {
    workers_.reserve(size_t(threads > 1 ? threads - 1 : 0));
    for (int i = 1; i < threads; ++i) {
        try {
            workers_.emplace_back([this] { worker_loop(); });
        } catch (const std::system_error &e) {
            // A thread limit (ulimit -u, a container's pids limit): stop the workers already
            // started, since a destructor does not run for a half-made object and a joinable
            // std::thread destroyed unjoined aborts the process.
            stop_workers();
            fail(CAC_ERR_NOMEM, "threads: could not start worker thread " + std::to_string(i) +
                                    " of " + std::to_string(threads - 1) + " (" + e.what() +
                                    "); the process or container limits its threads");
        }
    }
}

ThreadPool::~ThreadPool() {
    stop_workers();
}

void ThreadPool::stop_workers() {
    {
        std::lock_guard<std::mutex> lock(mutex_);
        stop_ = true;
    }
    wake_.notify_all();
    for (auto &w : workers_)
        if (w.joinable()) w.join();
    workers_.clear();
}

bool ThreadPool::claim(TaskFn *fn, void **context, int *index) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (next_task_ >= n_tasks_) return false;
    *fn = fn_;
    *context = context_;
    *index = next_task_++;
    return true;
}

void ThreadPool::finish_one() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--pending_ == 0) done_.notify_all();
}

void ThreadPool::run(int n, TaskFn fn, void *context) {
    if (workers_.empty() || n <= 1) {
        for (int i = 0; i < n; ++i) fn(context, i);
        return;
    }
    {
        std::lock_guard<std::mutex> lock(mutex_);
        fn_ = fn;
        context_ = context;
        n_tasks_ = n;
        next_task_ = 0;
        pending_ = n;
        ++generation_;
    }
    wake_.notify_all();
    TaskFn f;
    void *c;
    int i;
    while (claim(&f, &c, &i)) {
        f(c, i);
        finish_one();
    }
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    n_tasks_ = next_task_ = 0;
}

void ThreadPool::worker_loop() {
    unsigned seen = 0;
    for (;;) {
        {
            std::unique_lock<std::mutex> lock(mutex_);
            wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
            if (stop_) return;
            seen = generation_;
        }
        TaskFn f;
        void *c;
        int i;
        while (claim(&f, &c, &i)) {
            f(c, i);
            finish_one();
        }
    }
}

}  // namespace cac
