#include "hosts.h"

#include <arpa/inet.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace swarm {

InventoryError::InventoryError(std::vector<std::string> problems)
    : std::runtime_error([&] {
        std::string text;
        for (const auto& p : problems) text += p + "\n";
        return text;
      }()),
      problems_(std::move(problems)) {}

std::vector<int> parse_robot_list(const std::string& text) {
  std::vector<int> out;
  std::stringstream in(text);
  auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) {
      throw std::invalid_argument("'" + s + "' is not a robot id (0, 1, ...)");
    }
    return std::stoi(s);
  };
  auto trim = [](std::string s) {
    s.erase(0, s.find_first_not_of(' '));
    s.erase(s.find_last_not_of(' ') + 1);
    return s;
  };
  for (std::string part; std::getline(in, part, ',');) {
    part = trim(part);
    const auto dash = part.find('-');
    if (dash == std::string::npos) {
      out.push_back(number(part));
      continue;
    }
    const int first = number(trim(part.substr(0, dash))),
              last = number(trim(part.substr(dash + 1)));
    if (last < first) throw std::invalid_argument("'" + part + "' is an empty range");
    if (last - first > 1000000) throw std::invalid_argument("'" + part + "' is too long a range");
    for (int k = first; k <= last; ++k) out.push_back(k);
  }
  if (out.empty()) throw std::invalid_argument("no robot ids in '" + text + "'");
  return out;
}

namespace {

// "0-4,7": the ids as ranges.
std::string ranges(const std::vector<int>& ids) {
  std::string text;
  for (std::size_t i = 0; i < ids.size();) {
    std::size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
    text += (text.empty() ? "" : ",") + std::to_string(ids[i]) +
            (j > i ? "-" + std::to_string(ids[j]) : "");
    i = j + 1;
  }
  return text;
}

// Splits a command prefix or ssh command given as one string on white space.
std::vector<std::string> words_of(const std::string& text) {
  std::vector<std::string> words;
  std::istringstream in(text);
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

// Collects problems as `file:line: path: message` while reading the YAML tree.
class Problems {
 public:
  explicit Problems(std::string file) : file_(std::move(file)) {}
  void add(const YAML::Node& node, const std::string& path, const std::string& message) {
    const int line = node.IsDefined() && node.Mark().line >= 0 ? node.Mark().line + 1 : 0;
    add(line, path, message);
  }
  void add(int line, const std::string& path, const std::string& message) {
    problems_.push_back(file_ + (line > 0 ? ":" + std::to_string(line) : "") + ": " +
                        (path.empty() ? "" : path + ": ") + message);
  }
  const std::vector<std::string>& list() const { return problems_; }

  // Refuses the keys of map `node` not in `known`, and keys that are not scalars.
  void only_keys(const YAML::Node& node, const std::string& path,
                 const std::set<std::string>& known) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string where = path.empty() ? "" : path + ".";
      if (!it->first.IsScalar()) {
        add(it->first, path, "a key must be a plain name");
      } else if (!known.count(it->first.Scalar())) {
        std::string names;
        for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
        add(it->first, where + it->first.Scalar(), "unknown key (known: " + names + ")");
      }
    }
  }

  // The text of scalar `node`, or "" with a problem when it is not a non-empty scalar.
  std::string text(const YAML::Node& node, const std::string& path) {
    if (!node.IsScalar() || node.Scalar().empty()) {
      add(node, path, "expected a non-empty text");
      return "";
    }
    return node.Scalar();
  }

 private:
  std::string file_;
  std::vector<std::string> problems_;
};

// A prefix or ssh command: one string (split on white space) or a list of words.
std::vector<std::string> read_words(const YAML::Node& node, const std::string& path, Problems& p) {
  std::vector<std::string> words;
  if (node.IsScalar()) {
    words = words_of(node.Scalar());
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      const std::string w = p.text(node[i], path + "[" + std::to_string(i) + "]");
      if (!w.empty()) words.push_back(w);
    }
  } else {
    p.add(node, path, "expected a command: a text or a list of words");
    return {};
  }
  if (words.empty()) p.add(node, path, "expected a command, got nothing");
  return words;
}

