// Dataset splits as libtorch tensors (normalised features, joints, IMUs) for the train/eval commands.
#pragma once

#include <ATen/core/Tensor.h>

#include <utility>

#include "pipeline/dataset/dataset.h"

namespace ego4o::daemon {

// The dataset's training statistics as [263] float tensors (mean, std).
std::pair<at::Tensor, at::Tensor> stats_tensors(const dataset::Dataset& d);
// [windows, frames, 263], (x - mean) / std.
at::Tensor normalized_features(const dataset::Split& s, const at::Tensor& mean, const at::Tensor& std);

}  // namespace ego4o::daemon
