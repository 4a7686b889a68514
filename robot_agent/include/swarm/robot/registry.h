#pragma once
// One registry for whatever a scenario names (controllers, measures): name -> factory, filled
// with the built-in table on first use and by register calls (a study's or a test's) after.

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace swarm {

/// A thread-safe table of factories of `T` by scenario name.
template <typename T>
class Registry {
 public:
  using Factory = std::function<std::unique_ptr<T>()>;
  using Table = std::map<std::string, Factory>;

  /// A factory of `Derived`, default-constructed (a line of a built-in table).
  template <typename Derived>
  static Factory factory() {
    return [] { return std::make_unique<Derived>(); };
  }

  explicit Registry(Table built_in) : factories_(std::move(built_in)) {}

  /// A new `T` by name; nullptr when the name is unknown.
  std::unique_ptr<T> make(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = factories_.find(name);
    return it == factories_.end() ? nullptr : it->second();
  }
  /// True when `name` is registered.
  bool has(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return factories_.count(name) != 0;
  }
  /// Every registered name, sorted.
  std::vector<std::string> names() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    for (const auto& entry : factories_) out.push_back(entry.first);
    return out;
  }
  /// Adds `factory` under `name`; false (and no change) when the name is taken.
  bool add(const std::string& name, Factory factory) {
    std::lock_guard<std::mutex> lock(mutex_);
    return factories_.emplace(name, std::move(factory)).second;
  }

 private:
  mutable std::mutex mutex_;
  Table factories_;
};

}  // namespace swarm
