#pragma once
// Option tables. Every module describes its settings once, as rows over its own settings struct:
// the name, the member (so the default is the struct's initialiser), the checks, the help text
// and whether a restart may change it. The command line, the JSON in summary.json and in
// checkpoints, and validation are all driven by these rows; nothing else lists an option.
//
// Values cross the table as Value (bool, integer, real or text); parse() reads the command
// line's text strictly (decimal integers only: "024" is 24, "2.5" is not an integer).
#include <climits>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace impsph::options {

using Value = std::variant<bool, long long, double, std::string>;

enum class Kind { flag, integer, real, text, choice };

// The text of a value as users see it (help defaults, messages): 0.1, 1e-08, inf, true.
std::string format(const Value& v);

template <class T>
T value_as(const Value& v) {
  if constexpr (std::is_same_v<T, bool>)
    return std::get<bool>(v);
  else if constexpr (std::is_integral_v<T>)
    return T(std::get<long long>(v));
  else if constexpr (std::is_floating_point_v<T>)
    return T(std::get<double>(v));
  else
    return std::get<std::string>(v);
}

template <class S>
struct Row {
  std::string name;  // --name on the command line, name with '-' as '_' in JSON
  std::string help;
  Kind kind = Kind::real;
  std::vector<std::string> choices;  // Kind::choice
  long long min_integer = LLONG_MIN, max_integer = LLONG_MAX;  // the member type's range
  bool positional = false;
  bool restart_may_change = false;
  // Added after checkpoints were first written: an older checkpoint has no value for it, and its
  // restart takes the default (which must be what that version did).
  bool added_later = false;
  std::function<Value(const S&)> get;
  std::function<void(S&, const Value&)> set;
  std::vector<std::function<std::string(const S&)>> checks;  // each: "" or what is wrong
  // Checks of an option set explicitly only (e.g. one scene's option given with another scene).
  std::vector<std::function<std::string(const S&)>> given_checks;

  std::string flag() const { return positional ? name : "--" + name; }
  std::string key() const {
    std::string k = name;
    for (char& c : k)
      if (c == '-') c = '_';
    return k;
  }

  // The value must satisfy ok; otherwise "--name must <what> (got V)".
  template <class T>
  Row& require(std::function<bool(T)> ok, std::string what) {
    checks.push_back([g = get, ok, what, f = flag()](const S& s) -> std::string {
      const Value v = g(s);
      return ok(value_as<T>(v)) ? std::string() : f + " must " + what + " (got " + format(v) + ")";
    });
    return *this;
  }
  // A check on the whole struct, for rules that involve other options; message() says what is wrong.
  Row& check(std::function<bool(const S&)> ok, std::function<std::string(const S&)> message) {
    checks.push_back([ok, message](const S& s) { return ok(s) ? std::string() : message(s); });
    return *this;
  }
  // A check that applies when the option is given explicitly: message() is "" or what is wrong.
  Row& when_given(std::function<std::string(const S&)> message) {
    given_checks.push_back(std::move(message));
    return *this;
  }
  Row& restartable() {
    restart_may_change = true;
    return *this;
  }
  Row& later_addition() {
    added_later = true;
    return *this;
  }
};

template <class S>
using Table = std::vector<Row<S>>;

// Rows for a member of S.
template <class S, class T>
Row<S> number(std::string name, T S::*member, std::string help) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>);
  Row<S> r;
  r.name = std::move(name);
  r.help = std::move(help);
  if constexpr (std::is_integral_v<T>) {
    r.kind = Kind::integer;
    r.min_integer = (long long)std::numeric_limits<T>::min();
    r.max_integer = (long long)std::numeric_limits<T>::max();
    r.get = [member](const S& s) { return Value((long long)(s.*member)); };
    r.set = [member](S& s, const Value& v) { s.*member = T(std::get<long long>(v)); };
  } else {
    r.kind = Kind::real;
    r.get = [member](const S& s) { return Value(double(s.*member)); };
    r.set = [member](S& s, const Value& v) { s.*member = T(std::get<double>(v)); };
  }
  return r;
}

