#include "experiment.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "export.h"
#include "shell_words.h"
#include "sweep.h"

namespace fs = std::filesystem;
extern char** environ;

namespace swarm {
namespace {

using KeyValues = std::vector<std::pair<std::string, std::string>>;

// ---- Reading the experiment file -----------------------------------------------------------

[[noreturn]] void fail(const std::string& file, const YAML::Node& at, const std::string& what) {
  const int line = at.IsDefined() ? at.Mark().line + 1 : 0;
  throw std::runtime_error(file + (line > 0 ? ":" + std::to_string(line) : "") + ": " + what);
}

// A YAML value as the text `--set key=value` takes: scalars as written, lists and maps in flow.
std::string value_text(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << n;
  return out.c_str();
}

// Refuses a key given twice in one map (YAML parsers keep one of them silently).
void check_unique(const std::string& file, const YAML::Node& map, const std::string& what) {
  std::vector<std::string> seen;
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string key = it->first.as<std::string>();
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
      fail(file, it->first, what + key + ": given twice");
    }
    seen.push_back(key);
  }
}

KeyValues read_set(const std::string& file, const YAML::Node& n, const std::string& what) {
  KeyValues kv;
  if (!n.IsDefined() || n.IsNull()) return kv;
  if (!n.IsMap()) fail(file, n, what + ": expected a map of key.path: value");
  check_unique(file, n, what + ".");
  for (auto it = n.begin(); it != n.end(); ++it) {
    kv.emplace_back(it->first.as<std::string>(), value_text(it->second));
  }
  return kv;
}

std::string resolve_scenario(const fs::path& experiment_dir, const std::string& path) {
  fs::path p(path);
  if (p.is_relative()) p = experiment_dir / p;
  return fs::weakly_canonical(fs::absolute(p)).string();
}

// ---- Numbers -------------------------------------------------------------------------------

// Shortest text that reads back to the same double; integers without a decimal point.
std::string number_text(double v) {
  if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, end);
}

std::optional<double> parse_number(const std::string& s) {
  double v = 0;
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p != e) return std::nullopt;
  return v;
}

std::uint64_t mix64(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A uniform number in [0, 1) that depends only on the seed and the key it is drawn for.
double unit_draw(std::uint64_t seed, const std::string& key) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a of the key
  for (unsigned char c : key) h = (h ^ c) * 0x100000001b3ULL;
  return static_cast<double>(mix64(mix64(seed) ^ h) >> 11) * 0x1.0p-53;
}

// ---- Derived values: a small arithmetic expression -------------------------------------------

// Evaluates + - * / ( ), numbers, round/floor/ceil/min/max/abs and names: `$variable` or a key
// path set for this run (e.g. sources[0].distance_m).
class Expression {
 public:
  Expression(std::string text, std::function<double(const std::string&)> lookup)
      : text_(std::move(text)), lookup_(std::move(lookup)) {}

  double evaluate() {
    const double v = sum();
    skip_space();
    if (pos_ != text_.size()) error("unexpected '" + text_.substr(pos_) + "'");
    return v;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw std::runtime_error("in expression '" + text_ + "': " + what);
  }
  void skip_space() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool take(char c) {
    skip_space();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  double sum() {
    double v = product();
    for (;;) {
      if (take('+')) {
        v += product();
      } else if (take('-')) {
        v -= product();
      } else {
        return v;
      }
    }
  }
  double product() {
    double v = factor();
    for (;;) {
      if (take('*')) {
        v *= factor();
      } else if (take('/')) {
        v /= factor();
      } else {
        return v;
      }
    }
  }
  double factor() {
    if (take('-')) return -factor();
    if (take('(')) {
      const double v = sum();
      if (!take(')')) error("missing ')'");
      return v;
    }
    skip_space();
    const std::size_t start = pos_;
    auto is_name = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '[' ||
             c == ']' || c == '$';
    };
    while (pos_ < text_.size() && is_name(text_[pos_])) ++pos_;
    const std::string word = text_.substr(start, pos_ - start);
    if (word.empty())
      error(pos_ < text_.size() ? "unexpected '" + text_.substr(pos_) + "'" : "unexpected end");
    if (auto v = parse_number(word)) return *v;
    if (!take('(')) return lookup_(word);
    std::vector<double> args{sum()};
    while (take(',')) args.push_back(sum());
    if (!take(')')) error("missing ')' after the arguments of " + word);
    if (word == "round" && args.size() == 1) return std::round(args[0]);
    if (word == "floor" && args.size() == 1) return std::floor(args[0]);
    if (word == "ceil" && args.size() == 1) return std::ceil(args[0]);
    if (word == "abs" && args.size() == 1) return std::fabs(args[0]);
    if (word == "min") return *std::min_element(args.begin(), args.end());
    if (word == "max") return *std::max_element(args.begin(), args.end());
    error("unknown function " + word + " with " + std::to_string(args.size()) + " argument(s)");
  }

