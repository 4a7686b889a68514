#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "swarm/idl/participant.h"
#include "swarm/view/live_run.h"
#include "swarm/view/view_command.h"

// Last: its system headers define macros that break Eigen's templates when they come first.
#include <httplib.h>

namespace swarm::view {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string web_dir() {
  if (const char* env = std::getenv("SWARM_VIEW_WEB"); env && *env) return env;
  return SWARM_VIEW_WEB_DIR;
}

namespace {

// Frames a replay stream sends at most per second: the page draws at the display's rate, so
// faster playback skips ticks instead of sending frames no one sees.
constexpr double kMaxStreamFps = 30.0;

// A query parameter the request gets wrong: answered 400 with the message.
struct BadQuery : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// `name` as a whole number from 0 (a tick, a row), or `fallback` when absent.
Tick tick_param(const httplib::Request& req, const char* name, Tick fallback) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  Tick t = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), t);
  if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size()) {
    throw BadQuery(std::string(name) + "=" + v + ": not a whole number from 0 to " +
                   std::to_string(std::numeric_limits<Tick>::max()));
  }
  return t;
}

// `number`: the index of a declared telemetry number, -1 for none (also when absent).
int number_param(const httplib::Request& req) {
  if (!req.has_param("number")) return -1;
  const std::string v = req.get_param_value("number");
  int k = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), k);
  if (v.empty() || r.ec != std::errc() || r.ptr != v.data() + v.size() || k < -1) {
    throw BadQuery("number=" + v + ": not a telemetry number's index (0, 1, ...) or -1 for none");
  }
  return k;
}

// `speed`: a positive multiple of real time, clamped to [0.01, 1000]; 1 when absent.
double speed_param(const httplib::Request& req) {
  if (!req.has_param("speed")) return 1.0;
  const std::string v = req.get_param_value("speed");
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d) || d <= 0) {
    throw BadQuery("speed=" + v + ": not a positive number (times real time, 0.01 to 1000)");
  }
  return std::clamp(d, 0.01, 1000.0);
}

void json_error(httplib::Response& res, int status, const std::string& what) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(nlohmann::json{{"error", what}}.dump(), "application/json");
}

// `handler` with its BadQuery answered 400.
httplib::Server::Handler checked(httplib::Server::Handler handler) {
  return [handler = std::move(handler)](const httplib::Request& req, httplib::Response& res) {
    try {
      handler(req, res);
    } catch (const BadQuery& e) {
      json_error(res, 400, e.what());
    }
  };
}

bool send_event(httplib::DataSink& sink, const char* event, const std::string& data) {
  std::string msg = "event: ";
  msg += event;
  msg += "\ndata: ";
  msg += data;
  msg += "\n\n";
  return sink.write(msg.data(), msg.size());
}

}  // namespace

