#pragma once
// Who is on a firmware link (docs/firmware.md, "Link sessions"): a gateway serves one firmware
// at a time, and a firmware stays with the gateway session that first answered it. A firmware
// left behind by a killed gateway (its pty path reused, a UDP port taken over) can then never
// take part in another gateway's run. Plain C++ (no DDS): the firmware build links it.

#include <chrono>
#include <cstdint>
#include <string>

#include "swarm/firmware/wire.h"

namespace swarm::wire {

/// A firmware not heard this long (no hello, ready or command) is taken for gone.
inline constexpr std::chrono::seconds kFirmwareSilence{3};

/// A random, non-zero 64-bit number: a gateway's link nonce, a firmware's session.
std::uint64_t random_nonce();

/// The gateway's side of a link: its nonce (one per gateway process) and the firmware it serves.
class GatewaySession {
 public:
  using Clock = std::chrono::steady_clock;

  /// What a hello is to the gateway.
  enum class HelloKind {
    kNew,        ///< no firmware served (or the served one fell silent): serve it if it fits the run
    kAgain,      ///< the served firmware's hello again (its answer may have been lost)
    kStale,      ///< a firmware answered by another gateway session: tell it (it gives up)
    kSecond,     ///< another firmware while the served one is still heard: refused, logged
  };

  /// `nonce`: non-zero (random_nonce()).
  explicit GatewaySession(std::uint64_t nonce) : nonce_(nonce) {}
  std::uint64_t nonce() const { return nonce_; }

  /// What hello `h`, heard at `now`, is.
  HelloKind classify(const Hello& h, Clock::time_point now) const;
  /// Serves the firmware of hello `h` from `now` on (after classify() said kNew).
  void serve(const Hello& h, Clock::time_point now);
  /// The served firmware was heard at `now` (its hello, ready or command).
  void heard(Clock::time_point now) { heard_ = now; }
  /// The served firmware left (its pty end closed, or it fell silent): none is served.
  void gone() { serving_ = false; }

  bool serving() const { return serving_; }
  /// The served firmware's session (0 if none).
  std::uint64_t firmware_session() const { return serving_ ? firmware_session_ : 0; }
  /// The served firmware has not been heard for kFirmwareSilence.
  bool silent(Clock::time_point now) const { return serving_ && now - heard_ > kFirmwareSilence; }
  /// The answer to hello `h` (its firmware session, this gateway's nonce) as the gateway that
  /// serves robot `id` of `kind` with `controller` and `params_hash`.
  Hello answer(const Hello& h, std::uint32_t id, const std::string& kind,
               const std::string& controller, std::uint64_t params_hash) const;

 private:
  std::uint64_t nonce_;
  bool serving_ = false;
  std::uint64_t firmware_session_ = 0;
  Clock::time_point heard_{};
};

/// The firmware's side: its session and the gateway session it is bound to.
class FirmwareSession {
 public:
  /// `session`: non-zero (random_nonce()).
  explicit FirmwareSession(std::uint64_t session) : session_(session) {}
  std::uint64_t session() const { return session_; }
  /// The gateway's nonce this firmware is bound to (0 until a gateway answered it).
  std::uint64_t link_nonce() const { return link_nonce_; }
  /// A gateway's hello: binds this firmware to the first that answers it. Empty if the link
  /// still leads to that gateway session; else why not (the firmware gives up at once): an
  /// answer from another gateway session, to this firmware or to another one.
  std::string on_gateway_hello(const Hello& h);

 private:
  std::uint64_t session_;
  std::uint64_t link_nonce_ = 0;
};

}  // namespace swarm::wire