  std::string text_;
  std::function<double(const std::string&)> lookup_;
  std::size_t pos_ = 0;
};

// ---- Run directories -----------------------------------------------------------------------

std::optional<nlohmann::ordered_json> read_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  try {
    return nlohmann::ordered_json::parse(in);
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

}  // namespace

bool run_complete(const fs::path& dir) {
  auto s = read_json(dir / "summary.json");
  return s && s->is_object();
}

fs::path temporary_for(const fs::path& target) {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "host");
  return target.string() + ".tmp." + host + "." + std::to_string(getpid());
}

namespace {

nlohmann::ordered_json run_record(const PlannedRun& r) {
  nlohmann::ordered_json j;
  j["id"] = r.id;
  j["seed"] = r.seed;
  j["scenario"] = r.scenario;
  j["sets"] = r.sets;
  return j;
}

std::string last_line(const fs::path& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return last;
}

// Starts `swarm run` for one planned run, stdout and stderr to <dir>/log.txt; returns its pid.
pid_t start_run(const std::string& self, const PlannedRun& r, const fs::path& dir) {
  std::vector<std::string> argv = {
      self,    "run",        r.scenario,  "--seed", std::to_string(r.seed),
      "--out", dir.string(), "--threads", "1"};
  for (const auto& s : r.sets) {
    argv.push_back("--set");
    argv.push_back(s);
  }
  const std::string log = (dir / "log.txt").string();
  {
    std::ofstream f(log);
    f << "$";
    for (const auto& a : argv) f << " " << shell_word(a);
    f << "\n";
  }
  std::vector<char*> cargs;
  for (auto& a : argv) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_APPEND, 0);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, cargs[0], &actions, nullptr, cargs.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + self + ": " + std::strerror(rc));
  return pid;
}

// Claims run `id` of the sweep in `out` for this process: flock(2) on out/locks/<id>, held until
// the returned descriptor is closed or the process ends, however it ends. Two commands sweeping
// one directory (an array task resubmitted while it still runs, a chunk run by hand beside it)
// so never run a run twice. Returns -1 when another process holds the claim. Where the file
// system has no locks (Lustre without -o flock) it warns once and claims anyway.
int claim_run(const fs::path& out, const std::string& id) {
  static bool warned = false;
  std::error_code ec;
  fs::create_directories(out / "locks", ec);
  const std::string path = (out / "locks" / id).string();
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) == 0) return fd;
  const int err = errno;
  if (fd >= 0 && err == EWOULDBLOCK) {
    close(fd);
    return -1;
  }
  if (!warned) {
    std::fprintf(stderr,
                 "warning: cannot lock %s (%s): runs are not protected against a second "
                 "command sweeping the same directory\n",
                 path.c_str(), std::strerror(err));
    warned = true;
  }
  return fd >= 0 ? fd : open("/dev/null", O_RDONLY | O_CLOEXEC);
}

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal = sig; }

std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char buf[32];
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  }
  return buf;
}

// The sweep's progress: a bar on a terminal, a plain line every 10 s otherwise (both on stderr).
class SweepProgress {
 public:
  SweepProgress(std::size_t total, std::size_t already)
      : total_(total), done_(already), already_(already), tty_(isatty(2)) {}