class ViewServer::Impl {
 public:
  Impl(const FrameSource& source, const std::string& web, const std::string& host, int port,
       std::function<std::string()> status)
      : source_(source), status_(std::move(status)) {
    if (!fs::exists(fs::path(web) / "index.html")) {
      throw std::runtime_error("the viewer's page is not in " + web +
                               " (no index.html; set SWARM_VIEW_WEB to tools/view/web)");
    }
    if (!server_.set_mount_point("/", web)) throw std::runtime_error("cannot serve " + web);
    // SO_REUSEADDR only: cpp-httplib's default adds SO_REUSEPORT, with which a second viewer
    // on a --port in use binds it too and the two share its connections.
    server_.set_socket_options([](socket_t sock) {
      int yes = 1;
      ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    server_.set_file_extension_and_mimetype_mapping("js", "text/javascript");
    // Streams hold a worker each while they last: at most kMaxStreams of them, so that
    // kApiWorkers are always left for the page's files and the API; and an idle keep-alive
    // connection gives its worker back after a second instead of cpp-httplib's five.
    server_.new_task_queue = [] { return new httplib::ThreadPool(kMaxStreams + kApiWorkers); };
    server_.set_keep_alive_timeout(1);
    server_.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
      nlohmann::json j = info_json(source_);
      if (status_) j["status"] = status_();
      res.set_header("Cache-Control", "no-store");
      res.set_content(j.dump(), "application/json");
    });
    server_.Get("/api/frame", checked([this](const httplib::Request& req, httplib::Response& res) {
      const int number = number_param(req);
      const auto info = source_.info();
      const auto ticks = source_.ticks();
      if (!info || !ticks) return json_error(res, 404, "no frame yet");
      const auto f = source_.frame(tick_param(req, "tick", ticks->first));
      res.set_header("Cache-Control", "no-store");
      res.set_content(frame_json(*f, info->scenario.dt_s, number), "application/json");
    }));
    server_.Get("/api/timeseries", checked([this](const httplib::Request& req, httplib::Response& res) {
      const Tick from = tick_param(req, "from", 0);
      res.set_header("Cache-Control", "no-store");
      res.set_content(
          timeseries_json(source_.timeseries(),
                          static_cast<std::size_t>(std::min<Tick>(from, std::numeric_limits<std::size_t>::max())))
              .dump(),
          "application/json");
    }));
    server_.Get("/api/stream", checked([this](const httplib::Request& req, httplib::Response& res) {
      const Tick from = tick_param(req, "from", 0);
      const double speed = speed_param(req);
      const int number = number_param(req);
      const std::string client = req.remote_addr;
      if (const std::string full = take_stream(client); !full.empty()) {
        res.set_header("Retry-After", "5");
        return json_error(res, 503, full);
      }
      res.set_header("Cache-Control", "no-store");
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, from, speed, number](std::size_t, httplib::DataSink& sink) {
            if (source_.live()) {
              stream_live(sink, number);
            } else {
              stream_replay(sink, from, speed, number);
            }
            sink.done();
            return true;
          },
          [this, client](bool) { give_stream(client); });  // however the stream ended
    }));
    port_ = port > 0 ? (server_.bind_to_port(host, port) ? port : -1) : server_.bind_to_any_port(host);
    if (port_ <= 0) {
      throw std::runtime_error("cannot listen on " + host + ":" + std::to_string(port) +
                               (port > 0 ? " (port in use? try another --port, or leave it out "
                                           "for a free one)"
                                         : ""));
    }
  }

  // A stream's place for `client`: "" when taken, else why there is none (answered 503).
  std::string take_stream(const std::string& client) {
    const std::lock_guard<std::mutex> lock(streams_mutex_);
    if (streams_ >= kMaxStreams) {
      return "the viewer serves at most " + std::to_string(kMaxStreams) +
             " streams at once and all are open: close a page (or wait for a replay to end)";
    }
    std::size_t& mine = client_streams_[client];
    if (mine >= kMaxStreamsPerClient) {
      return "the viewer serves at most " + std::to_string(kMaxStreamsPerClient) +
             " streams at once to one address (" + client + "), and it has them all open";
    }
    ++mine;
    ++streams_;
    return "";
  }

  void give_stream(const std::string& client) {
    const std::lock_guard<std::mutex> lock(streams_mutex_);
    --streams_;
    const auto it = client_streams_.find(client);
    if (it != client_streams_.end() && --it->second == 0) client_streams_.erase(it);
  }

  // Waits `d` or until stop(); false when stopping.
  bool pause(std::chrono::duration<double> d) {
    std::unique_lock<std::mutex> lock(stop_mutex_);
    return !stop_cv_.wait_for(lock, d, [this] { return stopping_.load(); });
  }

  // Replay: the frames from `from` at `speed` times real time until the last, then `end`.
  void stream_replay(httplib::DataSink& sink, Tick from, double speed, int number) {
    const auto info = source_.info();
    const auto ticks = source_.ticks();
    if (!info || !ticks) return;
    const double dt = info->scenario.dt_s;
    const Tick start = std::clamp(from, ticks->first, ticks->second);
    const auto t0 = Clock::now();
    const auto period = std::chrono::duration<double>(std::max(1.0 / kMaxStreamFps, dt / speed));
    Tick sent = start;
    bool first = true;
    auto last_write = Clock::now();
    while (!stopping_ && sink.is_writable()) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
      const Tick t = std::min<Tick>(ticks->second, start + static_cast<Tick>(elapsed * speed / dt));
      if (first || t != sent) {
        if (!send_event(sink, "frame", frame_json(*source_.frame(t), dt, number))) return;
        sent = t;
        first = false;
        last_write = Clock::now();
      }
      if (t >= ticks->second) {
        send_event(sink, "end", "{\"tick\":" + std::to_string(t) + "}");
        return;
      }
      // A slow replay says it is alive once a second, as a live stream does: a page that went
      // away is noticed within a second and its stream's place freed.
      if (Clock::now() - last_write >= std::chrono::seconds(1)) {
        static const char kKeepAlive[] = ": keep-alive\n\n";
        if (!sink.write(kKeepAlive, sizeof kKeepAlive - 1)) return;
        last_write = Clock::now();
      }
      if (!pause(std::min<std::chrono::duration<double>>(period, std::chrono::seconds(1)))) return;
    }
  }

  // Live: the newest frame whenever a new tick is heard, the run's description when it
  // changes (a new world session), new metric rows and the status line.
  void stream_live(httplib::DataSink& sink, int number) {
    std::string last_info;
    std::optional<Tick> sent;
    std::size_t rows = 0;
    auto last_write = Clock::now();
    while (!stopping_ && sink.is_writable()) {
      nlohmann::json info = info_json(source_);
      if (status_) info["status"] = status_();
      nlohmann::json stable = info;
      stable.erase("first_tick");
      stable.erase("last_tick");
      const std::string text = stable.dump();
      if (text != last_info) {
        if (!send_event(sink, "info", info.dump())) return;
        if (!last_info.empty()) rows = 0, sent.reset();
        last_info = text;
        last_write = Clock::now();
      }
      const auto run = source_.info();
      const auto ticks = source_.ticks();
      if (run && ticks && (!sent || ticks->second != *sent)) {
        if (!send_event(sink, "frame", frame_json(*source_.frame(ticks->second), run->scenario.dt_s,
                                                   number))) {
          return;
        }
        sent = ticks->second;
        last_write = Clock::now();
        const TimeSeries series = source_.timeseries();
        if (series.rows.size() < rows) rows = 0;
        if (series.rows.size() > rows) {
          if (!send_event(sink, "metrics", timeseries_json(series, rows).dump())) return;
          rows = series.rows.size();
        }
      }
      // A comment line once a second while nothing else goes: a page that went away is
      // noticed (the write fails) and its thread freed, even before the world starts.
      if (Clock::now() - last_write > std::chrono::seconds(1)) {
        static const char kKeepAlive[] = ": keep-alive\n\n";
        if (!sink.write(kKeepAlive, sizeof kKeepAlive - 1)) return;
        last_write = Clock::now();
      }
      if (!pause(std::chrono::duration<double>(1.0 / kMaxStreamFps))) return;
    }
  }

  const FrameSource& source_;
  std::function<std::string()> status_;
  httplib::Server server_;
  int port_ = -1;
  std::atomic<bool> stopping_{false};
  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  std::mutex streams_mutex_;
  std::size_t streams_ = 0;                                 // open streams
  std::map<std::string, std::size_t> client_streams_;     // open streams by client address
};

