#pragma once
// Data-parallel training over processes and machines, on LibTorch's own distributed layer (c10d,
// Gloo backend over TCP). Every rank holds the whole data set and the same weights; each evaluates
// its share of the rows (of a mini-batch, or of the full batch for SCG and L-BFGS), and the
// gradients and losses are summed over the ranks, so every rank takes the same step. With the same
// seed and global batch a run on N ranks follows the one-process run up to the order of the sums.
// c10d serves the rendezvous (its TCPStore) and picks the network interface as its Gloo backend
// does; the sums and broadcasts run on Gloo's algorithms directly, on connections the training
// thread reads itself, without c10d's worker threads: each hop to a thread and back cost more
// than a small batch's arithmetic here.
//
// Ranks meet through the usual variables: WORLD_SIZE, RANK, MASTER_ADDR, MASTER_PORT (rank 0 serves
// the rendezvous there). `decouple-train --nproc N` sets them for N processes on this machine.
// Includes LibTorch: train/*.cpp and the training tests only.

#include "core/result.h"

#include <torch/torch.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace decouple::train {

/// Where a rank is and finds the others.
struct Rendezvous {
  int world = 1, rank = 0;
  std::string address = "127.0.0.1";  ///< MASTER_ADDR: rank 0's host
  int port = 29500;                   ///< MASTER_PORT
  int local_world = 1;                ///< LOCAL_WORLD_SIZE: ranks on this machine (they share its cores)
  /// How long a rank waits for the others, to join and in every sum, before it stops with an
  /// error (DECOUPLE_DIST_TIMEOUT seconds).
  std::chrono::milliseconds timeout{120000};
};

/// The variables above; a process without WORLD_SIZE (or with 1) is a run of its own. Errors name
/// the variable and its value.
Result<Rendezvous> rendezvous_from_environment();

/// The rows [first, last) of `n` that `rank` of `world` takes: contiguous, in rank order, sizes
/// differing by at most one.
std::pair<std::int64_t, std::int64_t> shard(std::int64_t n, int rank, int world);

class ProcessGroup {
 public:
  /// Joins the group: blocks until every rank has come (at most the timeout). Errors name the
  /// address and what went wrong.
  static Result<std::shared_ptr<ProcessGroup>> join(const Rendezvous& rendezvous);
  ~ProcessGroup();

  int rank() const { return rendezvous_.rank; }
  int world() const { return rendezvous_.world; }

  /// Sums `flat` (a contiguous float32 or float64 vector) over the ranks, in place, the same sum
  /// on every rank. A rank that has gone, or is silent for the timeout, makes this throw
  /// TrainError naming the ranks.
  void sum(torch::Tensor& flat);
  /// Rank 0's values of `flat` on every rank.
  void broadcast(torch::Tensor& flat);

 private:
  struct Impl;
  explicit ProcessGroup(const Rendezvous& r);
  Rendezvous rendezvous_;
  std::unique_ptr<Impl> impl_;
};

/// Every parameter of `module` set to rank 0's values (the ranks start a stage from the same
/// weights however they got them).
void broadcast_parameters(ProcessGroup& group, torch::nn::Module& module);

/// The gradients of `module`'s parameters summed over the ranks (undefined ones count as zero and
/// are defined after), with `loss` summed too when not null; one message for all of it.
void sum_gradients(ProcessGroup& group, torch::nn::Module& module, double* loss);

/// Each tensor of `parts` (float64) summed over the ranks in place, with `loss` too when not
/// null; one message for all of it. For the full-batch gradients, which are summed in double.
void sum_doubles(ProcessGroup& group, std::vector<torch::Tensor>& parts, double* loss);

/// A value summed over the ranks.
double sum_value(ProcessGroup& group, double value);

/// Whether every rank holds exactly rank 0's parameters of `module`, bit for bit (the same answer
/// on every rank).
bool same_weights(ProcessGroup& group, torch::nn::Module& module);

}  // namespace decouple::train
