// Link sessions: which firmware a gateway serves, which gateway a firmware stays with
// (swarm/firmware/link_session.h).

#include "swarm/firmware/link_session.h"

#include <cstdio>

#include "swarm/robot/session_id.h"

namespace swarm::wire {

std::uint64_t random_nonce() {
  std::uint64_t n = 0;
  while (n == 0) n = new_session_id();
  return n;
}

GatewaySession::HelloKind GatewaySession::classify(const Hello& h, Clock::time_point now) const {
  // Bound to another gateway session: whatever else holds, it is not this link's firmware.
  if (h.link_nonce != 0 && h.link_nonce != nonce_) return HelloKind::kStale;
  if (serving_ && h.firmware_session == firmware_session_) return HelloKind::kAgain;
  if (serving_ && !silent(now)) return HelloKind::kSecond;
  return HelloKind::kNew;
}

void GatewaySession::serve(const Hello& h, Clock::time_point now) {
  serving_ = true;
  firmware_session_ = h.firmware_session;
  heard_ = now;
}

Hello GatewaySession::answer(const Hello& h, std::uint32_t id, const std::string& kind,
                             const std::string& controller, std::uint64_t params_hash) const {
  return Hello{id, kind, controller, params_hash, h.firmware_session, nonce_};
}

std::string FirmwareSession::on_gateway_hello(const Hello& h) {
  if (link_nonce_ == 0) {
    if (h.firmware_session == session_) link_nonce_ = h.link_nonce;  // its first answer
    return {};
  }
  if (h.link_nonce == link_nonce_) return {};
  char text[200];
  std::snprintf(text, sizeof text,
                "the link now leads to another gateway session (link nonce %016llx; this "
                "firmware's gateway was %016llx)",
                static_cast<unsigned long long>(h.link_nonce),
                static_cast<unsigned long long>(link_nonce_));
  return text;
}

}  // namespace swarm::wire
