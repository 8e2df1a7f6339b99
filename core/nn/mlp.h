// Dense ReLU multilayer perceptrons in float32 with hand-written forward and backward passes.
//
// Data apart from operations: an MlpLayout only knows the shape and where each layer's
// weights sit in one flat parameter array; parameters, gradients, Adam moments and target
// copies are plain float arrays of layout.num_params() values, so optimizers, Polyak
// averaging, the restricted update (which needs the flattened actor gradient) and
// checkpoints all work on contiguous memory. Matrices are column-major, one column per
// sample; products go through core/nn/gemm.h.
#ifndef CAC_CORE_MLP_H
#define CAC_CORE_MLP_H

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/common/aligned.h"
#include "core/common/rng.h"
#include "core/nn/gemm.h"

namespace cac {

class MlpLayout {
  public:
    MlpLayout() = default;
    // sizes = {inputs, hidden..., outputs}; ReLU after every layer but the last.
    explicit MlpLayout(std::vector<int> sizes);

    int inputs() const { return sizes_.front(); }
    int outputs() const { return sizes_.back(); }
    int layers() const { return int(sizes_.size()) - 1; }
    int size(int i) const { return sizes_[i]; }  // width of activation i (0 = input)
    int max_width() const { return max_width_; }
    const std::vector<int> &sizes() const { return sizes_; }
    size_t num_params() const { return num_params_; }
    // Offsets of layer l's weight matrix (size(l+1) x size(l), column-major) and bias.
    size_t weight_offset(int l) const { return w_off_[l]; }
    size_t bias_offset(int l) const { return b_off_[l]; }

    // PyTorch's default Linear initialisation: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
    void init(float *params, Rng &rng) const;

  private:
    std::vector<int> sizes_;
    std::vector<size_t> w_off_, b_off_;
    size_t num_params_ = 0;
    int max_width_ = 0;
};

// Activations and deltas for up to max_batch samples, made once.
class MlpWorkspace {
  public:
    MlpWorkspace() = default;
    MlpWorkspace(const MlpLayout &layout, int max_batch);

    int max_batch() const { return max_batch_; }
    // Activation i, size(i) x max_batch column-major; input(b) is where callers write.
    float *act(int i) { return acts_[i].data(); }
    const float *act(int i) const { return acts_[i].data(); }
    float *input() { return act(0); }
    const float *output() const { return acts_.back().data(); }
    float *output() { return acts_.back().data(); }
    // Gradient of the loss with respect to the network input, size(0) x max_batch.
    const float *input_grad() const { return deltas_[0].data(); }

    // dLoss/d(pre-activation) of activation i (scratch of the backward pass).
    float *delta(int i) { return deltas_[i].data(); }
    GemmContext &gemm() { return gemm_; }

  private:
    int max_batch_ = 0;
    GemmContext gemm_;
    std::vector<Floats> acts_;    // acts_[0] input ... acts_[L] output
    std::vector<Floats> deltas_;  // deltas_[i]: dLoss/d(pre-activation) at i
};

// Forward pass of `batch` samples (columns) from ws.input() to ws.output().
void mlp_forward(const MlpLayout &layout, const float *params, MlpWorkspace &ws, int batch);

// Backward pass after mlp_forward on the same workspace. dout: dLoss/dOutput (outputs x
// batch). grad (num_params values) receives the parameter gradient, overwritten or added to
// (`accumulate`); grad may be NULL to skip it. With want_input_grad, ws.input_grad() holds
// dLoss/dInput afterwards: its rows input_grad_first .. inputs-1 only, packed as
// (inputs - input_grad_first) x batch (the critics' action gradient needs the action rows).
// params_t, if not NULL, holds the weights transposed (mlp_transpose_weights) and serves the
// input gradients of layers 1 .. L-1 instead of transposing their weights in every pass.
void mlp_backward(const MlpLayout &layout, const float *params, MlpWorkspace &ws, int batch,
                  const float *dout, float *grad, bool accumulate, bool want_input_grad,
                  int input_grad_first = 0, const float *params_t = nullptr);

// params_t (num_params values) receives W_l^T (cols x rows, column-major) at weight_offset(l)
// for l = 1 .. L-1; the rest is left as it is. For a network whose backward passes outnumber
// its weight changes (a critic, passed back through once for its own update and once for
// the actor's), so that its weights are transposed once per change.
void mlp_transpose_weights(const MlpLayout &layout, const float *params, float *params_t);

// Keeps only the samples (columns) idx[0] < idx[1] < ... < idx[n-1] of every activation,
// moved to the front in that order, so that a backward pass over a subset of a forward
// batch runs on n columns instead of all of them (the actor's gradient through the minimum
// of twin critics reaches each sample through one twin only).
void mlp_keep_columns(const MlpLayout &layout, MlpWorkspace &ws, const int *idx, int n);

// Forward pass of a few samples using caller-provided scratch (two buffers of
// layout.max_width() * batch floats), for the const, reentrant safety queries. `in` is
// inputs x batch, `out` outputs x batch, both column-major. half, if not NULL, holds the
// parameters as half (floats_to_half of all of params, same offsets): the inner layers
// 1 .. L-2, which hold nearly all the weights of a deep critic, then read their weights from
// it (core/nn/half.h); the input and output layers and every bias stay float.
void mlp_forward_scratch(const MlpLayout &layout, const float *params, const float *in, int batch,
                         float *scratch_a, float *scratch_b, float *out,
                         const uint16_t *half = nullptr);

}  // namespace cac

#endif
