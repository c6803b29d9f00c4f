#pragma once
// A registry of named factories, the one mechanism behind every pluggable
// kind of libblend (linear solver backends, reconstruction methods).
//
// Built-in entries are added through the same add() as a user's, by a
// function that the owning module runs once, on first use of its registry
// (a function-local static), so the registry never depends on the order of
// static initializers and a built-in is no different from a plug-in.
//
// Rules shared by every kind:
//   * names are non-empty and unique; add() of an existing name replaces its
//     entry in place (its position in names() is kept) and returns false;
//     built-in entries are marked, and the owning module refuses to replace
//     or remove them, so a result labelled with a built-in name always comes
//     from that built-in;
//   * names() lists the entries in registration order (built-ins first);
//   * make() of an unknown name returns nullptr; the owning module turns that
//     into its own error, listing names();
//   * thread-safe: a mutex guards the entries; a factory is copied and called
//     under no lock.
#include <algorithm>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace blend::solvers {

/// `Info`: what the kind records about an entry besides its factory (e.g. a
/// description, whether a solver is direct). `Product`: the made object's
/// base class; `Args`: the factory's arguments.
template <typename Product, typename Info, typename... Args>
class Registry {
 public:
  using Factory = std::function<std::unique_ptr<Product>(Args...)>;

  /// Adds or replaces `name`. Returns true when the name is new. The caller
  /// validates `name` and `factory` (it knows which error type to throw).
  bool add(const std::string& name, Factory factory, Info info = {}, bool builtin = false) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& e : entries_) {
      if (e.name == name) {
        e.factory = std::move(factory);
        e.info = std::move(info);
        e.builtin = builtin;
        return false;
      }
    }
    entries_.push_back({name, std::move(factory), std::move(info), builtin});
    return true;
  }

  /// Whether `name` was added as a built-in.
  bool is_builtin(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& e : entries_)
      if (e.name == name) return e.builtin;
    return false;
  }

  /// Removes `name`; false when it was not registered.
  bool remove(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = std::find_if(entries_.begin(), entries_.end(),
                           [&](const Entry& e) { return e.name == name; });
    if (it == entries_.end()) return false;
    entries_.erase(it);
    return true;
  }

  bool contains(const std::string& name) const { return info(name).has_value(); }

  std::vector<std::string> names() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    out.reserve(entries_.size());
    for (const auto& e : entries_) out.push_back(e.name);
    return out;
  }

  std::optional<Info> info(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& e : entries_)
      if (e.name == name) return e.info;
    return std::nullopt;
  }

  /// The product of `name`'s factory, or nullptr for an unknown name.
  std::unique_ptr<Product> make(const std::string& name, Args... args) const {
    Factory factory;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& e : entries_)
        if (e.name == name) factory = e.factory;
    }
    if (!factory) return nullptr;
    return factory(std::forward<Args>(args)...);
  }

  /// "a, b, c": the names for an error message.
  std::string joined_names() const {
    std::string out;
    for (const std::string& n : names()) out += (out.empty() ? "" : ", ") + n;
    return out;
  }

 private:
  struct Entry {
    std::string name;
    Factory factory;
    Info info;
    bool builtin = false;
  };
  mutable std::mutex mutex_;
  std::vector<Entry> entries_;
};

}  // namespace blend::solvers
