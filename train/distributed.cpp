#include "distributed.h"

#include "trainer.h"

#include <gloo/allreduce_ring.h>
#include <gloo/rendezvous/context.h>
#include <gloo/rendezvous/prefix_store.h>
#include <gloo/rendezvous/store.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <thread>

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

}  // namespace

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  // The float32 sums of every mini-batch: Gloo's ring on pairs the calling thread polls itself.
  // Through ProcessGroupGloo each sum hops to its worker thread and back, and on a virtual
  // machine those wake-ups cost more than the arithmetic of a small batch.
  std::shared_ptr<gloo::rendezvous::Context> polled;
  torch::Tensor ring_buffer;  // the ring is bound to one buffer; remade when the size changes
  std::unique_ptr<gloo::AllreduceRing<float>> ring;
};

ProcessGroup::ProcessGroup(const Rendezvous& r) : rendezvous_(r), impl_(std::make_unique<Impl>()) {}
ProcessGroup::~ProcessGroup() = default;

Result<std::shared_ptr<ProcessGroup>> ProcessGroup::join(const Rendezvous& r) {
  const std::string where = "rank " + std::to_string(r.rank) + " of " + std::to_string(r.world) + " (MASTER_ADDR " + r.address + ":" +
                            std::to_string(r.port) + ")";
  std::shared_ptr<ProcessGroup> g(new ProcessGroup(r));
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<std::uint16_t>(r.port);
    o.isServer = r.rank == 0;
    o.numWorkers = static_cast<std::size_t>(r.world);
    o.waitWorkers = true;
    o.timeout = r.timeout;
    g->impl_->store = c10::make_intrusive<c10d::TCPStore>(r.address, o);
    auto options = c10d::ProcessGroupGloo::Options::create(r.timeout);
    // The network interface: GLOO_SOCKET_IFNAME when given (as PyTorch reads it), loopback when
    // every rank is on this machine, else the one this host's name resolves to.
    const char* interface = std::getenv("GLOO_SOCKET_IFNAME");
    const bool loopback = r.address == "localhost" || r.address.rfind("127.", 0) == 0;
    options->devices.push_back(interface && *interface ? c10d::ProcessGroupGloo::createDeviceForInterface(interface)
                               : loopback              ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                                       : c10d::ProcessGroupGloo::createDefaultDevice());
    g->impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(g->impl_->store, r.rank, r.world, options);
    if (r.world > 1) {
      GlooStore store(g->impl_->store);
      gloo::rendezvous::PrefixStore prefix("decouple-polled", store);
      auto context = std::make_shared<gloo::rendezvous::Context>(r.rank, r.world);
      context->setTimeout(r.timeout);
      context->connectFullMesh(prefix, options->devices.front());
      // A rank that spins while it waits keeps its core awake (no wake-up at all), which pays
      // only while every local rank has a core of its own; otherwise the spinning would take
      // the core from the rank it waits for, and the read blocks instead (one wake-up).
      const bool spin = static_cast<unsigned>(r.local_world) <= std::max(1u, std::thread::hardware_concurrency());
      for (int i = 0; i < r.world; ++i)
        if (i != r.rank) context->getPair(i)->setSync(true, spin);
      g->impl_->polled = context;
    }
  } catch (const std::exception& e) {
    return error_at(where, std::string("cannot join the other ranks: ") + e.what());
  }
  return g;
}

void ProcessGroup::sum(torch::Tensor& flat) {
  if (!impl_->polled || flat.scalar_type() != torch::kFloat32) {
    wait([&](std::vector<at::Tensor>& t) { return impl_->group->allreduce(t); }, flat);
    return;
  }
  try {
    Impl& m = *impl_;
    if (!m.ring || m.ring_buffer.numel() != flat.numel()) {
      m.ring.reset();
      m.ring_buffer = torch::empty({flat.numel()}, torch::kFloat32);
      m.ring = std::make_unique<gloo::AllreduceRing<float>>(m.polled, std::vector<float*>{m.ring_buffer.data_ptr<float>()},
                                                            static_cast<int>(flat.numel()));
    }
    m.ring_buffer.copy_(flat.reshape({-1}));
    m.ring->run();
    flat.copy_(m.ring_buffer.view_as(flat));
  } catch (const std::exception& e) {
    throw lost_ranks(rank(), world(), e);
  }
}

void ProcessGroup::broadcast(torch::Tensor& flat) {
  wait([&](std::vector<at::Tensor>& t) { return impl_->group->broadcast(t); }, flat);
}

void ProcessGroup::wait(const std::function<c10::intrusive_ptr<c10d::Work>(std::vector<at::Tensor>&)>& start, torch::Tensor& flat) {
  std::vector<at::Tensor> tensors{flat};
  try {
    const c10::intrusive_ptr<c10d::Work> work = start(tensors);
    // Yielding instead of sleeping keeps this core awake for Gloo's threads, whose wake-ups
    // otherwise cost more than a small message (a waiting core goes idle; waking it is slow
    // on a virtual machine). Gloo's timeout completes the work with its error.
    while (!work->isCompleted()) std::this_thread::yield();
    work->wait();
  } catch (const std::exception& e) {
    throw lost_ranks(rank(), world(), e);
  }
}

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
