#include "launcher.h"

#include "core/result.h"

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

namespace decouple::train {

namespace {

// A TCP port nobody listens on now (the kernel's choice for port 0); rank 0 binds it a moment
// later. 0 when none could be had.
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return 0;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t size = sizeof a;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &size) == 0)
    port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

// One line on stderr, built as every message is (core/result.h).
void report(const std::string& where, const std::string& what) { std::fprintf(stderr, "%s\n", error_at(where, what).message.c_str()); }

std::string how_it_ended(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("was killed by signal ") + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  return "stopped";
}

// The signal that asked the launcher to stop (SIGTERM, SIGINT, SIGHUP), 0 while none has.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

// The launcher's stop signals interrupt its wait (no SA_RESTART), so it can pass them on.
void catch_stop_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) ::sigaction(sig, &action, nullptr);
}

}  // namespace

int run_local_ranks(int argc, char** argv, int ranks) {
  // The same command line without --nproc.
  std::vector<std::string> args;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--nproc") {
      ++i;
      continue;
    }
    if (a.rfind("--nproc=", 0) == 0) continue;
    args.push_back(a);
  }
  const char* given = std::getenv("MASTER_PORT");
  const int port = given && *given ? std::atoi(given) : free_port();
  if (port <= 0) {
    report("--nproc", "no free TCP port on 127.0.0.1 for the ranks to meet (set MASTER_PORT)");
    return 1;
  }
  std::vector<pid_t> pids(ranks, -1);
  catch_stop_signals();
  const pid_t launcher = ::getpid();
  for (int r = 0; r < ranks; ++r) {
    const pid_t pid = ::fork();
    if (pid < 0) {
      report("--nproc", "cannot start rank " + std::to_string(r) + " (" + std::strerror(errno) + ")");
      for (pid_t p : pids)
        if (p > 0) ::kill(p, SIGTERM);
      return 1;
    }
    if (pid == 0) {
      // A rank dies with its launcher, however the launcher ends (even SIGKILL, which it cannot
      // pass on): an orphan would go on writing the run folder. The launcher may have died before
      // this line: then its parent is another process already.
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != launcher) ::_exit(1);
      for (int sig : {SIGTERM, SIGINT, SIGHUP}) ::signal(sig, SIG_DFL);
      ::setenv("WORLD_SIZE", std::to_string(ranks).c_str(), 1);
      ::setenv("RANK", std::to_string(r).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(ranks).c_str(), 1);
      ::setenv("MASTER_ADDR", "127.0.0.1", 1);
      ::setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      std::vector<char*> child;
      for (std::string& a : args) child.push_back(a.data());
      child.push_back(nullptr);
      ::execv("/proc/self/exe", child.data());
      report("rank " + std::to_string(r), "cannot start " + args[0] + " (" + std::strerror(errno) + ")");
      ::_exit(127);
    }
    pids[r] = pid;
  }
  int code = 0, running = ranks;
  auto deadline = std::chrono::steady_clock::time_point::max();
  bool forwarded = false;
  while (running > 0) {
    if (g_stop_signal != 0 && !forwarded) {  // the launcher was asked to stop: so are the ranks
      forwarded = true;
      report("decouple-train",
             std::string("stopped by signal ") + std::to_string(g_stop_signal) + " (" + strsignal(g_stop_signal) + "); stopping the ranks");
      for (pid_t p : pids)
        if (p > 0) ::kill(p, g_stop_signal);
      deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      code = 128 + g_stop_signal;
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, deadline == std::chrono::steady_clock::time_point::max() ? 0 : WNOHANG);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (pid == 0) {  // stopping the others: wait, and after the grace period force them
      if (std::chrono::steady_clock::now() > deadline)
        for (pid_t p : pids)
          if (p > 0) ::kill(p, SIGKILL);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    int rank = -1;
    for (int r = 0; r < ranks; ++r)
      if (pids[r] == pid) rank = r;
    if (rank < 0) continue;
    pids[rank] = -1;
    --running;
    const bool failed = !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    if (failed && code == 0) {
      code = WIFEXITED(status) && WEXITSTATUS(status) != 0 ? WEXITSTATUS(status) : 1;
      if (running > 0) {
        report("decouple-train", "rank " + std::to_string(rank) + " " + how_it_ended(status) + "; stopping the other ranks");
        for (pid_t p : pids)
          if (p > 0) ::kill(p, SIGTERM);
        deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      } else {
        report("decouple-train", "rank " + std::to_string(rank) + " " + how_it_ended(status));
      }
    }
  }
  return code;
}

}  // namespace decouple::train
