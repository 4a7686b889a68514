#pragma once
// Locks of shared-memory mutexes whose holder died (idl/src/fastdds_dead_owner_lock.cpp: why
// Fast DDS 2.9 needs it, and how it is interposed). DDS-free, so its rule is unit-tested.
//
// Assumes what a run on one host gives: every process that maps a segment of the mutex is in
// this PID namespace (a holder that /proc does not show is dead).

#include <pthread.h>

namespace swarm::idl {

/// Whether kernel thread `tid` of this PID namespace still runs (a zombie's does not); true for
/// tid <= 0 and when /proc cannot say.
bool thread_exists(int tid);

/// The thread id of the holder of `m` if `m` is a process-shared, non-recursive, non-robust,
/// non-priority mutex (the kind of Fast DDS's port mutexes) that is held by a thread which no
/// longer exists; else 0.
int dead_holder(const pthread_mutex_t* m);

/// How long a lock of such a mutex waits before it asks whether the holder lives, ms: a live
/// holder's critical section lasts microseconds.
inline constexpr long kDeadHolderGraceMs = 20;

/// Called with the mutex and the dead holder's thread id when a lock took over from it.
using DeadHolderTaken = void (*)(const pthread_mutex_t*, int);

/// pthread_mutex_timedlock() of `m` until `abstime` (CLOCK_REALTIME) through `libc_timedlock`,
/// except that for a mutex dead_holder() names, the calling thread takes the lock over from
/// the dead holder (0, and `taken` is told) instead of failing at `abstime`. Other mutexes:
/// libc's.
int timed_lock_taking_over_dead_holder(pthread_mutex_t* m, const struct timespec* abstime,
                                       int (*libc_timedlock)(pthread_mutex_t*,
                                                             const struct timespec*),
                                       DeadHolderTaken taken = nullptr);

}  // namespace swarm::idl
