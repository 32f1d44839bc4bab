#ifndef BRECCIA_EXAMPLES_INPUT_HPP
#define BRECCIA_EXAMPLES_INPUT_HPP

// Input files of the example programs: JSON (nlohmann-json) in which every physical value carries its
// unit, as a string "25 mm", "4 MPa", "16 m/s", "1 mPa s". A reader checks each field's type, unit and
// range as it takes it, and at the end rejects every key it did not take, suggesting the nearest valid
// name. Every message names the file and the key's path (holes[1].diameter), the value and what is
// allowed, as an InputError.
//
//     const json j = ex::read_json_file(path);
//     ex::InputObject root(j, path.string());
//     const double sigma_x = root.quantity("sigma_x", ex::stress, 0.0, 200e6);   // Pa
//     const auto holes = root.array("holes", 1, 8);
//     root.finish();                                                           // unknown keys

#include "common/cli.hpp"

#include <breccia/core/error.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace breccia::examples {

/// A physical dimension and the units an input may give it in, each with its factor to SI.
struct Dimension {
  const char* name;  ///< "length", for messages
  std::vector<std::pair<std::string, double>> units;
  [[nodiscard]] std::string unit_list() const {
    std::string out;
    for (std::size_t k = 0; k < units.size(); ++k) {
      out += (k == 0 ? "" : ", ") + units[k].first;
    }
    return out;
  }
};

inline const Dimension length{"length", {{"m", 1.0}, {"cm", 1e-2}, {"mm", 1e-3}, {"um", 1e-6}}};
inline const Dimension stress{"stress", {{"Pa", 1.0}, {"kPa", 1e3}, {"MPa", 1e6}, {"GPa", 1e9}}};
inline const Dimension speed{"speed", {{"m/s", 1.0}, {"mm/s", 1e-3}}};
inline const Dimension duration{"time", {{"s", 1.0}, {"ms", 1e-3}, {"us", 1e-6}}};
inline const Dimension density{"density", {{"kg/m^3", 1.0}, {"g/cm^3", 1e3}}};
inline const Dimension viscosity{"viscosity", {{"Pa s", 1.0}, {"mPa s", 1e-3}}};
inline const Dimension angle{"angle", {{"deg", 3.14159265358979323846 / 180.0}, {"rad", 1.0}}};
inline const Dimension volume{"volume", {{"m^3", 1.0}, {"l", 1e-3}, {"ml", 1e-6}}};
inline const Dimension permeability{"permeability", {{"m^2", 1.0}, {"darcy", 9.869233e-13}, {"mD", 9.869233e-16}}};
inline const Dimension volume_rate{"volume rate", {{"m^3/s", 1.0}, {"l/s", 1e-3}, {"ml/s", 1e-6}}};

/// The range a value must lie in; lo or hi open when the flags say so.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  [[nodiscard]] bool holds(double v) const noexcept {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  [[nodiscard]] std::string text(double scale, const std::string& unit) const {
    const auto bound = [&](double b) {
      return std::isinf(b) ? std::string(b < 0 ? "-inf" : "inf") : breccia::detail::format_number(b / scale) + (unit.empty() ? "" : " " + unit);
    };
    std::string out(lo_open ? "(" : "[");  // appended piece by piece: GCC 12 warns (-Wrestrict) on the + chain
    out.append(bound(lo)).append(", ").append(bound(hi)).append(hi_open ? ")" : "]");
    return out;
  }
};
/// (lo, hi]: above lo, up to hi.
[[nodiscard]] inline Range above(double lo, double hi = std::numeric_limits<double>::infinity()) {
  return {lo, hi, true, false};
}
/// [lo, hi].
[[nodiscard]] inline Range between(double lo, double hi) { return {lo, hi, false, false}; }

/// A JSON file parsed, or an InputError naming the file and where its syntax fails.
[[nodiscard]] inline nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) {
    throw InputError("breccia: input file " + path.string() + " cannot be opened");
  }
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError("breccia: input file " + path.string() + " is not valid JSON: " + e.what());
  }
}

