// `ego4o doctor`: what the runtime found (libtorch and its BLAS, threads, ZeroMQ, the shared data).
#include <ATen/Parallel.h>
#include <link.h>
#include <torch/torch.h>
#include <torch/version.h>
#include <zmq.h>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "daemon/commands.h"
#include "daemon/version.h"
#include "pipeline/core/paths.h"
#include "pipeline/model/threads.h"

namespace ego4o::daemon {

namespace {

// Shared objects actually mapped into this process whose file name contains one of `keys`: the
// libblas.so.3 alternative decides at run time whether OpenBLAS or the slow reference BLAS runs.
std::vector<std::string> loaded_libraries(std::vector<std::string> keys) {
  struct Query {
    std::vector<std::string> keys, found;
  } q{std::move(keys), {}};
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        auto* q = static_cast<Query*>(data);
        const std::string name = info->dlpi_name ? info->dlpi_name : "";
        const std::string file = name.substr(name.find_last_of('/') + 1);
        for (const auto& k : q->keys) {
          if (file.find(k) != std::string::npos) {
            q->found.push_back(name);
            break;
          }
        }
        return 0;
      },
      &q);
  return q.found;
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s.empty() ? "none mapped" : s;
}

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v ? v : fallback;
}

int run_doctor(int threads) {
  if (threads > 0) model::set_compute_threads(threads);
  // A tiny matmul forces the BLAS library to load, so the list below is what really runs.
  auto a = torch::randn({64, 64});
  (void)torch::mm(a, a).sum().item<float>();

  std::cout << "ego4o " << kVersion << "\n";
  // The headers' version is upstream's (Debian's 1.13.1 package ships 1.13.0 headers and sonames).
  std::cout << "libtorch:        " << TORCH_VERSION << " (headers); loaded "
            << joined(loaded_libraries({"libtorch_cpu"})) << "\n";
  const std::string cfg = at::show_config();
  const auto pos = cfg.find("BLAS_INFO=");
  std::cout << "BLAS (build):    "
            << (pos == std::string::npos ? "unknown" : cfg.substr(pos + 10, cfg.find(',', pos) - pos - 10)) << "\n";
  std::cout << "BLAS (loaded):   " << joined(loaded_libraries({"blas", "lapack"})) << "\n";
  std::cout << "threads:         intra-op " << at::get_num_threads() << ", inter-op " << at::get_num_interop_threads()
            << ", hardware " << std::thread::hardware_concurrency() << "\n";
  const int blas = model::blas_threads();
  std::cout << "BLAS threads:    "
            << (blas > 0 ? std::to_string(blas) + " (OpenBLAS; the commands set it with their --threads)"
                         : std::string("not OpenBLAS (its own setting)"))
            << "\n";
  std::cout << "thread env:      OMP_NUM_THREADS=" << env_or("OMP_NUM_THREADS", "(unset)")
            << " OPENBLAS_NUM_THREADS=" << env_or("OPENBLAS_NUM_THREADS", "(unset)")
            << " OPENBLAS_CORETYPE=" << env_or("OPENBLAS_CORETYPE", "(unset)") << "\n";
  int major = 0, minor = 0, patch = 0;
  zmq_version(&major, &minor, &patch);
  std::cout << "ZeroMQ:          " << major << "." << minor << "." << patch << "\n";
  const auto data = core::find_shared_data();
  std::cout << "shared data:     "
            << (data ? *data + " (present)" : std::string("absent (../shared/data not found; set EGO4O_DATA)")) << "\n";
  const auto unpacked = core::find_unpacked_data();
  std::cout << "unpacked data:   " << (unpacked ? *unpacked : std::string("absent (run: make data)")) << "\n";
  return 0;
}

}  // namespace

void add_doctor_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("doctor", "Print the libraries, BLAS, threads and data this build found");
  auto threads = std::make_shared<int>(0);
  cmd->add_option("--threads", *threads, "Set torch intra-op threads before reporting (0 = leave default)");
  cmd->callback([threads, &rc] { rc = run_doctor(*threads); });
}

}  // namespace ego4o::daemon
