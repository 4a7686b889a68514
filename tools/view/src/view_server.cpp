#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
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

Tick tick_param(const httplib::Request& req, const char* name, Tick fallback) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  const unsigned long long t = std::strtoull(v.c_str(), &end, 10);
  return end && *end == '\0' && !v.empty() ? static_cast<Tick>(t) : fallback;
}

double number_param(const httplib::Request& req, const char* name, double fallback) {
  if (!req.has_param(name)) return fallback;
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  return end && *end == '\0' && !v.empty() && std::isfinite(d) ? d : fallback;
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
    server_.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
      nlohmann::json j = info_json(source_);
      if (status_) j["status"] = status_();
      res.set_header("Cache-Control", "no-store");
      res.set_content(j.dump(), "application/json");
    });
    server_.Get("/api/frame", [this](const httplib::Request& req, httplib::Response& res) {
      const auto info = source_.info();
      const auto ticks = source_.ticks();
      if (!info || !ticks) {
        res.status = 404;
        res.set_content("{\"error\":\"no frame yet\"}", "application/json");
        return;
      }
      const auto f = source_.frame(tick_param(req, "tick", ticks->first));
      res.set_header("Cache-Control", "no-store");
      res.set_content(frame_json(*f, info->scenario.dt_s,
                                 static_cast<int>(number_param(req, "number", -1))),
                      "application/json");
    });
    server_.Get("/api/timeseries", [this](const httplib::Request& req, httplib::Response& res) {
      res.set_header("Cache-Control", "no-store");
      res.set_content(
          timeseries_json(source_.timeseries(), static_cast<std::size_t>(tick_param(req, "from", 0)))
              .dump(),
          "application/json");
    });
    server_.Get("/api/stream", [this](const httplib::Request& req, httplib::Response& res) {
      const Tick from = tick_param(req, "from", 0);
      const double speed = std::clamp(number_param(req, "speed", 1.0), 0.01, 1000.0);
      const int number = static_cast<int>(number_param(req, "number", -1));
      res.set_header("Cache-Control", "no-store");
      res.set_chunked_content_provider(
          "text/event-stream", [this, from, speed, number](std::size_t, httplib::DataSink& sink) {
            if (source_.live()) {
              stream_live(sink, number);
            } else {
              stream_replay(sink, from, speed, number);
            }
            sink.done();
            return true;
          });
    });
    port_ = port > 0 ? (server_.bind_to_port(host, port) ? port : -1) : server_.bind_to_any_port(host);
    if (port_ <= 0) {
      throw std::runtime_error("cannot listen on " + host + ":" + std::to_string(port) +
                               (port > 0 ? " (port in use? try another --port, or leave it out "
                                           "for a free one)"
                                         : ""));
    }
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
    while (!stopping_ && sink.is_writable()) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
      const Tick t = std::min<Tick>(ticks->second, start + static_cast<Tick>(elapsed * speed / dt));
      if (first || t != sent) {
        if (!send_event(sink, "frame", frame_json(*source_.frame(t), dt, number))) return;
        sent = t;
        first = false;
      }
      if (t >= ticks->second) {
        send_event(sink, "end", "{\"tick\":" + std::to_string(t) + "}");
        return;
      }
      std::this_thread::sleep_for(period);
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
      std::this_thread::sleep_for(std::chrono::duration<double>(1.0 / kMaxStreamFps));
    }
  }

  const FrameSource& source_;
  std::function<std::string()> status_;
  httplib::Server server_;
  int port_ = -1;
  std::atomic<bool> stopping_{false};
};

ViewServer::ViewServer(const FrameSource& source, const std::string& web, const std::string& host,
                       int port, std::function<std::string()> status)
    : impl_(std::make_unique<Impl>(source, web, host, port, std::move(status))) {}

ViewServer::~ViewServer() { stop(); }

int ViewServer::port() const { return impl_->port_; }

void ViewServer::serve() { impl_->server_.listen_after_bind(); }

void ViewServer::stop() {
  impl_->stopping_ = true;
  impl_->server_.stop();
}

// ---- swarm view ---------------------------------------------------------------------------------

namespace {
std::atomic<bool> g_stop{false};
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
    return 2;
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
      return 2;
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
    } catch (const ScenarioError& e) {
      std::fprintf(stderr, "swarm view: %s: bad scenario.resolved.yaml:\n%s", run_dir_.c_str(), e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "swarm view: %s\n", e.what());
      return 2;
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
  std::thread watcher([&server] {
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    server.stop();
  });
  server.serve();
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
