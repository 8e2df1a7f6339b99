#include "core/adam.h"

#include <cmath>

namespace cac {

void Adam::step(float *params, const float *grad) {
    ++t_;
    const float b1 = float(config_.beta1), b2 = float(config_.beta2);
    const double bc1 = 1.0 - std::pow(config_.beta1, double(t_));
    const double bc2 = 1.0 - std::pow(config_.beta2, double(t_));
    const float step_size = float(config_.lr / bc1);
    const float inv_sqrt_bc2 = float(1.0 / std::sqrt(bc2));
    const float eps = float(config_.eps);
    const size_t n = m_.size();
    float *m = m_.data(), *v = v_.data();
    for (size_t i = 0; i < n; ++i) {
        const float g = grad[i];
        m[i] = b1 * m[i] + (1.0f - b1) * g;
        v[i] = b2 * v[i] + (1.0f - b2) * g * g;
        params[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
    }
}

}  // namespace cac

namespace cac {

void Adam::direction(const float *grad, float *dir) {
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
        dir[i] = m[i] * inv_bc1 / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
    }
}

}  // namespace cac
