#include "distributed.h"

#include "train_error.h"

#include <gloo/allreduce_ring_chunked.h>
#include <gloo/broadcast_one_to_all.h>
#include <gloo/common/error.h>
#include <gloo/rendezvous/context.h>
#include <gloo/rendezvous/prefix_store.h>
#include <gloo/rendezvous/store.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <map>
#include <thread>
#include <tuple>

namespace decouple::train {

namespace {

// An integer variable of the environment, or `fallback` when unset; errors name it.
Result<long> integer_variable(const char* name, long fallback, long lo, long hi) {
  const char* text = std::getenv(name);
  if (!text || !*text) return fallback;
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (*end != '\0' || v < lo || v > hi)
    return error_at(name, "'" + std::string(text) + "' is not a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
  return v;
}

}  // namespace

Result<Rendezvous> rendezvous_from_environment() {
  Rendezvous r;
  Result<long> world = integer_variable("WORLD_SIZE", 1, 1, 4096);
  if (!world) return world.status().error();
  r.world = static_cast<int>(world.value());
  if (r.world == 1) return r;
  Result<long> rank = integer_variable("RANK", -1, 0, r.world - 1);
  if (!rank) return rank.status().error();
  if (rank.value() < 0)
    return error_at("RANK", "WORLD_SIZE is " + std::to_string(r.world) + " but RANK is not set (0 to " + std::to_string(r.world - 1) + ")");
  r.rank = static_cast<int>(rank.value());
  if (const char* a = std::getenv("MASTER_ADDR"); a && *a) r.address = a;
  Result<long> port = integer_variable("MASTER_PORT", 29500, 1, 65535);
  if (!port) return port.status().error();
  r.port = static_cast<int>(port.value());
  Result<long> local = integer_variable("LOCAL_WORLD_SIZE", 1, 1, r.world);
  if (!local) return local.status().error();
  r.local_world = static_cast<int>(local.value());
  Result<long> timeout = integer_variable("DECOUPLE_DIST_TIMEOUT", 120, 1, 86400);
  if (!timeout) return timeout.status().error();
  r.timeout = std::chrono::milliseconds(timeout.value() * 1000);
  return r;
}

std::pair<std::int64_t, std::int64_t> shard(std::int64_t n, int rank, int world) {
  const std::int64_t base = n / world, extra = n % world;
  const std::int64_t first = rank * base + std::min<std::int64_t>(rank, extra);
  return {first, first + base + (rank < extra ? 1 : 0)};
}

namespace {

// The c10d store, as Gloo's own rendezvous reads one.
class GlooStore : public gloo::rendezvous::Store {
 public:
  explicit GlooStore(c10::intrusive_ptr<c10d::Store> store) : store_(std::move(store)) {}
  void set(const std::string& key, const std::vector<char>& data) override {
    store_->set(key, std::vector<std::uint8_t>(data.begin(), data.end()));
  }
  std::vector<char> get(const std::string& key) override {
    const std::vector<std::uint8_t> v = store_->get(key);
    return {v.begin(), v.end()};
  }
  void wait(const std::vector<std::string>& keys) override { store_->wait(keys); }
  void wait(const std::vector<std::string>& keys, const std::chrono::milliseconds& timeout) override { store_->wait(keys, timeout); }

 private:
  c10::intrusive_ptr<c10d::Store> store_;
};

// What a collective that failed (a rank gone, the timeout) throws.
TrainError lost_ranks(int rank, int world, const std::exception& e) {
  return TrainError(error_at("rank " + std::to_string(rank) + " of " + std::to_string(world),
                             std::string("lost the other ranks (one stopped, or none answered within the timeout): ") + e.what())
                        .message);
}

enum class Collective { kSum, kBroadcast };

// A Gloo collective bound to `data` (`count` values): the sum is the chunked ring, which reduces
// each chunk along the ring once and then hands the result round, so that every rank ends with
// the same bits (the plain ring adds in a different order on each rank from three ranks up); the
// broadcast sends rank 0's values to each other rank.
template <typename T>
std::unique_ptr<gloo::Algorithm> make_collective(Collective kind, const std::shared_ptr<gloo::Context>& context, T* data,
                                                 std::int64_t count) {
  if (kind == Collective::kSum)
    return std::make_unique<gloo::AllreduceRingChunked<T>>(context, std::vector<T*>{data}, static_cast<int>(count));
  return std::make_unique<gloo::BroadcastOneToAll<T>>(context, std::vector<T*>{data}, static_cast<std::size_t>(count), 0, 0);
}

}  // namespace

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  // Every sum and broadcast runs on Gloo's algorithms over pairs that the calling thread polls
  // itself. Through c10d's ProcessGroupGloo each call hops to a worker thread and back, and on a
  // virtual machine those wake-ups cost more than the arithmetic of a small batch (570 us for one
  // value against 30 us here).
  std::shared_ptr<gloo::rendezvous::Context> context;
  // Gloo binds an algorithm to one buffer and to slots that every rank numbers alike, so each
  // (kind, type, length) is made once, in the same order on every rank, and kept: a training run
  // uses a handful (a stage's gradients, a loss, its weights).
  struct Bound {
    torch::Tensor buffer;
    std::unique_ptr<gloo::Algorithm> algorithm;
  };
  std::map<std::tuple<Collective, c10::ScalarType, std::int64_t>, Bound> made;

