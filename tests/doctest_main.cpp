// The doctest main of every test executable. A run whose filters select no test case fails:
// ctest runs one test case per entry (--test-case=NAME), and an entry whose name does not reach
// doctest intact (a ';' splits it in CMake, a wildcard widens it) would otherwise pass with
// "0 test cases" and check nothing.
//
// Each run also gets a temporary directory of its own: TMPDIR points at a fresh directory under
// the system's, removed when the run ends, so the tests' fixed names under
// std::filesystem::temp_directory_path() (and the tbe_sim runs they start) cannot collide with
// another test process, another checkout's suite running at the same time, or an earlier run's
// leftovers.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>
#include <stdlib.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

namespace {

// Test cases that passed the filters in the last run; -1 until a run (not a query) ended.
int g_selected = -1;

struct SelectionListener : doctest::IReporter {
  explicit SelectionListener(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats& stats) override {
    g_selected = static_cast<int>(stats.numTestCasesPassingFilters);
  }
  void test_case_start(const doctest::TestCaseData&) override {}
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};

}  // namespace

DOCTEST_REGISTER_LISTENER("selection", 1, SelectionListener);

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::string tmp = (fs::temp_directory_path() / "tbe_tests.XXXXXX").string();
  if (mkdtemp(tmp.data()) == nullptr || setenv("TMPDIR", tmp.c_str(), 1) != 0) {
    std::fprintf(stderr, "%s: cannot make a temporary directory %s\n", argc > 0 ? argv[0] : "test",
                 tmp.c_str());
    return 1;
  }
  doctest::Context context(argc, argv);
  int rc = context.run();
  if (g_selected == 0) {
    std::fprintf(stderr, "%s: the filters select no test case\n", argc > 0 ? argv[0] : "test");
    rc = rc == 0 ? 1 : rc;
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  return rc;
}
