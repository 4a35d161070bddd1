// One table of knobs: every parameter of a configuration declared once, as a row naming its key,
// kind, unit, range or choices, one-line doc and the field it sets. The YAML loader, the command
// line's flags, Python's tbe.Config, validation and tools/example_config.yaml all read the rows,
// so a key cannot be parsed, checked or documented in one place and forgotten in another.
//
// A row's default is the field's default member initialiser: get(Root{}).
//
// Values: KnobValue holds a real or a count as double, a flag as bool, a choice or a section (a
// YAML mapping, e.g. `scenario:`) as its text, a list as its numbers.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

namespace tbe {

enum class KnobKind {
  real,     // a finite number in range
  count,    // a whole number in range
  flag,     // true or false
  choice,   // one of `choices`
  list,     // `length` finite numbers, each in range
  section,  // a YAML mapping read by the row's own reader (its value: the mapping as YAML text)
};

// Closed [lo, hi] unless an end is open.
struct KnobRange {
  double lo = 0;
  double hi = 0;
  bool lo_open = false;
  bool hi_open = false;
};

inline KnobRange closed_range(double lo, double hi) {
  return {lo, hi, false, false};
}
inline KnobRange open_low_range(double lo, double hi) {
  return {lo, hi, true, false};
}
inline KnobRange open_range(double lo, double hi) {
  return {lo, hi, true, true};
}

using KnobValue = std::variant<double, bool, std::string, std::vector<double>>;

// What a row says about its key, whatever it configures.
struct KnobSpec {
  std::string_view key;
  KnobKind kind = KnobKind::real;
  std::string_view unit;                    // "m", "s", "N", "1/m", ... ("" for none)
  std::string_view doc;                     // one line
  KnobRange range{};                        // real, count, and every element of a list
  std::vector<std::string_view> choices{};  // choice
  std::size_t length = 0;                   // list
};

// A number as short as it reads back exactly ("0.004", "1e-06", "100000").
std::string number_text(double v);
// Why `v` is not a value of `spec` ("must be in (0, 0.01] s", ...), nothing if it is.
std::optional<std::string> knob_problem(const KnobSpec& spec, const KnobValue& v);
// The value as a YAML scalar or flow list ("0.004", "true", "lazy", "[0.03, 0.03, 0.3]"); a
// section's text as it is.
std::string format_knob_value(const KnobSpec& spec, const KnobValue& v);
// The range, choices or length in words, for help texts ("[1, 100000]", "lazy | naive").
std::string describe_knob_domain(const KnobSpec& spec);
// A value written on a command line: as in YAML ("0.05", "true", "naive", "[1, 2, 3]" or
// "1,2,3"). Throws InputError("must be ...") without the key; checks knob_problem too.
KnobValue parse_knob_text(const KnobSpec& spec, std::string_view text);

// One row: its spec and its field in Root.
template <class Root>
struct Knob {
  KnobSpec spec;
  std::function<KnobValue(const Root&)> get;
  // Sets the field; a section's reader throws InputError naming its own keys.
  std::function<void(Root&, const KnobValue&)> set;
};

template <class Root>
using KnobTable = std::vector<Knob<Root>>;

// The row of `key`, or nullptr.
template <class Root>
const Knob<Root>* find_knob(const KnobTable<Root>& table, std::string_view key) {
  for (const auto& k : table) {
    if (k.spec.key == key) return &k;
  }
  return nullptr;
}

// The rows of a table over a member of Root (e.g. the episode's rows inside a wider config).
template <class Root, class Part>
void append_knobs(KnobTable<Root>& out, const KnobTable<Part>& part, Part Root::*member) {
  for (const auto& k : part) {
    out.push_back({k.spec, [g = k.get, member](const Root& r) { return g(r.*member); },
                   [s = k.set, member](Root& r, const KnobValue& v) { s(r.*member, v); }});
  }
}

// ---- Building rows ---------------------------------------------------------------------------
// `field` is a generic lambda returning a reference to the field: [](auto& c) -> auto& { ... }.

template <class Root, class Field>
Knob<Root> real_knob(std::string_view key, std::string_view unit, KnobRange range,
                     std::string_view doc, Field field) {
  return {{key, KnobKind::real, unit, doc, range},
          [field](const Root& r) { return KnobValue(static_cast<double>(field(r))); },
          [field](Root& r, const KnobValue& v) { field(r) = std::get<double>(v); }};
}

template <class Root, class Field>
Knob<Root> count_knob(std::string_view key, std::string_view unit, KnobRange range,
                      std::string_view doc, Field field) {
  using T = std::remove_reference_t<decltype(field(std::declval<Root&>()))>;
  return {{key, KnobKind::count, unit, doc, range},
          [field](const Root& r) { return KnobValue(static_cast<double>(field(r))); },
          [field](Root& r, const KnobValue& v) { field(r) = static_cast<T>(std::get<double>(v)); }};
}

template <class Root, class Field>
Knob<Root> flag_knob(std::string_view key, std::string_view doc, Field field) {
  return {{key, KnobKind::flag, "", doc},
          [field](const Root& r) { return KnobValue(static_cast<bool>(field(r))); },
          [field](Root& r, const KnobValue& v) { field(r) = std::get<bool>(v); }};
}

// `names[i]` stands for `values[i]`.
template <class Root, class Enum, class Field>
Knob<Root> choice_knob(std::string_view key, std::string_view doc,
                       std::vector<std::pair<std::string_view, Enum>> names, Field field) {
  KnobSpec spec{key, KnobKind::choice, "", doc};
  for (const auto& n : names) spec.choices.push_back(n.first);
  return {spec,
          [field, names](const Root& r) {
            for (const auto& n : names) {
              if (n.second == field(r)) return KnobValue(std::string(n.first));
            }
            return KnobValue(std::string("?"));
          },
          [field, names](Root& r, const KnobValue& v) {
            for (const auto& n : names) {
              if (n.first == std::get<std::string>(v)) field(r) = n.second;
            }
          }};
}

// A list of `length` numbers; `get` and `put` convert between the field and the numbers.
template <class Root, class Get, class Put>
Knob<Root> list_knob(std::string_view key, std::string_view unit, std::size_t length,
                     KnobRange range, std::string_view doc, Get get, Put put) {
  return {{key, KnobKind::list, unit, doc, range, {}, length},
          [get](const Root& r) { return KnobValue(get(r)); },
          [put](Root& r, const KnobValue& v) { put(r, std::get<std::vector<double>>(v)); }};
}

// A list over a std::array<double, N> field: `field` as for real_knob, the length N.
template <class Root, class Field>
Knob<Root> array_knob(std::string_view key, std::string_view unit, KnobRange range,
                      std::string_view doc, Field field) {
  using A = std::remove_cvref_t<decltype(field(std::declval<Root&>()))>;
  return list_knob<Root>(
      key, unit, std::tuple_size_v<A>, range, doc,
      [field](const Root& r) {
        const A& a = field(r);
        return std::vector<double>(a.begin(), a.end());
      },
      [field](Root& r, const std::vector<double>& v) {
        std::copy(v.begin(), v.end(), field(r).begin());
      });
}

}  // namespace tbe