  // Runs `kind` on `flat` (float32 or float64, any shape, contiguous or not) in place for rank
  // `r`; a rank gone or silent for the timeout throws TrainError naming them.
  void run(Collective kind, torch::Tensor& flat, const Rendezvous& r) {
    if (r.world == 1) return;
    try {
      run_unguarded(kind, flat);
    } catch (const gloo::Exception& e) {
      throw lost_ranks(r.rank, r.world, e);
    }
  }

 private:
  void run_unguarded(Collective kind, torch::Tensor& flat) {
    const c10::ScalarType type = flat.scalar_type();
    // Gloo's ring counts bytes in an int. Both are the callers' mistakes, never the user's.
    if ((type != torch::kFloat32 && type != torch::kFloat64) || flat.numel() > std::numeric_limits<int>::max() / 8)
      throw TrainError(std::string("a sum or broadcast over the ranks takes at most 2^28 float32 or float64 values, not ") +
                       std::to_string(flat.numel()) + " of " + c10::toString(type));
    const auto key = std::make_tuple(kind, type, flat.numel());
    auto it = made.find(key);
    if (it == made.end()) {
      // Every rank calls the same sequence of collectives, so a full table is emptied on all of
      // them at the same call and the slots stay paired.
      if (made.size() >= 16) made.clear();
      Bound b;
      b.buffer = torch::empty({flat.numel()}, flat.options());
      b.algorithm = type == torch::kFloat32 ? make_collective(kind, context, b.buffer.data_ptr<float>(), flat.numel())
                                            : make_collective(kind, context, b.buffer.data_ptr<double>(), flat.numel());
      it = made.emplace(key, std::move(b)).first;
    }
    Bound& b = it->second;
    b.buffer.copy_(flat.reshape({-1}));
    b.algorithm->run();
    flat.copy_(b.buffer.view_as(flat));
  }
};

ProcessGroup::ProcessGroup(const Rendezvous& r) : rendezvous_(r), impl_(std::make_unique<Impl>()) {}
ProcessGroup::~ProcessGroup() = default;

Result<std::shared_ptr<ProcessGroup>> ProcessGroup::join(const Rendezvous& r) {
  const std::string where = "rank " + std::to_string(r.rank) + " of " + std::to_string(r.world) + " (MASTER_ADDR " + r.address + ":" +
                            std::to_string(r.port) + ")";
  std::shared_ptr<ProcessGroup> g(new ProcessGroup(r));
  if (r.world == 1) return g;
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<std::uint16_t>(r.port);
    o.isServer = r.rank == 0;
    o.numWorkers = static_cast<std::size_t>(r.world);
    o.waitWorkers = true;
    o.timeout = r.timeout;
    g->impl_->store = c10::make_intrusive<c10d::TCPStore>(r.address, o);
    // The network interface, chosen as c10d's Gloo backend chooses it: GLOO_SOCKET_IFNAME when
    // given (as PyTorch reads it), loopback when every rank is on this machine, else the one this
    // host's name resolves to.
    const char* interface = std::getenv("GLOO_SOCKET_IFNAME");
    const bool loopback = r.address == "localhost" || r.address.rfind("127.", 0) == 0;
    std::shared_ptr<gloo::transport::Device> device = interface && *interface ? c10d::ProcessGroupGloo::createDeviceForInterface(interface)
                                                      : loopback              ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                                                              : c10d::ProcessGroupGloo::createDefaultDevice();
    GlooStore store(g->impl_->store);
    gloo::rendezvous::PrefixStore prefix("decouple", store);
    auto context = std::make_shared<gloo::rendezvous::Context>(r.rank, r.world);
    context->setTimeout(r.timeout);
    context->connectFullMesh(prefix, device);
    // A rank that spins while it waits keeps its core awake (no wake-up at all), which pays only
    // while every local rank has a core of its own; otherwise the spinning would take the core
    // from the rank it waits for, and the read blocks instead (one wake-up).
    const bool spin = static_cast<unsigned>(r.local_world) <= std::max(1u, std::thread::hardware_concurrency());
    for (int i = 0; i < r.world; ++i)
      if (i != r.rank) context->getPair(i)->setSync(true, spin);
    g->impl_->context = context;
  } catch (const std::exception& e) {
    return error_at(where, std::string("cannot join the other ranks: ") + e.what());
  }
  return g;
}

