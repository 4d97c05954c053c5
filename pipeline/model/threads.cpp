// set_compute_threads: torch's pool and OpenBLAS's, found at run time (the BLAS is a system alternative).
#include "pipeline/model/threads.h"

#include <dlfcn.h>
#include <torch/torch.h>

#include <algorithm>

namespace ego4o::model {

namespace {

// Looked up in the process rather than linked: which BLAS libblas.so.3 resolves to is the machine's choice.
template <typename Fn>
Fn openblas_symbol(const char* name) {
  return reinterpret_cast<Fn>(dlsym(RTLD_DEFAULT, name));
}

}  // namespace

void set_compute_threads(int n) {
  n = std::max(1, n);
  torch::set_num_threads(n);
  if (auto set = openblas_symbol<void (*)(int)>("openblas_set_num_threads")) set(n);
}

int blas_threads() {
  auto get = openblas_symbol<int (*)()>("openblas_get_num_threads");
  return get ? get() : 0;
}

}  // namespace ego4o::model