/// One JSON object of an input file, read key by key.
class InputObject {
 public:
  /// `source` names the file in messages; `path` is this object's key path ("" at the top).
  InputObject(const nlohmann::json& j, std::string source, std::string path = "")
      : j_(j), source_(std::move(source)), path_(std::move(path)) {
    if (!j_.is_object()) {
      fail_here("must be an object {...}, not " + describe(j_));
    }
  }

  /// A physical value, given as "<number> <unit>" in one of the dimension's units; returned in SI.
  /// Without a default the key is required.
  [[nodiscard]] double quantity(const std::string& key, const Dimension& d, const Range& range,
                                std::optional<double> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    const std::string where = path_of(key);
    if (!v->is_string()) {
      fail(where, "= " + describe(*v) + " needs a unit: give it as a string, \"<number> <unit>\", with the unit one of " +
                      d.unit_list());
    }
    const std::string text = v->get<std::string>();
    std::size_t used = 0;
    double number = 0.0;
    try {
      number = std::stod(text, &used);
    } catch (const std::out_of_range&) {
      fail(where, "= \"" + text + "\" is a number beyond the range of double precision");
    } catch (const std::exception&) {
      fail(where, "= \"" + text + "\" does not start with a number (expected \"<number> <unit>\", the unit one of " +
                      d.unit_list() + ")");
    }
    std::string unit = text.substr(used);
    unit.erase(0, unit.find_first_not_of(' '));
    unit.erase(unit.find_last_not_of(' ') + 1);
    if (unit.empty()) {
      fail(where, "= \"" + text + "\" has no unit; a " + d.name + " needs one of " + d.unit_list());
    }
    double scale = 0.0;
    std::vector<std::string> names;
    for (const auto& [name, factor] : d.units) {
      names.push_back(name);
      if (name == unit) {
        scale = factor;
      }
    }
    if (scale == 0.0) {
      fail(where, "= \"" + text + "\": '" + unit + "' is not a unit of " + d.name + " (" + d.unit_list() + ")" +
                      did_you_mean(unit, names));
    }
    const double si = number * scale;
    if (!range.holds(si)) {
      fail(where, "= \"" + text + "\" is outside the allowed range " + range.text(scale, unit));
    }
    return si;
  }

  /// A pure number (no unit).
  [[nodiscard]] double number(const std::string& key, const Range& range, std::optional<double> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    if (!v->is_number()) {
      fail(path_of(key), "= " + describe(*v) + " must be a number");
    }
    const double value = v->get<double>();
    if (!range.holds(value)) {
      fail(path_of(key), "= " + breccia::detail::format_number(value) + " is outside the allowed range " + range.text(1.0, ""));
    }
    return value;
  }

  /// A whole number in [lo, hi].
  [[nodiscard]] long long integer(const std::string& key, long long lo, long long hi,
                                  std::optional<long long> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    if (!v->is_number_integer()) {
      fail(path_of(key), "= " + describe(*v) + " must be a whole number");
    }
    if (v->is_number_unsigned() && v->get<unsigned long long>() > static_cast<unsigned long long>(hi)) {
      fail(path_of(key), "= " + v->dump() + " is outside the allowed range [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "]");
    }
    const long long value = v->get<long long>();
    if (value < lo || value > hi) {
      fail(path_of(key), "= " + std::to_string(value) + " is outside the allowed range [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "]");
    }
    return value;
  }

  [[nodiscard]] bool flag(const std::string& key, std::optional<bool> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    if (!v->is_boolean()) {
      fail(path_of(key), "= " + describe(*v) + " must be true or false");
    }
    return v->get<bool>();
  }

  /// One of the allowed words.
  [[nodiscard]] std::string choice(const std::string& key, const std::vector<std::string>& allowed,
                                   std::optional<std::string> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    std::string list;
    for (std::size_t k = 0; k < allowed.size(); ++k) {
      list += (k == 0 ? "'" : ", '") + allowed[k] + "'";
    }
    if (!v->is_string()) {
      fail(path_of(key), "= " + describe(*v) + " must be one of " + list);
    }
    const std::string word = v->get<std::string>();
    if (std::find(allowed.begin(), allowed.end(), word) == allowed.end()) {
      fail(path_of(key), "= \"" + word + "\" is not one of " + list + did_you_mean(word, allowed));
    }
    return word;
  }

