#include "options/options.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace impsph::options {

std::string format(const Value& v) {
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (const auto* i = std::get_if<long long>(&v)) return std::to_string(*i);
  if (const auto* d = std::get_if<double>(&v)) return fmt::format("{}", *d);
  return std::get<std::string>(v);
}

namespace {

std::string names(const std::vector<std::string>& choices) {
  std::string s;
  for (const auto& c : choices) s += (s.empty() ? "" : ", ") + c;
  return s;
}

}  // namespace

Value parse(const std::string& option, Kind kind, const std::vector<std::string>& choices, long long min_integer,
            long long max_integer, const std::string& text) {
  auto fail = [&](const std::string& what) -> Value {
    throw std::invalid_argument(option + " " + what + " (got '" + text + "')");
  };
  // A leading '+' is accepted; anything else must be the whole number.
  const char* begin = text.data() + (!text.empty() && text[0] == '+' ? 1 : 0);
  const char* end = text.data() + text.size();
  switch (kind) {
    case Kind::flag: return Value(true);
    case Kind::text: return Value(text);
    case Kind::choice:
      for (const auto& c : choices)
        if (c == text) return Value(text);
      return fail("must be one of " + names(choices));
    case Kind::integer: {
      long long v = 0;
      const auto [ptr, ec] = std::from_chars(begin, end, v, 10);
      if (ec == std::errc::result_out_of_range || (ec == std::errc() && ptr == end && (v < min_integer || v > max_integer)))
        return fail(fmt::format("is out of range [{}, {}]", min_integer, max_integer));
      if (ec != std::errc() || ptr != end || begin == end) return fail("must be an integer");
      return Value(v);
    }
    case Kind::real: {
      double v = 0;
      const auto [ptr, ec] = std::from_chars(begin, end, v, std::chars_format::general);
      if (ec == std::errc::result_out_of_range) return fail("is out of the range of a double");
      if (ec != std::errc() || ptr != end || begin == end) return fail("must be a number");
      return Value(v);
    }
  }
  return fail("has an unknown kind");
}

nlohmann::json to_json(const Value& v) {
  if (const auto* b = std::get_if<bool>(&v)) return *b;
  if (const auto* i = std::get_if<long long>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v)) {
    if (std::isfinite(*d)) return *d;
    return std::isnan(*d) ? "nan" : (*d > 0 ? "inf" : "-inf");
  }
  return std::get<std::string>(v);
}

Value from_json(const std::string& key, Kind kind, const nlohmann::json& j) {
  auto fail = [&]() -> Value { throw std::invalid_argument("run configuration: '" + key + "' has the wrong type"); };
  switch (kind) {
    case Kind::flag: return j.is_boolean() ? Value(j.get<bool>()) : fail();
    case Kind::integer: return j.is_number_integer() ? Value(j.get<long long>()) : fail();
    case Kind::real:
      if (j.is_number()) return Value(j.get<double>());
      if (j.is_string()) {
        const std::string s = j.get<std::string>();
        if (s == "inf") return Value(std::numeric_limits<double>::infinity());
        if (s == "-inf") return Value(-std::numeric_limits<double>::infinity());
        if (s == "nan") return Value(std::numeric_limits<double>::quiet_NaN());
      }
      return fail();
    case Kind::text:
    case Kind::choice: return j.is_string() ? Value(j.get<std::string>()) : fail();
  }
  return fail();
}

}  // namespace impsph::options