HostReach read_reach(const YAML::Node& node, const std::string& path, Problems& p) {
  HostReach r;
  if (!node.IsDefined() || node.IsNull()) return r;  // this machine
  if (node.IsScalar() && node.Scalar() == "local") return r;
  if (!node.IsMap()) {
    p.add(node, path, "expected local, {prefix: COMMAND} or {ssh: [USER@]HOST}");
    return r;
  }
  p.only_keys(node, path, {"prefix", "ssh", "ssh_command"});
  const bool prefix = node["prefix"].IsDefined(), ssh = node["ssh"].IsDefined();
  if (prefix == ssh) {
    p.add(node, path, "give exactly one of prefix and ssh");
    return r;
  }
  if (prefix) {
    r.kind = HostReach::Kind::kPrefix;
    r.prefix = read_words(node["prefix"], path + ".prefix", p);
    if (node["ssh_command"].IsDefined()) {
      p.add(node["ssh_command"], path + ".ssh_command", "only with ssh");
    }
    return r;
  }
  r.kind = HostReach::Kind::kSsh;
  r.ssh_target = p.text(node["ssh"], path + ".ssh");
  if (!r.ssh_target.empty() && r.ssh_target[0] == '-') {
    p.add(node["ssh"], path + ".ssh",
          "a host may not start with - (ssh would take it for an option)");
  }
  if (node["ssh_command"].IsDefined())
    r.ssh_command = read_words(node["ssh_command"], path + ".ssh_command", p);
  return r;
}

std::vector<int> read_robots(const YAML::Node& node, const std::string& path, Problems& p) {
  std::vector<int> ids;
  try {
    if (node.IsScalar()) {
      ids = parse_robot_list(node.Scalar());
    } else if (node.IsSequence()) {
      for (std::size_t i = 0; i < node.size(); ++i) {
        if (!node[i].IsScalar()) throw std::invalid_argument("expected robot ids or ranges");
        for (int k : parse_robot_list(node[i].Scalar())) ids.push_back(k);
      }
    } else {
      throw std::invalid_argument("expected robot ids: \"0-4,7\" or a list");
    }
  } catch (const std::invalid_argument& e) {
    p.add(node, path, e.what());
    return {};
  }
  return ids;
}

Inventory read_inventory(const YAML::Node& root, const std::string& name, int robots,
                         const std::string& local_bin) {
  Problems p(name);
  Inventory inv;
  inv.file = name;
  if (!root.IsMap()) {
    throw InventoryError({name + ":1: an inventory is a map with hosts (and world, bridge)"});
  }
  p.only_keys(root, "", {"hosts", "world", "bridge"});
  const YAML::Node hosts = root["hosts"];
  if (!hosts.IsSequence() || hosts.size() == 0) {
    p.add(hosts.IsDefined() ? hosts : root, "hosts",
          "expected a list of hosts (name, address, reach, robots)");
    throw InventoryError(p.list());
  }
  std::map<std::string, std::size_t> by_name;
  std::map<int, std::size_t> owner;  // robot -> host index
  for (std::size_t i = 0; i < hosts.size(); ++i) {
    const YAML::Node h = hosts[i];
    const std::string path = "hosts[" + std::to_string(i) + "]";
    Host host;
    host.bin_dir = local_bin;
    host.line = h.Mark().line + 1;
    if (!h.IsMap()) {
      p.add(h, path, "expected a host: {name, address, reach, bin, work_dir, robots}");
      inv.hosts.push_back(host);
      continue;
    }
    p.only_keys(h, path, {"name", "address", "reach", "bin", "work_dir", "robots"});
    if (h["name"].IsDefined()) {
      host.name = p.text(h["name"], path + ".name");
    } else {
      p.add(h, path + ".name", "missing (every host needs a name)");
    }
    if (!host.name.empty() && !by_name.emplace(host.name, i).second) {
      p.add(h["name"], path + ".name", "host " + host.name + " is named twice");
    }
    if (h["address"].IsDefined()) {
      host.address = p.text(h["address"], path + ".address");
      in_addr a{};
      if (!host.address.empty() && inet_pton(AF_INET, host.address.c_str(), &a) != 1) {
        p.add(h["address"], path + ".address",
              "'" + host.address +
                  "' is not an IPv4 address (Fast DDS takes the discovery "
                  "server's address as one)");
      }
    }
    host.reach = read_reach(h["reach"], path + ".reach", p);
    if (h["bin"].IsDefined()) host.bin_dir = p.text(h["bin"], path + ".bin");
    if (h["work_dir"].IsDefined()) {
      host.work_dir = p.text(h["work_dir"], path + ".work_dir");
      if (host.reach.kind != HostReach::Kind::kSsh) {
        p.add(h["work_dir"], path + ".work_dir",
              "only for ssh hosts (the others share this machine's files)");
      }
    }
    if (h["robots"].IsDefined()) {
      for (int k : read_robots(h["robots"], path + ".robots", p)) {
        if (k >= robots) {
          p.add(h["robots"], path + ".robots",
                "robot " + std::to_string(k) + " is not in the run (its robots are 0.." +
                    std::to_string(robots - 1) + ")");
          break;
        }
        const auto [at, fresh] = owner.emplace(k, i);
        if (!fresh) {
          const Host& other = inv.hosts[at->second];
          p.add(
              h["robots"], path + ".robots",
              "robot " + std::to_string(k) + " is already on host " +
                  (other.name.empty() ? "hosts[" + std::to_string(at->second) + "]" : other.name) +
                  " (line " + std::to_string(other.line) + ")");
        } else {
          host.robots.push_back(k);
        }
      }
      std::sort(host.robots.begin(), host.robots.end());
    }
    inv.hosts.push_back(host);
  }
  std::vector<int> missing;
  for (int k = 0; k < robots; ++k) {
    if (!owner.count(k)) missing.push_back(k);
  }
  if (!missing.empty()) {
    p.add(hosts, "hosts",
          std::string(missing.size() == 1 ? "robot " : "robots ") + ranges(missing) +
              (missing.size() == 1 ? " is" : " are") +
              " on no host (each robot on exactly one host's robots)");
  }
  // world and bridge: a host name; the world's host by default when there is one host.
  auto role = [&](const char* key, std::size_t fallback, bool has_fallback) -> std::size_t {
    const YAML::Node n = root[key];
    if (!n.IsDefined()) {
      if (!has_fallback) p.add(root, key, "missing: the name of the host that runs it");
      return fallback;
    }
    const std::string host = p.text(n, key);
    const auto it = by_name.find(host);
    if (!host.empty() && it == by_name.end()) p.add(n, key, "no host is named " + host);
    return it == by_name.end() ? fallback : it->second;
  };
  inv.world = role("world", 0, inv.hosts.size() == 1);
  inv.bridge = role("bridge", inv.world, true);
  const Host& world = inv.hosts[inv.world];
  if (inv.hosts.size() > 1 && world.address.empty()) {
    p.add(world.line, "hosts[" + std::to_string(inv.world) + "].address",
          "the world's host needs the address the other hosts reach it at (its discovery "
          "server listens there)");
  }
  if (!p.list().empty()) throw InventoryError(p.list());
  inv.robot_host.resize(static_cast<std::size_t>(robots));
  for (const auto& [k, i] : owner) inv.robot_host[static_cast<std::size_t>(k)] = i;
  return inv;
}

}  // namespace

