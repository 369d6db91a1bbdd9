// One JSON object read strictly (presets, configs a user edits): every key
// the object holds must be asked for (finish() names the first unknown one),
// required keys must be present, and each value must have the type asked
// for. A number with a fraction is no integer (2.5 is refused, not cut to 2;
// 2.0 is read as 2), a negative number is no unsigned one, a number is no
// boolean and no string. Errors are funphase::Error "<where>.<key>: <problem>";
// a caller that knows the file wraps them in InputError (read_naming_file,
// below).
//
//   JsonObjectReader r(j, "train");
//   r.required("steps", o.steps);
//   r.optional("lr", o.lr);      // keeps o.lr when absent
//   r.finish();
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"

namespace funphase {

class JsonObjectReader {
 public:
  // Throws when `object` is not a JSON object. `object` must outlive the reader.
  JsonObjectReader(const nlohmann::json& object, std::string where) : object_(object), where_(std::move(where)) {
    if (!object_.is_object()) throw Error(where_ + ": expected a JSON object, got " + object_.type_name());
  }

  template <class T>
  void required(const char* key, T& out) {
    if (!object_.contains(key)) throw Error(where_ + "." + key + ": missing key");
    optional(key, out);
  }

  template <class T>
  void optional(const char* key, T& out) {
    asked_.insert(key);
    auto it = object_.find(key);
    if (it != object_.end()) convert(key, *it, out);
  }

  // Throws "<where>.<key>: unknown key<hint>" for the first key never asked for.
  void finish(const std::string& hint = "") const {
    for (const auto& item : object_.items()) {
      if (!asked_.count(item.key())) throw Error(where_ + "." + item.key() + ": unknown key" + hint);
    }
  }

 private:
  [[noreturn]] void wrong(const char* key, const nlohmann::json& v, const char* expected) const {
    throw Error(where_ + "." + key + ": expected " + expected + ", got " + v.dump());
  }

  template <class T>
  void convert(const char* key, const nlohmann::json& v, T& out) const {
    if constexpr (std::is_same_v<T, bool>) {
      if (!v.is_boolean()) wrong(key, v, "true or false");
      out = v.get<bool>();
    } else if constexpr (std::is_integral_v<T>) {
      if (!v.is_number()) wrong(key, v, "an integer");
      const double d = v.get<double>();
      if (v.is_number_float() && (!std::isfinite(d) || d != std::floor(d))) wrong(key, v, "an integer");
      if constexpr (std::is_unsigned_v<T>) {
        if (d < 0 || (v.is_number_integer() && !v.is_number_unsigned())) wrong(key, v, "a non-negative integer");
      }
      if (d < static_cast<double>(std::numeric_limits<T>::lowest()) ||
          d > static_cast<double>(std::numeric_limits<T>::max())) {
        wrong(key, v, "an integer in range");
      }
      out = v.is_number_float() ? static_cast<T>(d) : v.get<T>();
    } else if constexpr (std::is_floating_point_v<T>) {
      if (!v.is_number()) wrong(key, v, "a number");
      out = v.get<T>();
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!v.is_string()) wrong(key, v, "a string");
      out = v.get<std::string>();
    } else {
      try {
        out = v.get<T>();
      } catch (const nlohmann::json::exception& e) {
        throw Error(where_ + "." + key + ": " + e.what());
      }
    }
  }

  const nlohmann::json& object_;
  std::string where_;
  std::set<std::string> asked_;
};

// One check of a value read from `source` (the validate() of a config):
// throws InputError(source, 0, "<key>: <problem>") unless `ok`.
inline void require_value(bool ok, const std::string& source, const std::string& key, const std::string& problem) {
  if (!ok) throw InputError(source, 0, key + ": " + problem);
}

// Runs `read` (which parses something read from `file`) and makes every error
// it throws name the file: an InputError, which names its own, passes as it
// is; a funphase::Error (the strict reader's "<where>.<key>: <problem>")
// becomes InputError(file, 0, its text); a JSON library error becomes
// InputError(file, 0, "<what>: <its text>"), `what` saying what was being read
// ("malformed controller run config"). Returns what `read` returns.
template <class Read>
decltype(auto) read_naming_file(const std::string& file, const std::string& what, Read&& read) {
  try {
    return read();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file, 0, what + ": " + e.what());
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(file, 0, e.what());
  }
}

}  // namespace funphase