ViewServer::ViewServer(const FrameSource& source, const std::string& web, const std::string& host,
                       int port, std::function<std::string()> status)
    : impl_(std::make_unique<Impl>(source, web, host, port, std::move(status))) {}

ViewServer::~ViewServer() { stop(); }

int ViewServer::port() const { return impl_->port_; }

void ViewServer::serve() { impl_->server_.listen_after_bind(); }

void ViewServer::stop() {
  {
    const std::lock_guard<std::mutex> lock(impl_->stop_mutex_);
    impl_->stopping_ = true;
  }
  impl_->stop_cv_.notify_all();
  impl_->server_.stop();
}

// ---- swarm view ---------------------------------------------------------------------------------

namespace {
std::atomic<bool> g_stop{false};
// The codes of every command (README.md, "Exit codes"): a run directory or recording that
// cannot be read is refused input, as `swarm export` refuses it.
constexpr int kExitBadInput = 2;
}

void ViewCommand::add_to(CLI::App& app) {
  command_ = app.add_subcommand(
      "view", "Watch a run in the browser: replay a recorded run directory, or follow a "
              "distributed run live (--live --domain D)");
  command_->add_option("run_dir", run_dir_, "Run directory recorded with --record");
  command_->add_flag("--live", live_, "Follow the distributed run on --domain as it happens");
  command_->add_option("--domain", domain_, "DDS domain of the live run (default $SWARM_DOMAIN or 0)")
      ->check(CLI::Range(0, idl::kMaxDomainId));
  command_->add_option("--discovery", discovery_,
                       "The live run's world server address host[:port] (default 127.0.0.1, "
                       "port 17400 + domain)");
  command_->add_option("--host", host_, "Address to serve the page on")->capture_default_str();
  command_->add_option("--port", port_, "Port to serve the page on (default: a free port)")
      ->check(CLI::Range(0, 65535));
  command_->add_option("--buffer", buffer_ticks_,
                       "Live: ticks kept for the page's timeline (older ones are dropped)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
}

std::optional<int> ViewCommand::run() {
  if (!command_ || !*command_) return std::nullopt;
  if (live_ == !run_dir_.empty()) {
    std::fprintf(stderr, "swarm view: give a run directory to replay, or --live to follow a "
                         "distributed run (not both)\n");
    return kExitBadInput;
  }
  std::unique_ptr<FrameSource> source;
  std::unique_ptr<LiveFrames> live_frames;
  std::unique_ptr<LiveRun> live_run;
  std::function<std::string()> status;
  int domain = 0;
  if (live_) {
    idl::DdsOptions dds;
    dds.domain_id = domain_ >= 0                  ? domain_
                    : std::getenv("SWARM_DOMAIN") ? std::atoi(std::getenv("SWARM_DOMAIN"))
                                                  : 0;
    domain = dds.domain_id;
    if (dds.domain_id < 0 || dds.domain_id > idl::kMaxDomainId) {
      std::fprintf(stderr, "swarm view: DDS domain %d is out of range 0..%d\n", dds.domain_id,
                   idl::kMaxDomainId);
      return kExitBadInput;
    }
    if (!discovery_.empty()) {
      const auto colon = discovery_.rfind(':');
      dds.discovery_host = discovery_.substr(0, colon);
      if (colon != std::string::npos) dds.discovery_port = std::atoi(discovery_.c_str() + colon + 1);
    }
    dds.lease_s = idl::kLongLeaseS;
    live_frames = std::make_unique<LiveFrames>(buffer_ticks_);
    live_run = std::make_unique<LiveRun>(dds, *live_frames);
    status = [r = live_run.get()] { return r->status(); };
  } else {
    try {
      std::fprintf(stderr, "swarm view: reading the recording in %s\n", run_dir_.c_str());
      source = open_recording(run_dir_);
    } catch (const ScenarioError& e) {  // of scenario.resolved.yaml, or of recording.mcap's swarm.run
      std::fprintf(stderr, "swarm view: %s: the run's scenario is refused:\n%s", run_dir_.c_str(), e.what());
      return kExitBadInput;
    } catch (const std::exception& e) {  // McapError, a CSV file's line, no recording
      std::fprintf(stderr, "swarm view: %s\n", e.what());
      return kExitBadInput;
    }
  }
  const FrameSource& frames = live_ ? static_cast<const FrameSource&>(*live_frames) : *source;
  ViewServer server(frames, web_dir(), host_, port_, status);
  const std::string shown = host_ == "0.0.0.0" ? "127.0.0.1" : host_;
  std::printf("swarm view: http://%s:%d/  (%s; Ctrl-C to stop)\n", shown.c_str(), server.port(),
              live_ ? ("following DDS domain " + std::to_string(domain)).c_str()
                    : run_dir_.c_str());
  std::fflush(stdout);
  signal(SIGINT, [](int) { g_stop = true; });
  signal(SIGTERM, [](int) { g_stop = true; });
  signal(SIGPIPE, SIG_IGN);
  std::atomic<bool> served{false};
  std::thread watcher([&server, &served] {
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    // cpp-httplib's stop() does nothing before serve() has started listening (a signal right
    // after the address was printed): repeated until serve() has returned.
    while (!served) {
      server.stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  server.serve();
  served = true;
  g_stop = true;
  watcher.join();
  live_run.reset();
  if (live_) {
    // With no world left on the domain (its discovery id unheld), what this process left in
    // /dev/shm is removed, as a launch does at its end; while a run goes on it is kept.
    const int fd = idl::lock_participant_id(domain, idl::kDiscoveryParticipantId);
    if (fd >= 0) {
      ::close(fd);
      idl::remove_stale_port_files(domain);
      idl::remove_unheld_lock_files(domain);
    }
  }
  return 0;
}

}  // namespace swarm::view
