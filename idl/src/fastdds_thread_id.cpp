// Debian's Fast DDS 2.9 is built without NDEBUG, so WriterProxy checks on every sequence
// number it marks (received, irrelevant, missing) that the calling thread owns its mutex,
// asking the kernel for the thread id each time: one gettid() system call per sequence number.
// A discovery-server client marks every sequence number a GAP covers, and the server's builtin
// writers send each client GAPs over the discovery data of every other client, again and again
// while hundreds join: perf showed agents spending most of their time in these system calls
// during a 300-agent join. This definition takes the place of the library's by symbol
// interposition (the library calls it through its PLT): the same thread id, read from the
// kernel once per thread. Compiled into each executable that links swarm::idl; if a build of
// Fast DDS has no such check, nothing calls it.
#include <sys/syscall.h>
#include <unistd.h>

// eprosima::fastrtps::rtps::WriterProxy::get_thread_id() const: a member function whose only
// argument is `this`, returning the id as an int (the header that declares it is not installed).
extern "C" __attribute__((visibility("default"), used)) int swarm_fastdds_thread_id(const void*) __asm__(
    "_ZNK8eprosima8fastrtps4rtps11WriterProxy13get_thread_idEv");

extern "C" int swarm_fastdds_thread_id(const void*) {
  thread_local const int tid = static_cast<int>(::syscall(SYS_gettid));
  return tid;
}