  // Counts one finished run; a failure's `message` is printed above the bar.
  void finished(bool ok, const std::string& message = "") {
    ++done_;
    if (!ok) ++failed_;
    if (!message.empty()) {
      if (tty_ && drawn_) std::fprintf(stderr, "\r\033[K");
      std::fprintf(stderr, "%s\n", message.c_str());
      drawn_ = false;
    }
    draw(done_ == total_ || !message.empty());
  }
  void tick() { draw(false); }
  void close() {
    if (tty_ && drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  void draw(bool force) {
    const auto now = std::chrono::steady_clock::now();
    const auto period = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(10000);
    if (!force && now - last_ < period) return;
    if (!tty_ && !force && (done_ == last_done_ || done_ == already_)) return;  // nothing new
    last_ = now;
    last_done_ = done_;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const std::size_t new_done = done_ - already_;
    const std::string left = new_done > 0
                                 ? "~" +
                                       clock_text(elapsed * static_cast<double>(total_ - done_) /
                                                  static_cast<double>(new_done)) +
                                       " left"
                                 : "";
    const std::string failed = failed_ ? ", " + std::to_string(failed_) + " failed" : "";
    const double frac = total_ ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
    if (tty_) {
      const int width = 30;
      std::string bar(static_cast<std::size_t>(frac * width), '#');
      bar.resize(width, '.');
      std::fprintf(stderr, "\r\033[K[%s] %3.0f%% %zu/%zu runs%s  %s elapsed  %s", bar.c_str(),
                   frac * 100, done_, total_, failed.c_str(), clock_text(elapsed).c_str(),
                   left.c_str());
      drawn_ = true;
    } else {
      std::fprintf(stderr, "progress: %zu/%zu runs (%.0f%%)%s, %s elapsed, %s\n", done_, total_,
                   frac * 100, failed.c_str(), clock_text(elapsed).c_str(),
                   left.empty() ? "estimating" : left.c_str());
    }
    std::fflush(stderr);
  }

  std::size_t total_, done_, already_, failed_ = 0, last_done_ = SIZE_MAX;
  bool tty_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_{};
};

// ---- results.csv ---------------------------------------------------------------------------

void flatten(const std::string& key, const nlohmann::ordered_json& v, KeyValues& out) {
  if (v.is_object()) {
    for (auto& [k, x] : v.items()) flatten(key.empty() ? k : key + "." + k, x, out);
  } else if (v.is_array()) {
    for (std::size_t i = 0; i < v.size(); ++i) flatten(key + "_" + std::to_string(i), v[i], out);
  } else if (v.is_string()) {
    out.emplace_back(key, v.get<std::string>());
  } else if (v.is_null()) {
    out.emplace_back(key, "");
  } else {
    out.emplace_back(key, v.dump());
  }
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// Adds the keys of `row` to `columns`, a new key right after the key before it in `row`.
void merge_columns(std::vector<std::string>& columns, const KeyValues& row) {
  std::size_t at = 0;
  for (const auto& [k, v] : row) {
    auto it = std::find(columns.begin(), columns.end(), k);
    if (it == columns.end()) it = columns.insert(columns.begin() + static_cast<long>(at), k);
    at = static_cast<std::size_t>(it - columns.begin()) + 1;
  }
}

void write_plan(const fs::path& out, const Experiment& e, const std::vector<PlannedRun>& runs) {
  nlohmann::ordered_json j;
  j["name"] = e.name;
  j["file"] = fs::weakly_canonical(fs::absolute(e.file)).string();
  j["description"] = e.description;
  nlohmann::ordered_json grid = nlohmann::ordered_json::array();
  if (!e.conditions.empty()) grid.push_back("condition");
  for (const auto& [k, v] : e.grid) grid.push_back(k[0] == '$' ? k.substr(1) : k);
  nlohmann::ordered_json sampled = nlohmann::ordered_json::array();
  for (const auto& d : e.draws) sampled.push_back(d.key);
  for (const auto& [k, x] : e.derive) sampled.push_back(k);
  j["condition_columns"] = grid;
  j["per_run_columns"] = sampled;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& r : runs) {
    nlohmann::ordered_json rj = run_record(r);
    nlohmann::ordered_json cols = nlohmann::ordered_json::object();
    for (const auto& [k, v] : r.columns) cols[k] = v;
    rj["columns"] = cols;
    list.push_back(rj);
  }
  j["runs"] = list;
  // Chunks of one sweep (--only) write the same plan at once: write it only when it changed, and
  // through a temporary of this process's own.
  if (read_json(out / "experiment.json") == j) return;
  const fs::path tmp = temporary_for(out / "experiment.json");
  std::ofstream(tmp) << j.dump(2) << "\n";
  fs::rename(tmp, out / "experiment.json");
}

// Copies the experiment file to out/experiment.yaml, when that differs, through a temporary.
void copy_experiment_file(const fs::path& out, const std::string& file) {
  std::ifstream src(file);
  std::stringstream text;
  text << src.rdbuf();
  std::ifstream old(out / "experiment.yaml");
  std::stringstream old_text;
  old_text << old.rdbuf();
  if (old && old_text.str() == text.str()) return;
  const fs::path tmp = temporary_for(out / "experiment.yaml");
  std::ofstream(tmp) << text.str();
  fs::rename(tmp, out / "experiment.yaml");
}

// ---- Python tools --------------------------------------------------------------------------

#ifndef SWARM_PLOTS_DIR
#define SWARM_PLOTS_DIR ""
#endif
#ifndef SWARM_PYTHON
#define SWARM_PYTHON "python3"
#endif

// tools/plots: $SWARM_PLOTS_DIR, else <bin>/../share/swarmsim/plots, else the source tree's.
fs::path plots_dir() {
  if (const char* env = std::getenv("SWARM_PLOTS_DIR")) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const fs::path installed = exe.parent_path().parent_path() / "share" / "swarmsim" / "plots";
  if (!ec && fs::exists(installed / "swarm_plot.py")) return installed;
  return SWARM_PLOTS_DIR;
}

int run_python(const std::vector<std::string>& args) {
  const char* env = std::getenv("SWARM_PYTHON");
  const std::string python = env ? env : SWARM_PYTHON;
  const fs::path script = plots_dir() / "swarm_plot.py";
  if (!fs::exists(script)) {
    std::cerr << "error: cannot find the plotting script " << script
              << " (set SWARM_PLOTS_DIR to the tools/plots directory)\n";
    return 1;
  }
  std::vector<std::string> argv = {python, script.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargs;
  for (auto& a : argv) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  pid_t pid = 0;
  if (const int rc = posix_spawnp(&pid, python.c_str(), nullptr, nullptr, cargs.data(), environ)) {
    std::cerr << "error: cannot start " << python << ": " << std::strerror(rc)
              << " (set SWARM_PYTHON to a Python 3 with numpy, matplotlib and PyYAML)\n";
    return 1;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

}  // namespace

Experiment load_experiment(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot open the experiment file");
  } catch (const YAML::ParserException& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) +
                             ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) fail(path, root, "an experiment is a map (scenario, grid, replications, ...)");
  Experiment e;
  e.file = path;
  e.name = fs::path(path).stem().string();
  const fs::path dir = fs::path(path).parent_path();
  static const std::vector<std::string> kKeys = {
      "name",       "description", "scenario", "seed",   "replications", "set",
      "conditions", "grid",        "draw",     "derive", "quick"};
  check_unique(path, root, "");
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string key = it->first.as<std::string>();
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
      fail(path, it->first,
           key +
               ": unknown key (known: name, description, scenario, seed, "
               "replications, set, conditions, grid, draw, derive, quick)");
    }
  }
  try {
    if (root["name"]) e.name = root["name"].as<std::string>();
    if (root["description"]) e.description = root["description"].as<std::string>();
    if (root["scenario"]) e.scenario = resolve_scenario(dir, root["scenario"].as<std::string>());
    if (root["seed"]) e.base_seed = root["seed"].as<std::uint64_t>();
    if (root["replications"]) e.replications = root["replications"].as<int>();
    if (const YAML::Node q = root["quick"]) {
      if (q["replications"]) e.quick_replications = q["replications"].as<int>();
      if (q["duration_s"]) e.quick_duration_s = q["duration_s"].as<double>();
    }
  } catch (const YAML::BadConversion& ex) {
    fail(path, YAML::Node(), std::string("wrong type of value: ") + ex.what());
  }
  if (e.replications < 1) fail(path, root["replications"], "replications: must be >= 1");
  e.set = read_set(path, root["set"], "set");

