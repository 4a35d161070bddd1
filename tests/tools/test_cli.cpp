// tbe_sim as a newcomer meets it: --help, --version, bad flags and bad scenes.
#include <doctest/doctest.h>

#include <string>

#include "support/subprocess.hpp"

using tbe::test::count_lines;
using tbe::test::run_process;

TEST_CASE("--help and --version") {
  auto r = run_process({TBE_SIM_EXE, "--help"});
  CHECK(r.status == 0);
  CHECK(r.out.find("--particles") != std::string::npos);
  r = run_process({TBE_SIM_EXE, "--version"});
  CHECK(r.status == 0);
  CHECK(r.out.find("tbe_sim ") == 0);
}

TEST_CASE("bad flags and scenes: exit 2 and one line on stderr naming the problem") {
  struct Case {
    std::vector<std::string> args;
    std::string mentions;
  };
  const Case cases[] = {
      {{"--scene", "/nonexistent/scene.xml"}, "/nonexistent/scene.xml"},
      {{"--scene", "/tmp"}, "directory"},
      {{"--particles", "0"}, "--particles"},
      {{"--particles", "-1"}, "--particles"},
      {{"--particles", "1000000000"}, "--particles"},
      {{"--candidates", "0"}, "--candidates"},
      {{"--particles", "abc"}, "--particles"},
      {{"--no-such-flag"}, "no-such-flag"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv{TBE_SIM_EXE};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    CAPTURE(c.args[0]);
    const auto r = run_process(argv);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(c.mentions) != std::string::npos);
  }
}
