// Elementwise transcendental functions over arrays: the sampling of a batch's actions and
// noise calls them for every sample. Sixteen (or eight) lanes at a time through glibc's
// vector math library where the build has AVX-512, scalar libm otherwise. The vector forms
// are accurate to a few ulp but not bit-identical to the scalar ones, so a build's results
// depend on which it has (as they do on the matrix kernel).
#ifndef CAC_CORE_VECTOR_MATH_H
#define CAC_CORE_VECTOR_MATH_H

#include <cstddef>

namespace cac {

void tanh_n(const float *x, float *y, size_t n);
void exp_n(const float *x, float *y, size_t n);
// y = log(1 + exp(x)), and x itself above 20 (where the two agree in float).
void softplus_n(const float *x, float *y, size_t n);
// y = sqrt(-2 log(u1)) cos(2 pi u2): Box-Muller on uniforms u1 in (0, 1), u2 in [0, 1).
void box_muller_n(const double *u1, const double *u2, double *y, size_t n);

}  // namespace cac

#endif
