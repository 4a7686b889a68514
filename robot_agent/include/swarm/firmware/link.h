#pragma once
// The byte carriers of the wire protocol: a serial line (a device, or a pseudo-terminal the
// gateway creates for a firmware on this machine) and UDP. Plain POSIX (no DDS): the firmware
// build links it.

#include <memory>
#include <optional>
#include <string>

#include "swarm/firmware/wire.h"

namespace swarm::wire {

/// Which end of a link this process is: the gateway (serves a pty, binds UDP) or the firmware
/// (opens the serial device, sends to the gateway's UDP address).
enum class LinkEnd { kGateway, kFirmware };

/// One end of a link: sends messages, receives valid ones, counts the rest by reason.
class Link {
 public:
  virtual ~Link() = default;
  /// Sends `message` (sequence numbers are assigned here); false when the peer is not there or
  /// the line stays full for 200 ms (the message is then lost, as on a real line).
  virtual bool send(Message message) = 0;
  /// Waits at most `timeout_ms` for the next valid message.
  virtual std::optional<Message> receive(int timeout_ms) = 0;
  /// The peer is known to be there: a serial device or UDP always; a pty while its other end is
  /// open.
  virtual bool peer_present() = 0;
  /// The link broke for good on this end (a serial device gone, the gateway's pty closed).
  virtual bool broken() const = 0;
  /// Messages dropped so far, by reason (`rejected_samples` keys).
  virtual const RejectionCounts& rejected() const = 0;
  /// The link's URI, for logs.
  virtual std::string describe() const = 0;
  /// Sends raw bytes past the encoder (fault injection in tests and `robot_firmware
  /// --fault-*`).
  virtual bool send_raw(const std::vector<std::uint8_t>& bytes) = 0;
  /// The next sequence number send() will use.
  virtual std::uint64_t next_sequence() const = 0;
  /// UDP, the gateway's end: binds the link to the sender of the last message received (the
  /// firmware whose hello it took). From then on only that address is answered and heard;
  /// datagrams from any other are dropped and counted (`wire_foreign_sender`). A stream has
  /// one peer: nothing to do.
  virtual void bind_peer() {}
  /// UDP, the gateway's end: the bound firmware is gone; the next hello may come from anywhere.
  virtual void release_peer() {}
  /// Where the peer is, for logs: UDP its address (empty while none is known); else empty.
  virtual std::string describe_peer() const { return {}; }
};

/// Opens `uri` for `end`: `serial:PATH` (a serial device or pty slave; 8N1 raw, 115200 baud
/// on a real line), `pty:PATH` (gateway only: a new pseudo-terminal, PATH made a symlink to
/// its slave for the firmware to open, removed when the link closes) or `udp:HOST:PORT`
/// (the gateway binds it, the firmware sends to it and hears only it: a datagram from any
/// other address is dropped and counted, `wire_foreign_sender`). Throws std::runtime_error
/// saying why.
std::unique_ptr<Link> open_link(const std::string& uri, LinkEnd end);

}  // namespace swarm::wire
