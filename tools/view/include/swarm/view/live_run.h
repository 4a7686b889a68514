#pragma once
// `swarm view --live`: a distributed run followed as it happens, as a read-only DDS participant
// of its domain (it writes nothing: the world, the bridge and the agents never wait for it).

#include <deque>
#include <map>
#include <memory>
#include <mutex>

#include "swarm/idl/participant.h"
#include "swarm/view/recording.h"

namespace swarm::view {

/// What a live viewer keeps of the stream, DDS-free so it is tested on its own: the run's
/// configuration, the last `capacity` frames (the page's timeline), the deliveries and the
/// latest telemetry numbers to attach to them, and per-second metrics derived from the stream.
class LiveFrames : public FrameSource {
 public:
  /// Keeps at most `capacity` frames (>= 1).
  explicit LiveFrames(std::size_t capacity);

  /// The run's resolved scenario was heard (a new session clears what was kept).
  void configure(std::uint64_t session, const Scenario& scenario);
  /// The world at `frame.tick` (poses, states, carrying, items) of session `session`.
  void add_world_state(std::uint64_t session, ViewFrame frame);
  /// Messages the bridge routed during `tick` (delivered into the frames of tick + 1) and how
  /// many were delivered.
  void add_deliveries(std::uint64_t session, Tick tick,
                      std::vector<std::pair<std::uint32_t, std::uint32_t>> messages,
                      std::uint64_t delivered);
  /// Robot `robot`'s latest telemetry numbers (from its command of `tick`).
  void add_numbers(std::uint64_t session, std::uint32_t robot, const std::vector<double>& numbers);
  /// The session heard last, 0 before any.
  std::uint64_t session() const;
  /// Whether a configuration was heard.
  bool configured() const;

  std::optional<RunInfo> info() const override;
  std::optional<std::pair<Tick, Tick>> ticks() const override;
  std::optional<ViewFrame> frame(Tick tick) const override;
  TimeSeries timeseries() const override;
  bool live() const override { return true; }

  /// The columns of the live time series (derived from the stream, not the world's measures).
  static std::vector<std::string> columns();

 private:
  void metrics_row(const ViewFrame& f);  // with mutex_ held

  mutable std::mutex mutex_;
  std::size_t capacity_;
  std::uint64_t session_ = 0;
  std::optional<RunInfo> info_;
  std::deque<ViewFrame> frames_;
  std::map<Tick, std::vector<std::pair<std::uint32_t, std::uint32_t>>> deliveries_;
  std::vector<float> numbers_;  // robot r's latest numbers, r * count + k
  std::uint64_t delivered_since_row_ = 0;
  TimeSeries series_;
  std::vector<float> last_x_, last_y_;  // poses of the previous frame (speeds)
  Tick last_tick_ = 0;
  bool have_last_ = false;
};

/// Subscribes to the world's run configuration, world states, deliveries and (when the
/// controller declares numbers) the agents' commands on `options`' domain, read-only and best
/// effort, feeding a LiveFrames; replaces its participant when the world restarts (see
/// idl::WorldWatch).
class LiveRun {
 public:
  /// Starts following on a thread of its own; `frames` must outlive this object.
  LiveRun(const idl::DdsOptions& options, LiveFrames& frames);
  ~LiveRun();
  LiveRun(const LiveRun&) = delete;
  LiveRun& operator=(const LiveRun&) = delete;
  /// A line on what it waits for or follows (for the page).
  std::string status() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::view
