// Fast DDS 2.9's shared-memory transport guards each port (a queue in /dev/shm that every
// process on the host writes to and its owner reads from) with a boost interprocess mutex in the
// shared segment, a process-shared pthread mutex that is not robust. Fast DDS builds boost with
// BOOST_INTERPROCESS_ENABLE_TIMEOUT_WHEN_LOCKING and a 1000 ms limit, so every lock is a
// pthread_mutex_timedlock() that throws "Interprocess mutex timeout when locking. Possible
// deadlock: owner died without unlocking?" after 1 s. A process killed while it holds such a
// mutex (an agent whose listener thread was inside the port's wait or a writer inside a push)
// leaves it locked for good, and then every write to that port waits the full second before
// failing, in the writing thread: the world server's tick thread writes the frames, the status
// and the join replies itself. With 10 or 20 agents killed at once, some died holding a port
// mutex: the world's tick thread then waited 1 s per write to that port, holding the writer's
// own mutex, on which the world's shared-memory listener thread (an ACKNACK for that writer) and
// its event thread waited in turn; other processes' Fast DDS took the frozen listener's ports
// for dead and re-created them, and the world heard nobody: 5-8 s without a tick, live agents
// that took the world for dead, every robot lost (docs/faults.md has the evidence: backtraces,
// logs and timings).
//
// This definition takes the place of libc's for the whole process by symbol interposition
// (libfastrtps calls it through its PLT; checked by a test with LD_DEBUG=bindings): a lock that
// has waited 20 ms for a process-shared, non-robust mutex whose holder thread no longer exists
// takes the lock over from the dead holder and goes on, as if the holder had let go. Failing
// faster instead would not do: a dead agent that held one of the world's own ports (the commands
// every agent writes to it, the discovery server's port) leaves it locked for good, and Fast
// DDS's recovery, re-creating a port it finds broken, leaves the world's listener on the old
// one, hearing nobody (seen: 30 robots lost in a run where no frame was stalled). What the lock
// guards in a port (a ring buffer moved by atomic operations, a waiter count, a listener's
// liveness counter) stays usable when a holder dies in the middle. Every other lock, and every
// lock whose holder lives, is libc's. Upstream: no release we know of fixes it; later ones
// (SharedSegmentBase in src/cpp/utils/shared_memory/SharedMemSegment.hpp) still use a plain
// interprocess_mutex, and Debian 12 ships 2.9.1. Compiled into each executable that links
// swarm::idl.
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <spdlog/spdlog.h>
#include <time.h>

#include "swarm/idl/dead_owner_lock.h"

namespace {

using TimedLock = int (*)(pthread_mutex_t*, const struct timespec*);

TimedLock libc_timedlock() {
  static const TimedLock f =
      reinterpret_cast<TimedLock>(::dlsym(RTLD_NEXT, "pthread_mutex_timedlock"));
  return f;
}

}  // namespace

extern "C" __attribute__((visibility("default"), used)) int pthread_mutex_timedlock(
    pthread_mutex_t* m, const struct timespec* abstime) {
  return swarm::idl::timed_lock_taking_over_dead_holder(
      m, abstime, libc_timedlock(), [](const pthread_mutex_t* mutex, int dead) {
        spdlog::warn("took over a shared-memory lock ({}) that thread {} of a dead process held",
                     static_cast<const void*>(mutex), dead);
      });
}
