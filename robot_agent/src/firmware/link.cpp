// Serial, pseudo-terminal and UDP carriers of the wire protocol (swarm/firmware/link.h).

#include "swarm/firmware/link.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <thread>

namespace swarm::wire {
namespace {

using Clock = std::chrono::steady_clock;

std::string errno_text() { return std::strerror(errno); }

// Raw 8N1 at 115200 baud: no echo, no line editing, no translation of any byte.
void make_raw(int fd) {
  termios t{};
  if (tcgetattr(fd, &t) != 0) return;  // not a terminal (e.g. a FIFO): nothing to set
  cfmakeraw(&t);
  cfsetispeed(&t, B115200);
  cfsetospeed(&t, B115200);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  tcsetattr(fd, TCSANOW, &t);
}

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
  return static_cast<int>(std::max<long long>(0, left.count()));
}

// Waits until `fd` is readable (true) or the deadline passed or poll failed (false); a signal
// that interrupts the wait does not end it.
bool wait_readable(int fd, Clock::time_point deadline) {
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, remaining_ms(deadline));
    if (ready > 0) return true;
    if (ready < 0 && errno != EINTR) return false;
    if (Clock::now() >= deadline) return false;
  }
}

// Writes all of `bytes` to a non-blocking descriptor within 200 ms; false otherwise.
bool write_all(int fd, const std::vector<std::uint8_t>& bytes) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(200);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) return false;
    pollfd p{fd, POLLOUT, 0};
    if (poll(&p, 1, remaining_ms(deadline)) <= 0 || (p.revents & (POLLERR | POLLHUP))) return false;
  }
  return true;
}

// A byte stream: a serial device, a pty slave (firmware) or a pty master (gateway).
class StreamLink : public Link {
 public:
  StreamLink(int fd, std::string uri, std::string symlink, int slave_fd)
      : fd_(fd), slave_fd_(slave_fd), uri_(std::move(uri)), symlink_(std::move(symlink)) {}
  ~StreamLink() override {
    if (!symlink_.empty()) std::filesystem::remove(symlink_);
    if (slave_fd_ >= 0) ::close(slave_fd_);
    ::close(fd_);
  }
  bool send(Message message) override {
    message.sequence = sequence_++;
    return send_raw(encode(message));
  }
  bool send_raw(const std::vector<std::uint8_t>& bytes) override {
    if (broken_) return false;
    return write_all(fd_, bytes);
  }
  std::optional<Message> receive(int timeout_ms) override {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      if (auto m = decoder_.next()) return m;
      if (broken_) return std::nullopt;
      if (!wait_readable(fd_, deadline)) return std::nullopt;
      std::uint8_t buffer[4096];
      const ssize_t n = ::read(fd_, buffer, sizeof buffer);
      if (n > 0) {
        decoder_.feed(buffer, static_cast<std::size_t>(n));
        present_ = true;
        continue;
      }
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      // End of file or EIO: on a pty master, nobody holds the slave open (the firmware went
      // away); on anything else the line is gone.
      if (!symlink_.empty()) {
        if (present_) decoder_.reset();  // a message cut off by the peer's death is truncated
        present_ = false;
        std::this_thread::sleep_for(std::chrono::milliseconds(std::min(50, remaining_ms(deadline))));
        if (Clock::now() >= deadline) return std::nullopt;
        continue;
      }
      decoder_.reset();
      broken_ = true;
      return std::nullopt;
    }
  }
  bool peer_present() override {
    if (symlink_.empty()) return !broken_;
    // A pty master polls POLLHUP while no process holds the slave open.
    pollfd p{fd_, POLLIN, 0};
    poll(&p, 1, 0);
    if (p.revents & POLLHUP) {
      if (present_) decoder_.reset();
      present_ = false;
    } else {
      present_ = true;
    }
    return present_;
  }
  bool broken() const override { return broken_; }
  const RejectionCounts& rejected() const override { return decoder_.rejected(); }
  std::string describe() const override { return uri_; }
  std::uint64_t next_sequence() const override { return sequence_; }

 private:
  int fd_;
  int slave_fd_;
  std::string uri_, symlink_;
  StreamDecoder decoder_;
  std::uint64_t sequence_ = 0;
  bool broken_ = false;
  bool present_ = false;
};

// The `rejected_samples` key of a datagram from an address the link is not bound to.
constexpr const char* kForeignSender = "wire_foreign_sender";

bool same_address(const sockaddr_storage& a, const sockaddr_storage& b) {
  if (a.ss_family != AF_INET || b.ss_family != AF_INET) return false;
  const auto& x = reinterpret_cast<const sockaddr_in&>(a);
  const auto& y = reinterpret_cast<const sockaddr_in&>(b);
  return x.sin_addr.s_addr == y.sin_addr.s_addr && x.sin_port == y.sin_port;
}