template <class S>
Row<S> flag(std::string name, bool S::*member, std::string help) {
  Row<S> r;
  r.name = std::move(name);
  r.help = std::move(help);
  r.kind = Kind::flag;
  r.get = [member](const S& s) { return Value(s.*member); };
  r.set = [member](S& s, const Value& v) { s.*member = std::get<bool>(v); };
  return r;
}

template <class S>
Row<S> text(std::string name, std::string S::*member, std::string help) {
  Row<S> r;
  r.name = std::move(name);
  r.help = std::move(help);
  r.kind = Kind::text;
  r.get = [member](const S& s) { return Value(s.*member); };
  r.set = [member](S& s, const Value& v) { s.*member = std::get<std::string>(v); };
  return r;
}

// One of a fixed set of names. T is an enum (with its names) or a std::string (the names are a
// registry's, e.g. the schemes).
template <class S, class T>
Row<S> choice(std::string name, T S::*member, std::vector<std::pair<std::string, T>> names, std::string help) {
  Row<S> r;
  r.name = std::move(name);
  r.help = std::move(help);
  r.kind = Kind::choice;
  for (const auto& [n, v] : names) r.choices.push_back(n);
  r.get = [member, names](const S& s) {
    for (const auto& [n, v] : names)
      if (v == s.*member) return Value(n);
    return Value(std::string("?"));
  };
  r.set = [member, names](S& s, const Value& v) {
    for (const auto& [n, e] : names)
      if (n == std::get<std::string>(v)) s.*member = e;
  };
  return r;
}

// The names of a registry's entries (each with a `name`), in its order.
template <class Entries>
std::vector<std::string> names_of(const Entries& entries) {
  std::vector<std::string> n;
  for (const auto& e : entries) n.push_back(e.name);
  return n;
}

inline std::vector<std::pair<std::string, std::string>> same_names(const std::vector<std::string>& names) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& n : names) out.emplace_back(n, n);
  return out;
}

// The rows of a sub-struct, seen from the struct that holds it.
template <class Root, class S>
Table<Root> bind(const Table<S>& rows, S Root::*sub) {
  Table<Root> out;
  for (const Row<S>& r : rows) {
    Row<Root> b;
    b.name = r.name;
    b.help = r.help;
    b.kind = r.kind;
    b.choices = r.choices;
    b.min_integer = r.min_integer;
    b.max_integer = r.max_integer;
    b.positional = r.positional;
    b.restart_may_change = r.restart_may_change;
    b.added_later = r.added_later;
    b.get = [g = r.get, sub](const Root& root) { return g(root.*sub); };
    b.set = [s = r.set, sub](Root& root, const Value& v) { s(root.*sub, v); };
    for (const auto& c : r.checks) b.checks.push_back([c, sub](const Root& root) { return c(root.*sub); });
    for (const auto& c : r.given_checks)
      b.given_checks.push_back([c, sub](const Root& root) { return c(root.*sub); });
    out.push_back(std::move(b));
  }
  return out;
}

// The command line's text as a value of the row's kind; throws std::invalid_argument naming
// the option and what was expected.
Value parse(const std::string& option, Kind kind, const std::vector<std::string>& choices, long long min_integer,
            long long max_integer, const std::string& text);

template <class S>
Value parse(const Row<S>& r, const std::string& text) {
  return parse(r.flag(), r.kind, r.choices, r.min_integer, r.max_integer, text);
}

// JSON of a value (reals that are not finite as the strings "inf", "-inf", "nan") and back;
// from_json throws std::invalid_argument for a value of the wrong type.
nlohmann::json to_json(const Value& v);
Value from_json(const std::string& key, Kind kind, const nlohmann::json& j);

// Every check of every row, in table order; throws std::invalid_argument with the first failure.
template <class S>
void validate(const Table<S>& rows, const S& s) {
  for (const Row<S>& r : rows)
    for (const auto& c : r.checks) {
      const std::string why = c(s);
      if (!why.empty()) throw std::invalid_argument(why);
    }
}

// The checks of a row that was given explicitly; throws std::invalid_argument with the first failure.
template <class S>
void validate_given(const Row<S>& r, const S& s) {
  for (const auto& c : r.given_checks) {
    const std::string why = c(s);
    if (!why.empty()) throw std::invalid_argument(why);
  }
}

}  // namespace impsph::options
