// The work-arounds for Debian's Fast DDS 2.9 in swarm::idl: the kept shared-memory segment
// names (kept_segments.h), the cached thread id (fastdds_thread_id.cpp) and the take-over of a
// shared-memory lock whose holder died (fastdds_dead_owner_lock.cpp).
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "swarm/idl/dead_owner_lock.h"
#include "swarm/idl/kept_segments.h"

namespace {

struct TempDir {
  std::string path;
  TempDir() {
    char name[] = "/tmp/swarm_kept_XXXXXX";
    path = ::mkdtemp(name);
  }
  ~TempDir() { std::system(("rm -rf " + path).c_str()); }
  std::string file(const std::string& name) const { return path + "/" + name; }
};

bool exists(const std::string& path) { return ::access(path.c_str(), F_OK) == 0; }

// Whether a lock file is locked by someone (flock locks belong to an open file description:
// a second open of the file in this process conflicts too).
bool locked(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  const bool taken = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return taken;
}

// A segment as Fast DDS makes one: the segment file and its lock file, locked while it lives.
struct FakeSegment {
  std::string name, segment, lock;
  int fd = -1;
  FakeSegment(const TempDir& dir, const std::string& n)
      : name(n), segment(dir.file(n)), lock(dir.file(n + "_el")) {
    std::ofstream(segment) << "samples of " << n;
    fd = ::open(lock.c_str(), O_CREAT | O_RDWR, 0666);
    ::flock(fd, LOCK_EX | LOCK_NB);
  }
  // What deleting its participant does: the names go, the lock is dropped.
  void remove() {
    ::unlink(segment.c_str());
    ::unlink(lock.c_str());
    ::close(fd);
    fd = -1;
  }
  ~FakeSegment() {
    if (fd >= 0) ::close(fd);
  }
};

// A process-shared mutex in shared memory, as Fast DDS keeps one in each port, and a child
// process that locks it and then waits to be killed.
struct SharedMutex {
  pthread_mutex_t* mutex = nullptr;
  pid_t holder = -1;
  SharedMutex() {
    void* p = ::mmap(nullptr, sizeof(pthread_mutex_t), PROT_READ | PROT_WRITE,
                     MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    REQUIRE(p != MAP_FAILED);
    mutex = static_cast<pthread_mutex_t*>(p);
    pthread_mutexattr_t attr;
    ::pthread_mutexattr_init(&attr);
    ::pthread_mutexattr_setpshared(&attr, PTHREAD_PROCESS_SHARED);
    ::pthread_mutex_init(mutex, &attr);
    ::pthread_mutexattr_destroy(&attr);
  }
  // Starts the child holding the lock; returns once it holds it.
  void hold_in_child() {
    int ready[2];
    REQUIRE(::pipe(ready) == 0);
    holder = ::fork();
    REQUIRE(holder >= 0);
    if (holder == 0) {
      ::pthread_mutex_lock(mutex);
      const char c = 1;
      if (::write(ready[1], &c, 1) != 1) ::_exit(1);
      for (;;) ::pause();
    }
    char c = 0;
    REQUIRE(::read(ready[0], &c, 1) == 1);
    ::close(ready[0]);
    ::close(ready[1]);
  }
  ~SharedMutex() {
    if (holder > 0) {
      ::kill(holder, SIGKILL);
      ::waitpid(holder, nullptr, 0);
    }
    ::munmap(mutex, sizeof(pthread_mutex_t));
  }
};

timespec in_seconds(double s) {
  timespec t{};
  ::clock_gettime(CLOCK_REALTIME, &t);
  const long long ns = t.tv_nsec + static_cast<long long>(s * 1e9);
  t.tv_sec += ns / 1000000000LL;
  t.tv_nsec = ns % 1000000000LL;
  return t;
}

/// The dynamic linker's binding lines of `exe` (in SWARM_BIN_DIR) that match the grep `filter`,
/// with every symbol bound at start-up (LD_BIND_NOW) and `--help` as the run.
std::string bindings(const std::string& exe, const std::string& filter) {
  const std::string cmd = "LD_BIND_NOW=1 LD_DEBUG=bindings " + std::string(SWARM_BIN_DIR) + "/" +
                          exe + " --help 2>&1 >/dev/null | " + filter;
  FILE* out = ::popen(cmd.c_str(), "r");
  REQUIRE(out != nullptr);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, out)) text += buf;
  ::pclose(out);
  return text;
}

}  // namespace

