#include "flags.hpp"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <string>

namespace tbe::cli {

CLI::Validator seed_check() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        std::uint64_t v = 0;
        const bool digits =
            !s.empty() && s.size() <= 20 &&
            std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
        const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (!digits || ec != std::errc() || p != s.data() + s.size()) {
          return "a seed is 0 to 18446744073709551615, decimal digits only (got " + s + ")";
        }
        return {};
      },
      "SEED");
}

}  // namespace tbe::cli
