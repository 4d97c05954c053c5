// Dataset splits as libtorch tensors.
#include "daemon/tensors.h"

#include <torch/torch.h>

namespace ego4o::daemon {

std::pair<at::Tensor, at::Tensor> stats_tensors(const dataset::Dataset& d) {
  auto mean = torch::from_blob(const_cast<float*>(d.mean.data()), {dataset::kFeatureDim}, torch::kFloat32).clone();
  auto std = torch::from_blob(const_cast<float*>(d.std.data()), {dataset::kFeatureDim}, torch::kFloat32).clone();
  return {mean, std};
}

at::Tensor normalized_features(const dataset::Split& s, const at::Tensor& mean, const at::Tensor& std) {
  if (s.windows == 0) return torch::empty({0, s.frames, dataset::kFeatureDim});
  auto x = torch::from_blob(const_cast<float*>(s.features.data()), {s.windows, s.frames, dataset::kFeatureDim},
                            torch::kFloat32);
  return ((x - mean) / std).contiguous();
}

}  // namespace ego4o::daemon
