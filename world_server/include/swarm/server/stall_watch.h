#pragma once
// Whether the world server's tick thread is stuck in its own work (writing samples, stepping,
// recording) rather than waiting for agents or the bridge, which a deadline bounds. The tick
// thread says what it does; a monitor thread asks, and logs what it is told. Header-only and
// free of DDS, so the rule is unit-tested on its own.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <optional>
#include <string>

namespace swarm {

/// The world's own stalls: time the tick thread spends in one step of its work, outside the
/// waits for commands and deliveries, past `limit`. Thread-safe.
class StallWatch {
 public:
  using Clock = std::chrono::steady_clock;

  /// A step of the tick thread's work that lasts longer than `limit` is a stall.
  explicit StallWatch(Clock::duration limit) : limit_(limit) {}

  /// The tick thread starts `what` (a static phrase: "writing the frames") of tick `tick` at
  /// `now`; `waiting`: a wait for other processes, bounded by a deadline, which is no stall.
  void enter(std::uint64_t tick, const char* what, bool waiting, Clock::time_point now) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (reported_) {
      resumed_ = line("resumed after", now);
      ++stalls_;
      reported_ = false;
    }
    tick_ = tick;
    what_ = what;
    waiting_ = waiting;
    since_ = now;
  }

  /// What to log at `now`, if anything: once when a step has lasted past the limit ("tick 12:
  /// the world has been stuck for 1.0 s writing the frames"), once when the thread went on after
  /// one ("tick 12: resumed after 3.4 s writing the frames").
  std::optional<std::string> check(Clock::time_point now) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (resumed_) {
      std::optional<std::string> out = std::move(resumed_);
      resumed_.reset();
      return out;
    }
    if (waiting_ || reported_ || now - since_ <= limit_) return std::nullopt;
    reported_ = true;
    return line("the world has been stuck for", now);
  }

  /// Stalls that ended so far.
  std::uint64_t stalls() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stalls_;
  }

 private:
  // Called with mutex_ held.
  std::string line(const char* verb, Clock::time_point now) const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "tick %llu: %s %.1f s %s",
                  static_cast<unsigned long long>(tick_), verb,
                  std::chrono::duration<double>(now - since_).count(), what_);
    return buf;
  }

  Clock::duration limit_;
  mutable std::mutex mutex_;
  std::uint64_t tick_ = 0;
  const char* what_ = "starting";
  bool waiting_ = true;  // nothing to watch before the first tick
  bool reported_ = false;
  std::optional<std::string> resumed_;
  std::uint64_t stalls_ = 0;
  Clock::time_point since_{};
};

}  // namespace swarm