Inventory parse_inventory(const std::string& yaml_text, const std::string& name, int robots,
                          const std::string& local_bin) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw InventoryError(
        {name + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg});
  }
  try {
    return read_inventory(root, name, robots, local_bin);
  } catch (const YAML::Exception& e) {
    throw InventoryError({name + (e.mark.is_null() ? "" : ":" + std::to_string(e.mark.line + 1)) +
                          ": cannot read this inventory: " + e.msg});
  }
}

Inventory load_inventory(const std::string& path, int robots, const std::string& local_bin) {
  std::ifstream in(path);
  if (!in) throw InventoryError({path + ": cannot open the hosts file"});
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_inventory(ss.str(), path, robots, local_bin);
}

std::string remote_script(const std::vector<std::string>& argv) {
  // fd 3: ssh's stdout (the log); 1 and 2: ssh's stderr; 4: ssh's stdin, for the watcher only
  // (an asynchronous command's stdin is /dev/null unless redirected). The watcher holds none of
  // ssh's output streams, so a finished process ends the session at once, and it stops its cat
  // when it is told to go.
  return "exec 3>&1 1>&2 4<&0; " + shell_line(argv) +
         " 4<&- </dev/null & p=$!; "
         "{ trap 'kill $c; exit 0' TERM; cat <&4 >/dev/null 2>&1 & c=$!; wait $c; "
         "kill -TERM $p; } >/dev/null 2>&1 3>&- & w=$!; "
         "exec 4<&-; wait $p; r=$?; kill $w 2>/dev/null; exit $r";
}

std::vector<std::string> command_on(const Host& host, const std::vector<std::string>& argv) {
  std::vector<std::string> out;
  switch (host.reach.kind) {
    case HostReach::Kind::kLocal:
      return argv;
    case HostReach::Kind::kPrefix:
      out = host.reach.prefix;
      out.insert(out.end(), argv.begin(), argv.end());
      return out;
    case HostReach::Kind::kSsh:
      out = host.reach.ssh_command;
      // ssh joins its remaining words with spaces for the remote login shell: one word, a
      // POSIX sh command line, keeps every argument as it is.
      out.insert(out.end(), {host.reach.ssh_target, "sh -c " + shell_word(remote_script(argv))});
      return out;
  }
  return argv;
}

std::vector<std::string> shell_on(const Host& host, const std::string& script) {
  if (host.reach.kind == HostReach::Kind::kSsh) {
    std::vector<std::string> out = host.reach.ssh_command;
    out.insert(out.end(), {host.reach.ssh_target, "sh -c " + shell_word(script)});
    return out;
  }
  std::vector<std::string> out = host.reach.prefix;
  out.insert(out.end(), {"sh", "-c", script});
  return out;
}

}  // namespace swarm
