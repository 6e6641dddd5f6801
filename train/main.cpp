// `decouple-train`: the training command line. Exceptions from train/ are caught here, once, and
// printed as one line.

#include "runtime_info.h"

#include <CLI/CLI.hpp>

#include <exception>
#include <iomanip>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"decouple-train: train Decouple's networks (LibTorch)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "decouple-train 0.1.0");

  bool json = false;
  int threads = 0;
  CLI::App* env = app.add_subcommand("env", "Print LibTorch version, threads and the BLAS in use, with a matmul speed check");
  env->add_flag("--json", json, "Print JSON (as recorded in run metadata)");
  env->add_option("--threads", threads, "Set the intra-op thread count first")->check(CLI::PositiveNumber);
  env->callback([&] {
    if (threads > 0) decouple::train::set_threads(threads);
    const decouple::train::RuntimeInfo info = decouple::train::runtime_info();
    if (json) {
      std::cout << decouple::train::to_json(info) << '\n';
      return;
    }
    std::cout << "LibTorch      " << info.torch_version << '\n'
              << "threads       " << info.intra_op_threads << " intra-op, " << info.inter_op_threads << " inter-op\n"
              << "BLAS          " << info.blas_name << " (" << (info.blas_path.empty() ? "not found" : info.blas_path)
              << ")\n";
    if (!info.blas_config.empty())
      std::cout << "BLAS config   " << info.blas_config << ", " << info.blas_threads << " threads\n";
    std::cout << "matmul 512^3  " << std::fixed << std::setprecision(1) << decouple::train::matmul_gflops(512, 5)
              << " GFLOP/s (float32)\n";
  });

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "decouple-train: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