  if (const YAML::Node conds = root["conditions"]) {
    if (!conds.IsSequence())
      fail(path, conds, "conditions: expected a list of {name, scenario, set}");
    for (const YAML::Node& c : conds) {
      if (!c.IsMap() || !c["name"]) fail(path, c, "conditions: each condition needs a name");
      ConditionSpec cs;
      cs.name = c["name"].as<std::string>();
      if (c["scenario"]) cs.scenario = resolve_scenario(dir, c["scenario"].as<std::string>());
      cs.set = read_set(path, c["set"], "conditions[" + cs.name + "].set");
      for (auto it = c.begin(); it != c.end(); ++it) {
        const std::string k = it->first.as<std::string>();
        if (k != "name" && k != "scenario" && k != "set") {
          fail(path, it->first, "conditions: " + k + ": unknown key (known: name, scenario, set)");
        }
      }
      e.conditions.push_back(cs);
    }
  }
  if (e.scenario.empty()) {
    if (e.conditions.empty()) fail(path, root, "scenario: missing (no condition names one either)");
    for (const auto& c : e.conditions) {
      if (c.scenario.empty()) {
        fail(path, root["conditions"],
             "condition " + c.name +
                 " has no scenario and there is no "
                 "top-level scenario");
      }
    }
  }

  if (const YAML::Node grid = root["grid"]) {
    if (!grid.IsMap()) fail(path, grid, "grid: expected a map of key.path: [values]");
    check_unique(path, grid, "grid.");
    for (auto it = grid.begin(); it != grid.end(); ++it) {
      const std::string key = it->first.as<std::string>();
      std::vector<std::string> values;
      if (it->second.IsMap()) {
        // Labelled values: each label sets several keys at once (e.g. a mechanism and its rule).
        if (key.empty() || key[0] != '$') {
          fail(path, it->second,
               "grid." + key + ": a map of labels to overrides needs a $variable key (e.g. "
               "$mechanism)");
        }
        check_unique(path, it->second, "grid." + key + ".");
        for (auto v = it->second.begin(); v != it->second.end(); ++v) {
          const std::string label = v->first.as<std::string>();
          values.push_back(label);
          e.grid_sets[key][label] = read_set(path, v->second, "grid." + key + "." + label);
        }
      } else if (it->second.IsSequence()) {
        for (const YAML::Node& v : it->second) values.push_back(value_text(v));
      } else {
        values.push_back(value_text(it->second));
      }
      if (values.empty()) fail(path, it->second, "grid." + key + ": no values");
      e.grid.emplace_back(key, values);
    }
  }
  if (const YAML::Node draw = root["draw"]) {
    if (!draw.IsMap())
      fail(path, draw, "draw: expected a map of key.path: {uniform: [low, high], decimals: N}");
    for (auto it = draw.begin(); it != draw.end(); ++it) {
      const YAML::Node u = it->second["uniform"];
      DrawSpec d;
      d.key = it->first.as<std::string>();
      if (!u.IsSequence() || u.size() != 2) {
        fail(path, it->second, "draw." + d.key + ": expected {uniform: [low, high]}");
      }
      d.low = u[0].as<double>();
      d.high = u[1].as<double>();
      if (it->second["decimals"]) d.decimals = it->second["decimals"].as<int>();
      e.draws.push_back(d);
    }
  }
  if (const YAML::Node derive = root["derive"]) {
    if (!derive.IsMap()) fail(path, derive, "derive: expected a map of key.path: expression");
    check_unique(path, derive, "derive.");
    for (auto it = derive.begin(); it != derive.end(); ++it) {
      e.derive.emplace_back(it->first.as<std::string>(), it->second.as<std::string>());
    }
  }
  return e;
}

