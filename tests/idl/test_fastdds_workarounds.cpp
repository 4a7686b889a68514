// The two work-arounds for Debian's Fast DDS 2.9 in swarm::idl: the kept shared-memory segment
// names (kept_segments.h) and the cached thread id (fastdds_thread_id.cpp).
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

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

}  // namespace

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

TEST_CASE("Fast DDS's WriterProxy thread-id check binds to the cached thread id in every executable") {
  // Asks the dynamic linker which definition libfastrtps's own call binds to.
  for (const std::string exe : {"robot_agent", "world_server", "comm_bridge"}) {
    const std::string cmd = "LD_BIND_NOW=1 LD_DEBUG=bindings " + std::string(SWARM_BIN_DIR) + "/" +
                            exe + " --help 2>&1 >/dev/null | grep WriterProxy13get_thread_id";
    FILE* out = ::popen(cmd.c_str(), "r");
    REQUIRE(out != nullptr);
    std::string text;
    char buf[512];
    while (std::fgets(buf, sizeof buf, out)) text += buf;
    ::pclose(out);
    INFO(exe << ": " << text);
    CHECK(text.find("libfastrtps") != std::string::npos);
    CHECK(text.find("to " + std::string(SWARM_BIN_DIR) + "/" + exe) != std::string::npos);
  }
}
