// The rule of fastdds_dead_owner_lock.cpp (why Fast DDS 2.9 needs it is there).
#include "swarm/idl/dead_owner_lock.h"

#include <errno.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>

namespace {

// glibc's mutex kind (nptl/pthreadP.h): the type in the low bits, then flags. Robust and priority
// mutexes report or track their owner themselves, and a recursive one counts its holds: only
// plain (normal, error-checking, adaptive) process-shared mutexes are watched.
constexpr int kTypeMask = 3, kRecursive = 1;
constexpr int kProcessShared = 128, kRobust = 16, kPriorityInherit = 32, kPriorityProtect = 64;

bool watched(const pthread_mutex_t* m) {
  const int kind = __atomic_load_n(&m->__data.__kind, __ATOMIC_RELAXED);
  return (kind & kProcessShared) != 0 && (kind & kTypeMask) != kRecursive &&
         (kind & (kRobust | kPriorityInherit | kPriorityProtect)) == 0;
}

bool before(const timespec& a, const timespec& b) {
  return a.tv_sec < b.tv_sec || (a.tv_sec == b.tv_sec && a.tv_nsec < b.tv_nsec);
}

// The holder `dead` of busy mutex `m` is dead: makes this thread the holder. The lock word stays
// taken, so glibc's unlock by this thread releases it and wakes any waiter, as the dead holder's
// would have; of several threads that try at once, one wins (the others wait for it).
bool take_over(pthread_mutex_t* m, int dead) {
  int expected = dead;
  const int self = static_cast<int>(::syscall(SYS_gettid));
  return __atomic_compare_exchange_n(&m->__data.__owner, &expected, self, false, __ATOMIC_ACQUIRE,
                                     __ATOMIC_RELAXED);
}

}  // namespace

namespace swarm::idl {

bool thread_exists(int tid) {
  if (tid <= 0) return true;  // no owner recorded: nothing to say
  char path[64];
  std::snprintf(path, sizeof path, "/proc/%d/stat", tid);
  // /proc/TID is there for every thread of the PID namespace (listed or not), and for a zombie
  // process until it is reaped: its state then says Z (or X).
  std::FILE* f = std::fopen(path, "re");
  if (!f) return errno != ENOENT && errno != ESRCH;
  char buf[512];
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  buf[n] = '\0';
  const char* close = nullptr;
  for (const char* p = buf; *p; ++p) {
    if (*p == ')') close = p;  // the command name may itself hold ')'
  }
  if (!close || close[1] != ' ') return true;
  return close[2] != 'Z' && close[2] != 'X';
}

int dead_holder(const pthread_mutex_t* m) {
  if (!watched(m)) return 0;
  const int lock = __atomic_load_n(&m->__data.__lock, __ATOMIC_RELAXED);
  const int owner = __atomic_load_n(&m->__data.__owner, __ATOMIC_RELAXED);
  return lock != 0 && owner > 0 && !thread_exists(owner) ? owner : 0;
}

int timed_lock_taking_over_dead_holder(pthread_mutex_t* m, const struct timespec* abstime,
                                       int (*libc_timedlock)(pthread_mutex_t*,
                                                             const struct timespec*),
                                       DeadHolderTaken taken) {
  if (!watched(m)) return libc_timedlock(m, abstime);
  // Wait in slices, asking after each whether the holder still lives.
  for (;;) {
    timespec slice{};
    ::clock_gettime(CLOCK_REALTIME, &slice);
    slice.tv_nsec += kDeadHolderGraceMs * 1000000L;
    if (slice.tv_nsec >= 1000000000L) {
      slice.tv_sec += 1;
      slice.tv_nsec -= 1000000000L;
    }
    const bool last = !before(slice, *abstime);
    const int rc = libc_timedlock(m, last ? abstime : &slice);
    if (rc != ETIMEDOUT) return rc;
    if (const int dead = dead_holder(m); dead != 0 && take_over(m, dead)) {
      if (taken) taken(m, dead);
      return 0;
    }
    if (last) return ETIMEDOUT;
  }
}

}  // namespace swarm::idl