std::vector<PlannedRun> expand_experiment(const Experiment& e, std::optional<int> replications,
                                          bool quick) {
  int reps = replications.value_or(e.replications);
  if (quick) reps = std::min(reps, e.quick_replications);
  std::vector<ConditionSpec> conditions = e.conditions;
  if (conditions.empty()) conditions.push_back(ConditionSpec{});

  // Grid points: the cartesian product, the first key varying slowest.
  std::vector<KeyValues> points(1);
  for (const auto& [key, values] : e.grid) {
    std::vector<KeyValues> next;
    for (const auto& p : points) {
      for (const auto& v : values) {
        next.push_back(p);
        next.back().emplace_back(key, v);
      }
    }
    points = std::move(next);
  }

  std::vector<PlannedRun> runs;
  int index = 0;
  for (const auto& cond : conditions) {
    for (const auto& point : points) {
      for (int rep = 0; rep < reps; ++rep) {
        PlannedRun r;
        char id[48];
        std::snprintf(id, sizeof id, "c%03d-r%04d", index, rep);
        r.id = id;
        r.scenario = cond.scenario.empty() ? e.scenario : cond.scenario;
        r.condition_index = index;
        r.replication = rep;
        r.seed = e.base_seed + static_cast<std::uint64_t>(rep);
        KeyValues values;  // every value of this run, by key (variables keep their '$')
        auto put = [&](const std::string& k, const std::string& v, bool column) {
          values.emplace_back(k, v);
          if (k[0] != '$') r.sets.push_back(k + "=" + v);
          if (column) r.columns.emplace_back(k[0] == '$' ? k.substr(1) : k, v);
        };
        if (!e.conditions.empty()) r.columns.emplace_back("condition", cond.name);
        for (const auto& [k, v] : e.set) put(k, v, false);
        for (const auto& [k, v] : cond.set) put(k, v, false);
        for (const auto& [k, v] : point) {
          put(k, v, true);
          // A labelled value's overrides: applied and listed, but not condition columns.
          const auto sets = e.grid_sets.find(k);
          if (sets == e.grid_sets.end()) continue;
          for (const auto& [sk, sv] : sets->second.at(v)) put(sk, sv, true);
        }
        for (const auto& d : e.draws) {
          const double scale = std::pow(10.0, d.decimals);
          const double v = d.low + (d.high - d.low) * unit_draw(r.seed, d.key);
          put(d.key, number_text(std::round(v * scale) / scale), true);
        }
        for (const auto& [key, text] : e.derive) {
          auto lookup = [&](const std::string& name) {
            for (auto it = values.rbegin(); it != values.rend(); ++it) {
              if (it->first != name) continue;
              if (auto v = parse_number(it->second)) return *v;
              throw std::runtime_error(e.file + ": derive." + key + ": " + name + " = '" +
                                       it->second + "' is not a number");
            }
            throw std::runtime_error(e.file + ": derive." + key + ": " + name +
                                     " is not set by this experiment (use a grid, draw, set or "
                                     "derive key, or a $variable)");
          };
          try {
            put(key, number_text(Expression(text, lookup).evaluate()), true);
          } catch (const std::runtime_error& ex) {
            const std::string what = ex.what();
            if (what.rfind(e.file, 0) == 0) throw;
            throw std::runtime_error(e.file + ": derive." + key + ": " + what);
          }
        }
        if (quick) {
          r.sets.push_back("duration_s=" + number_text(e.quick_duration_s));
        }
        runs.push_back(std::move(r));
      }
      ++index;
    }
  }
  return runs;
}