  /// Free text (a case's name, say), at most max_length characters.
  [[nodiscard]] std::string text(const std::string& key, std::size_t max_length,
                                 std::optional<std::string> fallback = std::nullopt) {
    const nlohmann::json* v = take(key, fallback.has_value());
    if (v == nullptr) {
      return *fallback;
    }
    if (!v->is_string()) {
      fail(path_of(key), "= " + describe(*v) + " must be a string");
    }
    std::string s = v->get<std::string>();
    if (s.empty() || s.size() > max_length) {
      fail(path_of(key), "= \"" + s.substr(0, 40) + "\" must have 1 to " + std::to_string(max_length) + " characters");
    }
    return s;
  }

  /// A nested object; absent and optional: an empty one (its fields take their defaults).
  [[nodiscard]] InputObject object(const std::string& key, bool required = true) {
    const nlohmann::json* v = take(key, !required);
    return InputObject(v == nullptr ? empty() : *v, source_, path_of(key));
  }

  /// An array of objects with between min_count and max_count entries.
  [[nodiscard]] std::vector<InputObject> array(const std::string& key, std::size_t min_count, std::size_t max_count) {
    const nlohmann::json* v = take(key, false);
    if (!v->is_array()) {
      fail(path_of(key), "= " + describe(*v) + " must be an array [...]");
    }
    if (v->size() < min_count || v->size() > max_count) {
      fail(path_of(key), "has " + std::to_string(v->size()) + " entries; allowed: " + std::to_string(min_count) + " to " +
                             std::to_string(max_count));
    }
    std::vector<InputObject> out;
    for (std::size_t k = 0; k < v->size(); ++k) {
      out.emplace_back((*v)[k], source_, path_of(key) + "[" + std::to_string(k) + "]");
    }
    return out;
  }

  [[nodiscard]] bool has(const std::string& key) const { return j_.contains(key); }

  /// Rejects the keys not taken, naming the nearest one that was asked for. Call after reading all.
  void finish() const {
    std::vector<std::string> known(asked_.begin(), asked_.end());
    for (const auto& item : j_.items()) {
      if (asked_.count(item.key()) == 0) {
        fail(path_of(item.key()), "is not a known key" + did_you_mean(item.key(), known) +
                                      (known.empty() ? "" : " (known here: " + join(known) + ")"));
      }
    }
  }

  [[nodiscard]] const std::string& path() const noexcept { return path_; }

  /// Throws InputError "breccia: <file>: <key path> <what>".
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError("breccia: " + source_ + ": " + where + " " + what);
  }

 private:
  static const nlohmann::json& empty() {
    static const nlohmann::json e = nlohmann::json::object();
    return e;
  }
  [[noreturn]] void fail_here(const std::string& what) const { fail(path_.empty() ? "the top level" : path_, what); }

  const nlohmann::json* take(const std::string& key, bool optional) {
    asked_.insert(key);
    const auto found = j_.find(key);
    if (found == j_.end()) {
      if (optional) {
        return nullptr;
      }
      std::vector<std::string> present;
      for (const auto& item : j_.items()) {
        present.push_back(item.key());
      }
      fail(path_of(key), "is missing" + did_you_mean(key, present));
    }
    return &*found;
  }

  [[nodiscard]] std::string path_of(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  [[nodiscard]] static std::string describe(const nlohmann::json& v) {
    std::string text = v.dump();
    if (text.size() > 40) {
      text = text.substr(0, 37) + "...";
    }
    return text + " (" + v.type_name() + ")";
  }
  [[nodiscard]] static std::string join(const std::vector<std::string>& words) {
    std::string out;
    for (std::size_t k = 0; k < words.size(); ++k) {
      out += (k == 0 ? "" : ", ") + words[k];
    }
    return out;
  }

  const nlohmann::json& j_;
  std::string source_;
  std::string path_;
  std::set<std::string> asked_;
};

}  // namespace breccia::examples

#endif  // BRECCIA_EXAMPLES_INPUT_HPP