// UDP: the gateway binds HOST:PORT and answers the address of the last valid message until it
// binds the link to its firmware's (bind_peer); the firmware sends to HOST:PORT. A bound end
// drops and counts datagrams from anywhere else before decoding them, so that they touch
// neither the session nor its sequence numbers.
class UdpLink : public Link {
 public:
  UdpLink(int fd, std::string uri, std::optional<sockaddr_storage> peer, socklen_t peer_len)
      : fd_(fd), uri_(std::move(uri)), peer_(peer), peer_len_(peer_len) {}
  ~UdpLink() override { ::close(fd_); }
  bool send(Message message) override {
    message.sequence = sequence_++;
    return send_raw(encode(message));
  }
  bool send_raw(const std::vector<std::uint8_t>& bytes) override {
    if (!peer_) return false;
    return ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&*peer_),
                    peer_len_) == static_cast<ssize_t>(bytes.size());
  }
  std::optional<Message> receive(int timeout_ms) override {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    std::vector<std::uint8_t> buffer(kMaxMessageBytes + 1);
    for (;;) {
      if (!wait_readable(fd_, deadline)) return std::nullopt;
      sockaddr_storage from{};
      socklen_t from_len = sizeof from;
      const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), 0,
                                   reinterpret_cast<sockaddr*>(&from), &from_len);
      if (n < 0) continue;
      if (bound_ && !same_address(from, *peer_)) {
        ++rejected_[kForeignSender];
        continue;
      }
      auto m = decode_datagram(buffer.data(), static_cast<std::size_t>(n), last_sequence_, rejected_);
      if (!m) continue;
      if (!bound_) {
        peer_ = from;
        peer_len_ = from_len;
      }
      return m;
    }
  }
  bool peer_present() override { return peer_.has_value(); }
  void bind_peer() override { bound_ = peer_.has_value(); }
  void release_peer() override {
    if (!fixed_peer_) bound_ = false;
  }
  std::string describe_peer() const override {
    if (!peer_ || peer_->ss_family != AF_INET) return {};
    const auto& a = reinterpret_cast<const sockaddr_in&>(*peer_);
    char host[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &a.sin_addr, host, sizeof host);
    return std::string(host) + ":" + std::to_string(ntohs(a.sin_port));
  }
  bool broken() const override { return false; }
  const RejectionCounts& rejected() const override { return rejected_; }
  std::string describe() const override { return uri_; }
  std::uint64_t next_sequence() const override { return sequence_; }
  // The firmware's end: the gateway's address, for good.
  void fix_peer() { fixed_peer_ = bound_ = true; }

 private:
  int fd_;
  std::string uri_;
  std::optional<sockaddr_storage> peer_;
  socklen_t peer_len_;
  bool fixed_peer_ = false;
  bool bound_ = false;  // only peer_ is heard
  std::optional<std::uint64_t> last_sequence_;
  RejectionCounts rejected_;
  std::uint64_t sequence_ = 0;
};

// HOST:PORT of a udp: URI (IPv4 address, or localhost). No name lookup: a robot board has no
// resolver to speak of, and a statically linked firmware could not use glibc's anyway.
sockaddr_in resolve(const std::string& uri, const std::string& rest) {
  const auto colon = rest.rfind(':');
  if (colon == std::string::npos) throw std::runtime_error("link " + uri + ": expected udp:HOST:PORT");
  std::string host = rest.substr(0, colon);
  const std::string port = rest.substr(colon + 1);
  if (host == "localhost") host = "127.0.0.1";
  sockaddr_in a{};
  a.sin_family = AF_INET;
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || p < 0 || p > 65535) {
    throw std::runtime_error("link " + uri + ": bad port '" + port + "'");
  }
  a.sin_port = htons(static_cast<std::uint16_t>(p));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    throw std::runtime_error("link " + uri + ": '" + host + "' is not an IPv4 address (udp:HOST:PORT takes "
                             "an address, or localhost)");
  }
  return a;
}

}  // namespace

std::unique_ptr<Link> open_link(const std::string& uri, LinkEnd end) {
  const auto colon = uri.find(':');
  const std::string scheme = uri.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : uri.substr(colon + 1);
  if (rest.empty()) throw std::runtime_error("link '" + uri + "': expected serial:PATH, pty:PATH or udp:HOST:PORT");
  if (scheme == "serial") {
    const int fd = ::open(rest.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) throw std::runtime_error("link " + uri + ": cannot open " + rest + ": " + errno_text());
    make_raw(fd);
    tcflush(fd, TCIOFLUSH);  // what a previous peer left in the line is not ours
    return std::make_unique<StreamLink>(fd, uri, "", -1);
  }
  if (scheme == "pty") {
    if (end != LinkEnd::kGateway) throw std::runtime_error("link " + uri + ": pty: is the gateway's end (the firmware opens serial:PATH)");
    int master = -1, slave = -1;
    char name[256] = {};
    if (openpty(&master, &slave, name, nullptr, nullptr) != 0) {
      throw std::runtime_error("link " + uri + ": openpty failed: " + errno_text());
    }
    make_raw(slave);
    ::close(slave);  // held open by the firmware only: its absence is then seen (POLLHUP)
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    fcntl(master, F_SETFD, FD_CLOEXEC);
    std::error_code ec;
    std::filesystem::remove(rest, ec);
    std::filesystem::create_symlink(name, rest, ec);
    if (ec) {
      ::close(master);
      throw std::runtime_error("link " + uri + ": cannot link " + rest + " to " + name + ": " + ec.message());
    }
    return std::make_unique<StreamLink>(master, uri + " (" + name + ")", rest, -1);
  }
  if (scheme == "udp") {
    const sockaddr_in address = resolve(uri, rest);
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error("link " + uri + ": socket: " + errno_text());
    if (end == LinkEnd::kGateway) {
      const int yes = 1;
      setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
        const std::string why = errno_text();
        ::close(fd);
        throw std::runtime_error("link " + uri + ": cannot bind: " + why);
      }
      return std::make_unique<UdpLink>(fd, uri, std::nullopt, 0);
    }
    sockaddr_storage peer{};
    std::memcpy(&peer, &address, sizeof address);
    auto link = std::make_unique<UdpLink>(fd, uri, peer, static_cast<socklen_t>(sizeof address));
    link->fix_peer();
    return link;
  }
  throw std::runtime_error("link '" + uri + "': unknown scheme '" + scheme + "' (serial:PATH, pty:PATH or udp:HOST:PORT)");
}

}  // namespace swarm::wire
