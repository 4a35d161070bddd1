#include "tbe/engine/task/knobs.hpp"

#include <charconv>
#include <cmath>
#include <string>

#include "tbe/engine/core/errors.hpp"

namespace tbe {

std::string number_text(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

namespace {

bool in_range(const KnobRange& r, double v) {
  if (!std::isfinite(v)) return false;
  const bool lo = r.lo_open ? v > r.lo : v >= r.lo;
  const bool hi = r.hi_open ? v < r.hi : v <= r.hi;
  return lo && hi;
}

std::string range_text(const KnobRange& r) {
  return std::string(r.lo_open ? "(" : "[") + number_text(r.lo) + ", " + number_text(r.hi) +
         (r.hi_open ? ")" : "]");
}

std::string with_unit(const std::string& s, std::string_view unit) {
  return unit.empty() ? s : s + " " + std::string(unit);
}

// A finite decimal number, the whole text ("1e3", "-0.5"; not "0x10", "inf", " 1").
std::optional<double> number_of(std::string_view t) {
  double v = 0;
  const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || p != t.data() + t.size() || !std::isfinite(v)) return {};
  return v;
}

std::string_view trimmed(std::string_view t) {
  while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.remove_prefix(1);
  while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
  return t;
}

}  // namespace

std::string describe_knob_domain(const KnobSpec& s) {
  switch (s.kind) {
    case KnobKind::real:
    case KnobKind::count:
      return with_unit(range_text(s.range), s.unit);
    case KnobKind::flag:
      return "true | false";
    case KnobKind::choice: {
      std::string out;
      for (const auto c : s.choices) out += (out.empty() ? "" : " | ") + std::string(c);
      return out;
    }
    case KnobKind::list:
      return std::to_string(s.length) + " numbers in " + with_unit(range_text(s.range), s.unit);
    case KnobKind::section:
      return "a mapping";
  }
  return {};
}

std::optional<std::string> knob_problem(const KnobSpec& s, const KnobValue& v) {
  switch (s.kind) {
    case KnobKind::real: {
      const double* d = std::get_if<double>(&v);
      if (!d) return "must be a number";
      if (!std::isfinite(*d)) return "must be finite";
      if (!in_range(s.range, *d)) return "must be in " + describe_knob_domain(s);
      return {};
    }
    case KnobKind::count: {
      const double* d = std::get_if<double>(&v);
      if (d && !std::isfinite(*d)) return "must be finite";
      if (!d || *d != std::floor(*d) || !in_range(s.range, *d)) {
        return "must be a whole number in " + describe_knob_domain(s);
      }
      return {};
    }
    case KnobKind::flag:
      if (!std::holds_alternative<bool>(v)) return "must be true or false";
      return {};
    case KnobKind::choice: {
      const std::string* w = std::get_if<std::string>(&v);
      if (w) {
        for (const auto c : s.choices) {
          if (c == *w) return {};
        }
      }
      return "must be one of " + describe_knob_domain(s);
    }
    case KnobKind::list: {
      const auto* l = std::get_if<std::vector<double>>(&v);
      if (!l || l->size() != s.length) return "must be a list of " + describe_knob_domain(s);
      for (const double x : *l) {
        if (!in_range(s.range, x)) return "must be a list of " + describe_knob_domain(s);
      }
      return {};
    }
    case KnobKind::section:
      if (!std::holds_alternative<std::string>(v)) return "must be a mapping";
      return {};
  }
  return "has an unknown kind";
}

std::string format_knob_value(const KnobSpec& s, const KnobValue& v) {
  if (const double* d = std::get_if<double>(&v)) return number_text(*d);
  if (const bool* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (const std::string* w = std::get_if<std::string>(&v)) return *w;
  std::string out = "[";
  for (const double x : std::get<std::vector<double>>(v)) {
    out += (out.size() > 1 ? ", " : "") + number_text(x);
  }
  (void)s;
  return out + "]";
}

KnobValue parse_knob_text(const KnobSpec& s, std::string_view text) {
  KnobValue v;
  const std::string_view t = trimmed(text);
  switch (s.kind) {
    case KnobKind::real:
    case KnobKind::count: {
      const auto d = number_of(t);
      if (!d) throw InputError(*knob_problem(s, KnobValue(std::string())));
      v = *d;
      break;
    }
    case KnobKind::flag:
      if (t == "true") {
        v = true;
      } else if (t == "false") {
        v = false;
      } else {
        throw InputError("must be true or false");
      }
      break;
    case KnobKind::choice:
    case KnobKind::section:
      v = std::string(t);
      break;
    case KnobKind::list: {
      std::string_view body = t;
      if (body.size() >= 2 && body.front() == '[' && body.back() == ']') {
        body = body.substr(1, body.size() - 2);
      }
      std::vector<double> xs;
      while (!body.empty()) {
        const auto comma = body.find(',');
        const auto d = number_of(trimmed(body.substr(0, comma)));
        if (!d) throw InputError("must be a list of " + describe_knob_domain(s));
        xs.push_back(*d);
        if (comma == std::string_view::npos) break;
        body.remove_prefix(comma + 1);
      }
      v = std::move(xs);
      break;
    }
  }
  if (const auto why = knob_problem(s, v)) throw InputError(*why);
  return v;
}

}  // namespace tbe