int write_results(const std::string& out_dir, const std::vector<PlannedRun>& runs) {
  std::vector<std::string> columns = {"run_id"};
  std::vector<std::map<std::string, std::string>> rows;
  for (const auto& r : runs) {
    KeyValues row = {{"run_id", r.id}};
    row.insert(row.end(), r.columns.begin(), r.columns.end());
    row.emplace_back("seed", std::to_string(r.seed));
    const fs::path dir = fs::path(out_dir) / "runs" / r.id;
    const auto summary = read_json(dir / "summary.json");
    row.emplace_back("status", summary ? "ok" : fs::exists(dir / "log.txt") ? "failed" : "not run");
    if (summary) {
      KeyValues flat;
      flatten("", *summary, flat);
      for (auto& kv : flat) {
        if (kv.first != "seed") row.push_back(kv);
      }
    }
    merge_columns(columns, row);
    rows.emplace_back(row.begin(), row.end());
  }
  const fs::path tmp = temporary_for(fs::path(out_dir) / "results.csv");
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error("cannot write " + tmp.string());
    for (std::size_t i = 0; i < columns.size(); ++i) f << (i ? "," : "") << csv_field(columns[i]);
    f << "\n";
    for (const auto& row : rows) {
      for (std::size_t i = 0; i < columns.size(); ++i) {
        auto it = row.find(columns[i]);
        f << (i ? "," : "") << (it == row.end() ? "" : csv_field(it->second));
      }
      f << "\n";
    }
  }
  fs::rename(tmp, fs::path(out_dir) / "results.csv");
  return static_cast<int>(rows.size());
}

std::vector<const PlannedRun*> incomplete_runs(const std::string& out_dir,
                                               const std::vector<const PlannedRun*>& runs,
                                               const std::string& plan) {
  std::vector<const PlannedRun*> todo;
  for (const PlannedRun* r : runs) {
    const fs::path dir = fs::path(out_dir) / "runs" / r->id;
    if (!run_complete(dir)) {
      todo.push_back(r);
      continue;
    }
    const auto made = read_json(dir / "run.json");
    if (!made || *made != run_record(*r)) {
      throw std::runtime_error(dir.string() +
                               " holds a completed run of a different plan (scenario, seed or "
                               "overrides differ from " +
                               plan + "); use another --out, or delete that directory");
    }
  }
  return todo;
}

