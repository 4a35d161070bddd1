// Instruction-set selection: what is compiled, what this CPU runs, and what `best` picks.
#include <doctest/doctest.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "tbe/kernels/isa.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tk = tbe::kernels;
using tk::Isa;

TEST_CASE("isa: the dispatched set is a compiled SIMD set this CPU has") {
  const Isa picked = tk::dispatched_isa();
  const auto compiled = tk::compiled_simd_isas();
  CHECK(std::find(compiled.begin(), compiled.end(), picked) != compiled.end());
  CHECK(tk::isa_available(picked));
  CHECK(std::string(tk::dispatched_isa_name()) == tk::isa_name(picked));
  CHECK(tk::isa_lanes(Isa::best) == tk::isa_lanes(picked));
  MESSAGE("dispatched isa: ", std::string(tk::dispatched_isa_name()), " (", tk::isa_lanes(picked),
          " doubles per register)");
  // No wider compiled set is available than the one picked.
  for (const Isa isa : compiled) {
    if (tk::isa_available(isa)) {
      CHECK(tk::isa_lanes(isa) <= tk::isa_lanes(picked));
    }
  }
}

TEST_CASE("isa: names, lanes and availability of every value") {
  CHECK(std::string(tk::isa_name(Isa::best)) == "best");
  CHECK(std::string(tk::isa_name(Isa::scalar)) == "scalar");
  CHECK(std::string(tk::isa_name(Isa::sse2)) == "sse2");
  CHECK(std::string(tk::isa_name(Isa::avx2)) == "avx2");
  CHECK(std::string(tk::isa_name(Isa::fma3_avx2)) == "fma3+avx2");
  CHECK(std::string(tk::isa_name(Isa::avx512f)) == "avx512f");
  CHECK(tk::isa_lanes(Isa::scalar) == 1);
  CHECK(tk::isa_lanes(Isa::sse2) == 2);
  CHECK(tk::isa_lanes(Isa::avx2) == 4);
  CHECK(tk::isa_lanes(Isa::fma3_avx2) == 4);
  CHECK(tk::isa_lanes(Isa::avx512f) == 8);
  CHECK(tk::isa_available(Isa::best));
  CHECK(tk::isa_available(Isa::scalar));
  CHECK(tk::isa_available(Isa::sse2));  // the x86-64 baseline
}

TEST_CASE("isa: forcing a set this CPU lacks throws std::invalid_argument") {
  const double lw[] = {0.0, 1.0};
  for (const Isa isa : tk::compiled_simd_isas()) {
    if (tk::isa_available(isa)) {
      CHECK_NOTHROW(tk::weight_entropy(lw, isa));
    } else {
      CHECK_THROWS_AS(tk::weight_entropy(lw, isa), std::invalid_argument);
    }
  }
}
