#include "core/nn/adam.h"

#include <cmath>

namespace cac {

// One pass over the moments; `use(i, d)` receives each coordinate's direction
// d = mhat / (sqrt(vhat) + eps). Shared by step() and direction() so both are the same math.
template <class Use>
void Adam::update(const float *grad, Use &&use) {
    ++t_;
    const float b1 = float(config_.beta1), b2 = float(config_.beta2);
    const float inv_bc1 = float(1.0 / (1.0 - std::pow(config_.beta1, double(t_))));
    const float inv_sqrt_bc2 = float(1.0 / std::sqrt(1.0 - std::pow(config_.beta2, double(t_))));
    const float eps = float(config_.eps);
    const size_t n = m_.size();
    float *m = m_.data(), *v = v_.data();
    for (size_t i = 0; i < n; ++i) {
        const float g = grad[i];
        m[i] = b1 * m[i] + (1.0f - b1) * g;
        v[i] = b2 * v[i] + (1.0f - b2) * g * g;
        use(i, m[i] * inv_bc1 / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps));
    }
}

void Adam::step(float *params, const float *grad) {
    step(params, grad, float(config_.lr));
}

void Adam::step(float *params, const float *grad, float lr) {
    update(grad, [&](size_t i, float d) { params[i] -= lr * d; });
}

void Adam::step_and_average(float *params, const float *grad, float *average, float tau) {
    const float lr = float(config_.lr);
    update(grad, [&](size_t i, float d) {
        params[i] -= lr * d;
        average[i] += tau * (params[i] - average[i]);
    });
}

void Adam::direction(const float *grad, float *dir) {
    update(grad, [&](size_t i, float d) { dir[i] = d; });
}

}  // namespace cac