int run_experiment(const ExperimentOptions& o) {
  if (!o.emit.empty() && (o.dry_run || !o.only.empty())) {
    throw std::runtime_error("--emit writes a job file for every run: it takes neither --only "
                             "nor --dry-run (its tasks run --only; see docs/cluster.md)");
  }
  const Experiment e = load_experiment(o.file);
  const std::vector<PlannedRun> runs = expand_experiment(e, o.replications, o.quick);
  // The runs this command is about: every run, or the chunk or run ids --only names.
  std::vector<const PlannedRun*> selected;
  if (o.only.empty()) {
    for (const auto& r : runs) selected.push_back(&r);
  } else {
    for (const std::size_t i : select_runs(runs, o.only)) selected.push_back(&runs[i]);
  }
  if (o.dry_run) {
    for (const PlannedRun* r : selected) {
      std::cout << r->id << " seed " << r->seed << " " << r->scenario;
      for (const auto& s : r->sets) std::cout << " --set " << shell_word(s);
      std::cout << "\n";
    }
    std::cout << selected.size() << " runs";
    if (!o.only.empty()) std::cout << " of " << runs.size() << " (--only " << o.only << ")";
    std::cout << "\n";
    return 0;
  }
  for (const auto& r : runs) {
    if (!fs::exists(r.scenario)) {
      throw std::runtime_error(o.file + ": scenario " + r.scenario + " does not exist");
    }
  }
  const fs::path out(o.out_dir);
  const fs::path runs_dir = out / "runs";
  fs::create_directories(runs_dir);

  // Completed runs are kept as they are, after checking they were made by this same plan.
  const std::vector<const PlannedRun*> todo = incomplete_runs(o.out_dir, selected, o.file);
  write_plan(out, e, runs);
  copy_experiment_file(out, o.file);
  if (!o.emit.empty()) return emit_jobs(o, e, runs.size(), runs.size() - todo.size());

  const int jobs =
      o.jobs > 0 ? o.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const std::size_t already = selected.size() - todo.size();
  const std::string part = o.only.empty() ? "" : " (--only " + o.only + ")";
  std::fprintf(stderr,
               "experiment %s%s: %zu runs (%zu already complete, %zu to run) on %d jobs -> %s\n",
               e.name.c_str(), part.c_str(), selected.size(), already, todo.size(), jobs,
               out.string().c_str());

  const std::string self = fs::read_symlink("/proc/self/exe").string();
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);

  SweepProgress progress(selected.size(), already);
  std::map<pid_t, const PlannedRun*> running;
  std::vector<std::string> failures;
  std::vector<std::string> elsewhere;  // runs another command held the claim of
  std::map<pid_t, int> claims;         // the claim (lock descriptor) of each running child
  std::size_t next = 0;
  while ((next < todo.size() || !running.empty()) && g_signal == 0) {
    while (static_cast<int>(running.size()) < jobs && next < todo.size()) {
      const PlannedRun* r = todo[next++];
      const fs::path dir = runs_dir / r->id;
      // Another command may run this run now, or have completed it since the check above.
      const int claim = claim_run(out, r->id);
      if (claim < 0 || run_complete(dir)) {
        if (claim < 0) elsewhere.push_back(r->id);
        if (claim >= 0) close(claim);
        progress.finished(true);
        continue;
      }
      fs::remove_all(dir);  // leftovers of an interrupted attempt
      fs::create_directories(dir);
      std::ofstream(dir / "run.json") << run_record(*r).dump(2) << "\n";
      const pid_t pid = start_run(self, *r, dir);
      running[pid] = r;
      claims[pid] = claim;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      progress.tick();
      continue;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const PlannedRun* r = it->second;
    running.erase(it);
    close(claims[pid]);
    claims.erase(pid);
    if (g_signal != 0) break;  // interrupted: a child stopped by the same Ctrl-C is no failure
    const fs::path dir = runs_dir / r->id;
    const bool exited = WIFEXITED(status);
    const int code = exited ? WEXITSTATUS(status) : -1;
    const bool ok = exited && code == 0 && run_complete(dir);
    if (!ok) {
      const std::string why = !exited     ? "killed by signal " + std::to_string(WTERMSIG(status))
                              : code != 0 ? "exit " + std::to_string(code)
                                          : "exit 0 but no summary.json";
      const std::string line = "run " + r->id + " (seed " + std::to_string(r->seed) +
                               ") failed: " + why + "; log " + (dir / "log.txt").string() + ": " +
                               last_line(dir / "log.txt");
      failures.push_back(line);
      progress.finished(false, line);
    } else {
      progress.finished(true);
    }
  }
  progress.close();

  if (g_signal != 0) {
    for (const auto& [pid, r] : running) kill(pid, SIGTERM);
    for (const auto& [pid, r] : running) {
      int status = 0;
      while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);

  // A chunk leaves results.csv to `--merge`, which reads every chunk's run directories.
  if (o.only.empty()) write_results(o.out_dir, runs);
  std::size_t complete = 0;
  for (const PlannedRun* r : selected) complete += run_complete(runs_dir / r->id) ? 1 : 0;
  const std::string results = o.only.empty() ? "results in " + (out / "results.csv").string()
                                             : "merge the chunks with: swarm experiment " +
                                                   shell_word(out.string()) + " --merge";
  if (g_signal != 0) {
    std::fprintf(stderr,
                 "experiment %s%s: interrupted with %zu of %zu runs complete; run the same "
                 "command again to resume. %s\n",
                 e.name.c_str(), part.c_str(), complete, selected.size(),
                 o.only.empty() ? ("Partial " + results).c_str() : results.c_str());
    return 130;
  }
  if (!failures.empty()) {
    std::fprintf(stderr, "failed runs:\n");
    for (const auto& f : failures) std::fprintf(stderr, "  %s\n", f.c_str());
  }
  if (!elsewhere.empty()) {
    std::string ids;
    for (const auto& id : elsewhere) ids += " " + id;
    std::fprintf(stderr,
                 "%zu runs left to another command that was running them (claims in %s):%s\n",
                 elsewhere.size(), (out / "locks").string().c_str(), ids.c_str());
  }
  std::fprintf(stderr,
               "experiment %s%s: %zu runs: %zu ok (%zu were already complete), %zu failed; %s\n",
               e.name.c_str(), part.c_str(), selected.size(), complete, already, failures.size(),
               results.c_str());
  if (complete > 0 && o.only.empty()) {
    std::fprintf(stderr, "plots: swarm plot %s\n", out.string().c_str());
  }
  return failures.empty() ? 0 : 1;
}

void ExperimentCommands::add_to(CLI::App& app) {
  experiment_ = app.add_subcommand(
      "experiment", "Run (or resume) an experiment: every condition x replication as a seeded run");
  experiment_
      ->add_option("experiment", options_.file,
                   "Experiment file (YAML, docs/experiments.md); with --merge, the experiment "
                   "directory")
      ->required();
  experiment_->add_option("--out", options_.out_dir,
                          "Experiment directory (runs/, results.csv); required but with --merge");
  experiment_->add_option("--jobs,-j", options_.jobs, "Runs in parallel (default: one per core)")
      ->check(CLI::Range(1, 4096));
  experiment_
      ->add_option("--replications", options_.replications,
                   "Replications per condition (overrides the file)")
      ->check(CLI::Range(1, 1000000));
  experiment_->add_flag("--quick", options_.quick,
                        "Smoke pass: few replications and short runs (the file's `quick`)");
  experiment_->add_flag("--dry-run", options_.dry_run, "Print the runs (id, seed, overrides) only");
  experiment_
      ->add_option("--only", options_.only,
                   "Run only chunk K of N (K/N, 0-based: the runs i with i mod N = K, run-id "
                   "order) or the listed run ids (c000-r0001,c002-r0000); results.csv is left to "
                   "--merge (docs/cluster.md)")
      ->type_name("K/N|IDS");
  experiment_
      ->add_option("--emit", options_.emit,
                   "Run nothing: write a Slurm job-array script (DIR/slurm_array.sh) or a GNU "
                   "parallel job file (DIR/parallel_jobs.txt) whose tasks run --only chunks")
      ->check(CLI::IsMember({"slurm", "parallel"}));
  auto* chunks = experiment_
                     ->add_option("--chunks", options_.chunks,
                                  "With --emit: number of chunks (array tasks, job lines); "
                                  "default: chunks of 10 runs (at most 1000) for slurm, one run "
                                  "per line for parallel")
                     ->check(CLI::Range(1, 1000000));
  experiment_
      ->add_option("--chunk-size", options_.chunk_size, "With --emit: runs per chunk (at most)")
      ->check(CLI::Range(1, 1000000))
      ->excludes(chunks);
  experiment_->add_flag("--merge", options_.merge,
                        "Write DIR/results.csv from the run directories of every chunk (swarm "
                        "experiment DIR --merge), listing what is not complete");

  plot_ = app.add_subcommand("plot", "Draw the plots of an experiment directory into DIR/plots/");
  plot_->add_option("dir", plot_dir_, "Experiment directory (with results.csv)")->required();

  model_ = app.add_subcommand(
      "model", "Run a study's model on experiment results (e.g. swarm model study2 DIR: the "
               "efficiency model and ternary maps)");
  model_->add_option("study", model_study_, "Study whose model to run (a tools/plots module)")
      ->required();
  model_->add_option("args", model_args_, "Its arguments: the experiment directory, options")
      ->required();
  model_->allow_extras();
  render_ = app.add_subcommand("render", "Draw the arena of a recorded run at chosen times");
  render_->add_option("run_dir", render_dir_, "Run directory (with recording.mcap)")->required();
  render_->add_option("--at", render_at_s_, "Simulated times to draw, s")
      ->required()
      ->expected(1, -1);
}

std::optional<int> ExperimentCommands::run() const {
  if (experiment_ && *experiment_) {
    if (options_.merge) {
      if (options_.dry_run || !options_.only.empty() || !options_.emit.empty()) {
        throw std::runtime_error("--merge takes none of --dry-run, --only, --emit");
      }
      // swarm experiment DIR --merge, or swarm experiment FILE --out DIR --merge.
      return merge_experiment(options_.out_dir.empty() ? options_.file : options_.out_dir);
    }
    if (options_.out_dir.empty()) {
      throw std::runtime_error("swarm experiment: --out DIR is required (the experiment "
                               "directory), except with --merge");
    }
    if ((options_.chunks || options_.chunk_size) && options_.emit.empty()) {
      throw std::runtime_error("--chunks and --chunk-size go with --emit");
    }
    return run_experiment(options_);
  }
  if (plot_ && *plot_) return run_python({"plot", plot_dir_});
  if (model_ && *model_) {
    std::vector<std::string> args = {"model", model_study_};
    args.insert(args.end(), model_args_.begin(), model_args_.end());
    for (const auto& extra : model_->remaining()) args.push_back(extra);
    return run_python(args);
  }
  if (render_ && *render_) {
    const RenderRecording recording(render_dir_);  // recording.mcap exported to CSV
    std::vector<std::string> args = {"render", render_dir_, "--recording-dir", recording.dir(),
                                     "--at"};
    for (double t : render_at_s_) args.push_back(number_text(t));
    return run_python(args);
  }
  return std::nullopt;
}

}  // namespace swarm
