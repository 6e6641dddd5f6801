#include "runtime_info.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>

namespace decouple::train {
namespace {

TEST(RuntimeInfo, ReportsTorchThreadsAndBlas) {
  const RuntimeInfo info = runtime_info();
  EXPECT_FALSE(info.torch_version.empty());
  EXPECT_GE(info.intra_op_threads, 1);
  EXPECT_FALSE(info.blas_path.empty()) << "no BLAS library is mapped into the process";
  const nlohmann::json json = nlohmann::json::parse(to_json(info));
  EXPECT_EQ(json.at("blas"), info.blas_name);
  EXPECT_EQ(json.at("intra_op_threads"), info.intra_op_threads);
}

TEST(RuntimeInfo, ExpectedBlasIsInUse) {
  // Set-up selects OpenBLAS; the test command sets DECOUPLE_EXPECT_BLAS=OpenBLAS so a machine
  // left on the reference BLAS (8x slower training) fails here rather than silently.
  const char* expected = std::getenv("DECOUPLE_EXPECT_BLAS");
  const RuntimeInfo info = runtime_info();
  if (!expected || !*expected) {
    std::cout << "BLAS in use: " << info.blas_name << " (" << info.blas_path << ")\n";
    return;
  }
  EXPECT_NE(info.blas_name.find(expected), std::string::npos) << "BLAS in use: " << info.blas_name << " at " << info.blas_path;
}

TEST(RuntimeInfo, BlasMatrixProductIsCorrect) { EXPECT_LT(matmul_self_check(), 1e-10); }

TEST(RuntimeInfo, SetThreadsApplies) {
  const int before = runtime_info().intra_op_threads;
  set_threads(1);
  EXPECT_EQ(runtime_info().intra_op_threads, 1);
  set_threads(before);
}

}  // namespace
}  // namespace decouple::train
