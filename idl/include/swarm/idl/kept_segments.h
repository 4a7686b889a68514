#pragma once
// A work-around for a bug of Fast DDS 2.9's shared-memory transport (fixed upstream in
// eProsima/Fast-DDS#3759, released in 2.10.2 and 2.11.1, never in 2.9, which Debian 12 ships).
//
// A participant writes its samples into its own segment, /dev/shm/fastrtps_<16 hex digits>,
// and pushes a descriptor of each into the receiver's port. Deleting the participant removes
// the segment's name. A receiver that pops a descriptor of a segment it has never opened and
// can no longer open retries that descriptor forever: the listener thread spins on failing
// shm_open() calls (thousands a second), and that port of the receiver hears nobody again.
// In 300-agent joins agents that heard nothing from a busy world replaced their participant,
// and the world's discovery port went deaf this way (strace: one vanished segment opened
// 3 000 times a second by one world thread; its stack: the shared-memory listener).
//
// So a process deleting a participant keeps the names of that participant's segments: it
// hard-links them first and, after the deletion, puts back the names it removed and holds their
// lock files until it exits. A reader then opens the segment, finds the buffer void and goes
// on. Once the process is gone, `fastdds shm clean` removes them like any dead process's
// segments.

#include <string>
#include <vector>

namespace swarm::idl {

/// The names ("fastrtps_<16 hex digits>") of the shared-memory segments this process owns:
/// those whose lock file ("<name>_el" in /dev/shm) it holds. `shm_dir` is for tests.
std::vector<std::string> own_shared_memory_segments(const std::string& shm_dir = "/dev/shm");

/// Removes the hard links a SegmentKeeper made ("swarmsim_kept_*") that no process holds any
/// more: a process killed while deleting a participant leaves them, each with a whole segment
/// of memory, and `fastdds shm clean` does not know them. The number of files removed.
int remove_stale_kept_segments(const std::string& shm_dir = "/dev/shm");

/// Keeps the names of `segments` in `shm_dir` across the deletion of the participant that owns
/// them (see above): construct it just before the deletion, destroy it just after.
class SegmentKeeper {
 public:
  explicit SegmentKeeper(std::vector<std::string> segments, std::string shm_dir = "/dev/shm");
  ~SegmentKeeper();
  SegmentKeeper(const SegmentKeeper&) = delete;
  SegmentKeeper& operator=(const SegmentKeeper&) = delete;

  /// How many segment names this process has put back so far.
  static int restored();

 private:
  std::vector<std::string> segments_;
  std::string dir_;
};

}  // namespace swarm::idl
