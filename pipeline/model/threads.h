// One thread count for everything that computes: libtorch's intra-op pool and the BLAS under it.
#pragma once

namespace ego4o::model {

// torch::set_num_threads(n), and the same count for OpenBLAS when it is the BLAS this process loaded.
// Debian's libtorch calls the system BLAS (the libblas.so.3 alternative, OpenBLAS's pthreads build here),
// which keeps its own pool sized to the machine and does not follow torch's setting: with torch at one
// thread, an OpenBLAS thread still spun on a core for the daemon's whole run (10.1 s of CPU in 11 s of
// `make demo`; 0.8 s with it set). n < 1 is taken as 1.
void set_compute_threads(int n);

// OpenBLAS's thread count, or 0 when OpenBLAS is not the loaded BLAS (another BLAS keeps its own).
int blas_threads();

}  // namespace ego4o::model
