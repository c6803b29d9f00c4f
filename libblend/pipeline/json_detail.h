#pragma once
// Internals of the JSON serializers (libblend/pipeline/json.h): strict
// readers and the macros that define to_json / from_json of an options
// struct from its field list and of an enum from its name table. For the
// library's own .cpp files; includes <nlohmann/json.hpp>.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <utility>

#include "libblend/core/errors.h"

namespace blend {

namespace json_detail {

using json = nlohmann::json;

// ---- reading options ---------------------------------------------------------

// The path of a nested error: "arap" + "tolerance" → "arap.tolerance".
inline std::string join(const std::string& key, const std::string& inner) {
  return inner.empty() ? key : key + "." + inner;
}

template <std::size_t N>
void check_object(const json& j, const char* const (&keys)[N]) {
  if (!j.is_object()) throw InvalidOption("", "expected an object, got " + j.dump());
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) {
      std::string list;
      for (const char* k : keys) list += (list.empty() ? "" : ", ") + std::string(k);
      throw InvalidOption(it.key(), "unknown option (known here: " + list + ")");
    }
  }
}

// Reads j[key] into `field` in place (a nested struct keeps the defaults its
// parent gave it for the keys that j does not name).
template <typename T>
void read(const json& j, const char* key, T& field) {
  const auto it = j.find(key);
  if (it == j.end()) return;
  // null is how the results' to_json writes NaN: it reads back as NaN (the
  // options' checks reject it where NaN means nothing).
  if constexpr (std::is_floating_point_v<T>) {
    if (it->is_null()) {
      field = std::numeric_limits<T>::quiet_NaN();
      return;
    }
  }
  try {
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      if (it->is_number_float()) {
        const double d = it->template get<double>();
        if (d != std::floor(d)) throw InvalidOption("", "expected an integer, got " + it->dump());
      }
      if (!it->is_number()) throw InvalidOption("", "expected an integer, got " + it->dump());
    }
    it->get_to(field);
  } catch (const InvalidOption& e) {
    throw InvalidOption(join(key, e.option()), e.reason());
  } catch (const json::exception& e) {
    throw InvalidOption(key, "wrong type (" + it->dump() + "): " + e.what());
  }
}

template <typename E, std::size_t N>
void enum_to(json& j, E e, const std::pair<E, const char*> (&table)[N]) {
  for (const auto& [value, name] : table)
    if (value == e) {
      j = name;
      return;
    }
  j = nullptr;
}

template <typename E, std::size_t N>
void enum_from(const json& j, E& e, const std::pair<E, const char*> (&table)[N]) {
  std::string list;
  for (const auto& [value, name] : table) {
    if (j.is_string() && j.get<std::string>() == name) {
      e = value;
      return;
    }
    list += (list.empty() ? "" : ", ") + std::string(name);
  }
  throw InvalidOption("", "expected one of " + list + ", got " + j.dump());
}

}  // namespace json_detail

}  // namespace blend

// Fixed-size double vectors (a reference direction, a UV corner) as JSON
// arrays of N numbers.
namespace nlohmann {
template <int N>
struct adl_serializer<Eigen::Matrix<double, N, 1>> {
  static void to_json(json& j, const Eigen::Matrix<double, N, 1>& v) {
    j = json::array();
    for (int i = 0; i < N; ++i) j.push_back(v[i]);
  }
  static void from_json(const json& j, Eigen::Matrix<double, N, 1>& v) {
    if (!j.is_array() || j.size() != std::size_t(N))
      throw blend::InvalidOption("", "expected an array of " + std::to_string(N) +
                                         " numbers, got " + j.dump());
    for (int i = 0; i < N; ++i) {
      if (!j[std::size_t(i)].is_number())
        throw blend::InvalidOption("", "expected an array of " + std::to_string(N) +
                                           " numbers, got " + j.dump());
      v[i] = j[std::size_t(i)].template get<double>();
    }
  }
};
}  // namespace nlohmann

namespace blend {

#define BLEND_FIELD_TO(f) j[#f] = v.f;
#define BLEND_FIELD_FROM(f) ::blend::json_detail::read(j, #f, v.f);
#define BLEND_FIELD_NAME(f) #f,
// to_json / from_json of an options struct from its field list.
#define BLEND_DEFINE_OPTIONS(Type, ...)                                                \
  void to_json(nlohmann::json& j, const Type& v) {                                               \
    j = nlohmann::json::object();                                                                \
    NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(BLEND_FIELD_TO, __VA_ARGS__))             \
  }                                                                                    \
  void from_json(const nlohmann::json& j, Type& v) {                                             \
    static const char* const keys[] = {                                                \
        NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(BLEND_FIELD_NAME, __VA_ARGS__))};     \
    ::blend::json_detail::check_object(j, keys);                                       \
    NLOHMANN_JSON_EXPAND(NLOHMANN_JSON_PASTE(BLEND_FIELD_FROM, __VA_ARGS__))           \
  }
// to_json / from_json of an enum from its {value, "name"} table.
#define BLEND_DEFINE_ENUM(Type, ...)                                       \
  void to_json(nlohmann::json& j, const Type& e) {                                   \
    static const std::pair<Type, const char*> table[] = {__VA_ARGS__};     \
    ::blend::json_detail::enum_to(j, e, table);                            \
  }                                                                        \
  void from_json(const nlohmann::json& j, Type& e) {                                 \
    static const std::pair<Type, const char*> table[] = {__VA_ARGS__};     \
    ::blend::json_detail::enum_from(j, e, table);                          \
  }

}  // namespace blend
