#pragma once
// `swarm view RUN_DIR` and `swarm view --live --domain D`: a local web page that replays a
// recorded run or follows a distributed one, served with cpp-httplib, frames streamed to the
// page by server-sent events.

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "swarm/view/recording.h"

namespace swarm::view {

/// Where the page's files are (tools/view/web): $SWARM_VIEW_WEB, else the source tree's.
std::string web_dir();

/// Streams (/api/stream) served at once, in all and to one client address: each holds one of
/// the server's workers while it lasts; past these a stream is answered 503 with the reason.
inline constexpr std::size_t kMaxStreams = 8;
inline constexpr std::size_t kMaxStreamsPerClient = 4;
/// Workers no stream can take, for the page's files and the API (/api/info, /api/frame ...).
inline constexpr std::size_t kApiWorkers = 2;

/// The HTTP side of the viewer over one FrameSource: the page's files from `web_dir` at /, and
/// /api/info, /api/frame?tick=T&number=K, /api/timeseries?from=ROW, /api/stream?from=T&speed=S
/// &number=K (server-sent events: `frame`, `info`, `metrics`, `end`). A query value that is
/// not a whole number (tick, from, number >= -1) or a positive number (speed) is answered 400
/// with {"error": what is wrong}.
class ViewServer {
 public:
  /// Binds `host`:`port` (0: a free port); throws std::runtime_error when it cannot.
  /// `status`: a line for the page on what a live source waits for (may be empty).
  ViewServer(const FrameSource& source, const std::string& web_dir, const std::string& host,
             int port, std::function<std::string()> status = {});
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;
  /// The port bound.
  int port() const;
  /// Serves until stop() (from another thread or a signal handler's watcher).
  void serve();
  /// Ends serve() and every open stream.
  void stop();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

/// Registers `swarm view` on `app`; run() executes it when it was chosen.
class ViewCommand {
 public:
  /// Adds the subcommand and its options to `app`.
  void add_to(CLI::App& app);
  /// The exit code when `view` was parsed, else nothing.
  std::optional<int> run();

 private:
  CLI::App* command_ = nullptr;
  std::string run_dir_;
  bool live_ = false;
  int domain_ = -1;
  std::string discovery_;
  std::string host_ = "127.0.0.1";
  int port_ = 0;
  std::size_t buffer_ticks_ = 3000;
};

}  // namespace swarm::view
