#pragma once
// When a client of the world (an agent, the comm bridge) must start over with a new DDS
// participant. Header-only and free of DDS, so the rule is unit-tested on its own.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <optional>

namespace swarm::idl {

/// A client's view of the world sessions it hears. Fast DDS does not recover by itself when
/// the world is restarted on this host: the new discovery server re-creates its well-known
/// shared-memory port, and a participant that still holds the old one writes to it unheard; a
/// participant that outlived the old world may hear the new one without being heard. So a
/// client replaces its participant when
/// - it hears a world session other than the one its participant heard (the world was
///   restarted before the client noticed any silence);
/// - a world heard before falls silent for `silence` (it died, or this process was stopped);
/// - a replacement participant hears nothing for `silence`, then 2, 4 and at most 8 times that
///   (the new world may not be up yet, or its port was opened before it was re-created).
/// A client that has never heard a world waits for one as long as it takes.
class WorldWatch {
 public:
  using Clock = std::chrono::steady_clock;

  explicit WorldWatch(Clock::duration silence) : silence_(silence) {}

  /// A (new) participant was made at `now`.
  void connected(Clock::time_point now) {
    failed_connects_ = heard_since_connect_ || !session_ ? 0 : failed_connects_ + 1;
    heard_since_connect_ = false;
    connected_at_ = now;
  }

  /// A sample of world session `session` arrived at `now`. False if this participant heard
  /// another session before: the client must start over (and the new session is then its own).
  /// A new participant takes whatever session it hears first.
  bool heard(std::uint64_t session, Clock::time_point now) {
    if (heard_since_connect_ && *session_ != session) {
      session_ = session;
      return false;
    }
    session_ = session;
    heard_since_connect_ = true;
    last_heard_ = now;
    return true;
  }

  /// The client should start over now: the world it heard before is silent.
  bool silent(Clock::time_point now) const {
    if (!session_) return false;
    if (heard_since_connect_) return now - last_heard_ > silence_;
    return now - connected_at_ > silence_ * (1 << std::min(failed_connects_, 3));
  }

  /// The last world session heard, if any.
  std::optional<std::uint64_t> session() const { return session_; }

 private:
  Clock::duration silence_;
  std::optional<std::uint64_t> session_;
  bool heard_since_connect_ = false;
  int failed_connects_ = 0;  // replacements in a row that heard nothing
  Clock::time_point connected_at_{};
  Clock::time_point last_heard_{};
};

}  // namespace swarm::idl
