#pragma once
// `decouple-train --nproc N`: N training processes on this machine, one rank each, meeting on
// loopback (train/distributed.h). No LibTorch here.

namespace decouple::train {

/// Starts `ranks` copies of this program with `argv` minus its --nproc option, each with
/// WORLD_SIZE, RANK, LOCAL_WORLD_SIZE, MASTER_ADDR (127.0.0.1) and MASTER_PORT (MASTER_PORT if set,
/// else a free port) in its environment, and waits for them. When one fails (an error, a signal),
/// the others are stopped (SIGTERM, then SIGKILL after 10 s) and its failure is reported on stderr.
/// A SIGTERM, SIGINT or SIGHUP to the launcher is passed on to the ranks (the code is then
/// 128 + the signal), and a rank dies with its launcher however the launcher ends (SIGKILL too:
/// PR_SET_PDEATHSIG), so no rank trains on as an orphan. Returns the exit code: 0 when every rank
/// succeeded.
int run_local_ranks(int argc, char** argv, int ranks);

}  // namespace decouple::train