TEST_CASE("a lock of a shared-memory mutex whose holder was killed is taken over, not waited on") {
  SharedMutex m;
  m.hold_in_child();
  CHECK(swarm::idl::dead_holder(m.mutex) == 0);  // the holder lives
  ::kill(m.holder, SIGKILL);
  // A zombie (not reaped yet) is dead too; a reaped process has no /proc entry at all.
  siginfo_t info{};
  REQUIRE(::waitid(P_PID, static_cast<id_t>(m.holder), &info, WEXITED | WNOWAIT) == 0);
  CHECK_FALSE(swarm::idl::thread_exists(m.holder));
  CHECK(swarm::idl::dead_holder(m.mutex) == m.holder);
  // What Fast DDS does (boost's interprocess_mutex with its lock timeout), with an hour to
  // wait: without the take-over this waits the hour (libc's lock never returns early).
  const timespec hour = in_seconds(3600);
  REQUIRE(::pthread_mutex_timedlock(m.mutex, &hour) == 0);
  CHECK(swarm::idl::dead_holder(m.mutex) == 0);  // this thread holds it now
  REQUIRE(::pthread_mutex_unlock(m.mutex) == 0);
  // ... and it works as a mutex again.
  REQUIRE(::pthread_mutex_trylock(m.mutex) == 0);
  REQUIRE(::pthread_mutex_unlock(m.mutex) == 0);
  ::waitpid(m.holder, nullptr, 0);
  CHECK_FALSE(swarm::idl::thread_exists(m.holder));
  m.holder = -1;
}

TEST_CASE("a lock of a shared-memory mutex whose holder lives waits for it, and is never taken over") {
  SharedMutex m;
  m.hold_in_child();
  CHECK(swarm::idl::thread_exists(m.holder));
  const timespec soon = in_seconds(0.2);
  CHECK(::pthread_mutex_timedlock(m.mutex, &soon) == ETIMEDOUT);
  // A process-private mutex is libc's alone.
  pthread_mutex_t own = PTHREAD_MUTEX_INITIALIZER;
  CHECK(swarm::idl::dead_holder(&own) == 0);
  const timespec later = in_seconds(1);
  REQUIRE(::pthread_mutex_timedlock(&own, &later) == 0);
  ::pthread_mutex_unlock(&own);
}

TEST_CASE("own_shared_memory_segments finds the segments whose lock this process holds") {
  TempDir dir;
  FakeSegment mine(dir, "fastrtps_0123456789abcdef");
  std::ofstream(dir.file("fastrtps_fedcba9876543210")) << "another process's segment";
  std::ofstream(dir.file("fastrtps_fedcba9876543210_el"));  // not locked by us
  std::ofstream(dir.file("fastrtps_port17455"));
  const int port_lock = ::open(dir.file("fastrtps_port17455_el").c_str(), O_CREAT | O_RDWR, 0666);
  ::flock(port_lock, LOCK_EX | LOCK_NB);  // ports are not segments
  const auto segments = swarm::idl::own_shared_memory_segments(dir.path);
  ::close(port_lock);
  REQUIRE(segments == std::vector<std::string>{"fastrtps_0123456789abcdef"});
}