void ProcessGroup::sum(torch::Tensor& flat) { impl_->run(Collective::kSum, flat, rendezvous_); }

void ProcessGroup::broadcast(torch::Tensor& flat) { impl_->run(Collective::kBroadcast, flat, rendezvous_); }

void broadcast_parameters(ProcessGroup& group, torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  for (const torch::Tensor& p : module.parameters()) parts.push_back(p.detach().reshape({-1}));
  if (parts.empty()) return;
  torch::Tensor flat = torch::cat(parts).contiguous();
  group.broadcast(flat);
  std::int64_t at = 0;
  for (torch::Tensor p : module.parameters()) {
    p.copy_(flat.slice(0, at, at + p.numel()).view_as(p));
    at += p.numel();
  }
}

void sum_gradients(ProcessGroup& group, torch::nn::Module& module, double* loss) {
  torch::NoGradGuard no_grad;
  // One float32 message: the gradients, then the loss split into a float32 value and its
  // remainder, so that the loss's sum keeps about double precision without a second message.
  std::vector<torch::Tensor> parts;
  for (const torch::Tensor& p : module.parameters())
    parts.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}, p.options()));
  if (loss) {
    const float high = static_cast<float>(*loss);
    parts.push_back(torch::tensor({high, static_cast<float>(*loss - high)}, torch::kFloat32));
  }
  torch::Tensor flat = torch::cat(parts).contiguous();
  group.sum(flat);
  std::int64_t at = 0;
  for (torch::Tensor p : module.parameters()) {
    const torch::Tensor g = flat.slice(0, at, at + p.numel()).view_as(p);
    if (p.grad().defined())
      p.mutable_grad().copy_(g);
    else
      p.mutable_grad() = g.clone();
    at += p.numel();
  }
  if (loss) *loss = static_cast<double>(flat[at].item<float>()) + static_cast<double>(flat[at + 1].item<float>());
}

void sum_doubles(ProcessGroup& group, std::vector<torch::Tensor>& parts, double* loss) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> flat_parts;
  for (const torch::Tensor& t : parts) flat_parts.push_back(t.reshape({-1}));
  flat_parts.push_back(torch::tensor({loss ? *loss : 0.0}, torch::kFloat64));
  torch::Tensor flat = torch::cat(flat_parts).contiguous();
  group.sum(flat);
  std::int64_t at = 0;
  for (torch::Tensor& t : parts) {
    t.copy_(flat.slice(0, at, at + t.numel()).view_as(t));
    at += t.numel();
  }
  if (loss) *loss = flat[at].item<double>();
}

double sum_value(ProcessGroup& group, double value) {
  torch::Tensor t = torch::tensor({value}, torch::kFloat64);
  group.sum(t);
  return t.item<double>();
}

bool same_weights(ProcessGroup& group, torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  for (const torch::Tensor& p : module.parameters()) parts.push_back(p.detach().reshape({-1}));
  if (parts.empty()) return true;
  const torch::Tensor mine = torch::cat(parts).contiguous();
  torch::Tensor lead = mine.clone();
  group.broadcast(lead);
  const double differing = sum_value(group, torch::equal(mine, lead) ? 0.0 : 1.0);
  return differing == 0.0;
}

}  // namespace decouple::train
