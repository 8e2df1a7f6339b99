// Adam (Kingma & Ba) on a flat parameter array, with PyTorch's bias correction, so the
// same hyperparameters mean the same thing as in the reference implementations.
#ifndef CAC_CORE_ADAM_H
#define CAC_CORE_ADAM_H

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/common/aligned.h"

namespace cac {

struct AdamConfig {
    double lr = 3e-4;
    double beta1 = 0.9;
    double beta2 = 0.999;
    double eps = 1e-8;
};

class Adam {
  public:
    Adam() = default;
    Adam(size_t n, const AdamConfig &config) : config_(config), m_(n, 0.0f), v_(n, 0.0f) {}

    // params -= lr * mhat / (sqrt(vhat) + eps), elementwise; allocation-free.
    void step(float *params, const float *grad);
    // The same with a rate given for this step (a schedule) instead of config().lr.
    void step(float *params, const float *grad, float lr);
    // step(params, grad), then average += tau * (params - average) for every coordinate in
    // the same pass: the Polyak average of a target network, while params are in registers
    // (the separate pass re-read all of them).
    void step_and_average(float *params, const float *grad, float *average, float tau);
    // Updates the moments with grad like step() but writes the direction
    // mhat / (sqrt(vhat) + eps) instead of applying it (the step would be -lr * direction).
    void direction(const float *grad, float *dir);

    size_t size() const { return m_.size(); }
    uint64_t steps() const { return t_; }
    const AdamConfig &config() const { return config_; }
    // State, for checkpoints.
    Floats &m() { return m_; }
    Floats &v() { return v_; }
    const Floats &m() const { return m_; }
    const Floats &v() const { return v_; }
    void set_steps(uint64_t t) { t_ = t; }

  private:
    template <class Use>
    void update(const float *grad, Use &&use);

    AdamConfig config_;
    Floats m_, v_;
    uint64_t t_ = 0;
};

}  // namespace cac

#endif