TEST_CASE("SegmentKeeper puts back the names a participant's deletion removed and holds them") {
  TempDir dir;
  FakeSegment deleted(dir, "fastrtps_00000000000000aa");
  FakeSegment living(dir, "fastrtps_00000000000000bb");
  const int before = swarm::idl::SegmentKeeper::restored();
  {
    const swarm::idl::SegmentKeeper keep({deleted.name, living.name}, dir.path);
    deleted.remove();
  }
  // The deleted participant's segment is back, with its content, and locked by this process,
  // so that `fastdds shm clean` leaves it alone while this process lives.
  REQUIRE(exists(deleted.segment));
  std::ifstream in(deleted.segment);
  std::string content;
  std::getline(in, content);
  CHECK(content == "samples of fastrtps_00000000000000aa");
  CHECK(locked(deleted.lock));
  CHECK(swarm::idl::SegmentKeeper::restored() == before + 1);
  // The living one is untouched, and nothing else is left in the directory.
  CHECK(exists(living.segment));
  int files = 0;
  for (const char* name : {"fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el",
                           "fastrtps_00000000000000bb", "fastrtps_00000000000000bb_el"}) {
    files += exists(dir.file(name));
  }
  CHECK(files == 4);
  CHECK(std::system(("test $(ls " + dir.path + " | wc -l) -eq 4").c_str()) == 0);
}

TEST_CASE("stale kept segment names are removed, held ones are left") {
  TempDir dir;
  // What a process killed while deleting a participant leaves: the two hard links, unlocked.
  std::ofstream(dir.file("swarmsim_kept_fastrtps_00000000000000cc")) << "segment";
  std::ofstream(dir.file("swarmsim_kept_fastrtps_00000000000000cc_el"));
  // A deletion in progress: the kept lock file is the live segment's, still locked.
  FakeSegment live(dir, "fastrtps_00000000000000dd");
  REQUIRE(::link(live.segment.c_str(), dir.file("swarmsim_kept_fastrtps_00000000000000dd").c_str()) == 0);
  REQUIRE(::link(live.lock.c_str(), dir.file("swarmsim_kept_fastrtps_00000000000000dd_el").c_str()) == 0);
  // A process killed between its two links leaves the segment's alone.
  std::ofstream(dir.file("swarmsim_kept_fastrtps_00000000000000ee")) << "segment";
  CHECK(swarm::idl::remove_stale_kept_segments(dir.path) == 3);
  CHECK_FALSE(exists(dir.file("swarmsim_kept_fastrtps_00000000000000ee")));
  CHECK_FALSE(exists(dir.file("swarmsim_kept_fastrtps_00000000000000cc")));
  CHECK_FALSE(exists(dir.file("swarmsim_kept_fastrtps_00000000000000cc_el")));
  CHECK(exists(dir.file("swarmsim_kept_fastrtps_00000000000000dd")));
  CHECK(exists(dir.file("swarmsim_kept_fastrtps_00000000000000dd_el")));
  CHECK(swarm::idl::remove_stale_kept_segments(dir.path) == 0);
}

TEST_CASE("Fast DDS's shared-memory lock binds to the dead-holder take-over in every executable") {
  for (const std::string exe : {"robot_agent", "world_server", "comm_bridge"}) {
    const std::string text = bindings(exe, "grep libfastrtps | grep \"pthread_mutex_timedlock'\"");
    INFO(exe << ": " << text);
    CHECK(text.find("to " + std::string(SWARM_BIN_DIR) + "/" + exe) != std::string::npos);
  }
}

TEST_CASE("Fast DDS's WriterProxy thread-id check binds to the cached thread id in every executable") {
  // Asks the dynamic linker which definition libfastrtps's own call binds to.
  for (const std::string exe : {"robot_agent", "world_server", "comm_bridge"}) {
    const std::string text = bindings(exe, "grep WriterProxy13get_thread_id");
    INFO(exe << ": " << text);
    CHECK(text.find("libfastrtps") != std::string::npos);
    CHECK(text.find("to " + std::string(SWARM_BIN_DIR) + "/" + exe) != std::string::npos);
  }
}
