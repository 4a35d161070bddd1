// `tbe_sim experiment entropy-validation --out DIR` run as a script would: the CSV and JSON exist
// and parse, the PNG exists whenever the command says it wrote one, and bad flags or an
// unusable --out exit with status 2, one line on stderr and no files written.
#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "support/subprocess.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using tbe::test::count_lines;
using tbe::test::run_process;

namespace {

// A fresh, empty directory under the system temp dir, removed with everything in it at scope
// exit.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() / ("tbe_entropy_validation_" + std::to_string(::getpid()) +
                                         "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) out.push_back(field);
  return out;
}

std::vector<std::string> command(const fs::path& out, const std::vector<std::string>& extra) {
  std::vector<std::string> argv = {TBE_SIM_EXE, "experiment", "entropy-validation", "--out",
                                   out.string()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

std::size_t entries_in(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST_CASE("experiment entropy-validation writes a CSV, a summary and (with matplotlib) a PNG" *
          doctest::test_suite("slow")) {
  const TempDir tmp;
  const fs::path out = tmp.path() / "nested" / "fig4";  // created by the command
  const auto r = run_process(
      command(out, {"--seeds", "3", "--betas", "4", "--particles", "50", "--seed", "7"}), "",
      120.0);
  INFO("stdout: ", r.out, "\nstderr: ", r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  CHECK(r.out.find("gaussian_mixture") != std::string::npos);

  // CSV: header, then 3 families x 4 betas x 3 seeds rows of six fields.
  const auto csv = split(read_text(out / "entropy_validation.csv"), '\n');
  REQUIRE(csv.size() == 1 + 3 * 4 * 3);
  CHECK(csv[0] == "family,beta,seed,ground_truth,h_upper,h_w_plus_h_omega");
  std::set<std::string> families;
  for (std::size_t i = 1; i < csv.size(); ++i) {
    const auto f = split(csv[i], ',');
    REQUIRE(f.size() == 6);
    families.insert(f[0]);
    CHECK(std::stod(f[1]) > 0.0);
    const int seed = std::stoi(f[2]);
    CHECK((seed >= 0 && seed < 3));
    for (std::size_t k = 3; k < 6; ++k) {
      CHECK(std::isfinite(std::stod(f[k])));
    }
  }
  CHECK(families == std::set<std::string>{"gaussian", "gamma", "gaussian_mixture"});

  // summary.json: per family spearman, spearman_of_means and rows; the parameters as given.
  const json s = json::parse(read_text(out / "summary.json"));
  for (const char* fam : {"gaussian", "gamma", "gaussian_mixture"}) {
    INFO(fam);
    REQUIRE(s.contains(fam));
    CHECK(s[fam]["rows"] == 12);
    CHECK(s[fam]["spearman"].is_number());
    CHECK(s[fam]["spearman"].get<double>() <= 1.0);
    CHECK(s[fam]["spearman_of_means"].is_number());
  }
  CHECK(s["parameters"]["particles"] == 50);
  CHECK(s["parameters"]["seeds"] == 3);
  CHECK(s["parameters"]["seed"] == 7);
  CHECK(s["parameters"]["rho"] == 6);
  CHECK(s["parameters"]["betas"].size() == 4);

  // The PNG exists exactly when the command says it wrote one; otherwise it says why not.
  const fs::path png = out / "entropy_validation.png";
  if (r.out.find("wrote " + png.string()) != std::string::npos) {
    const std::string bytes = read_text(png);
    REQUIRE(bytes.size() > 8);
    CHECK(bytes.substr(1, 3) == "PNG");
  } else {
    CHECK(r.out.find("plot not drawn") != std::string::npos);
    CHECK_FALSE(fs::exists(png));
  }
  // No temporary files left beside the outputs.
  CHECK(entries_in(out) == (fs::exists(png) ? 3 : 2));
}

TEST_CASE("experiment entropy-validation: the same seed gives the same CSV") {
  const TempDir tmp;
  const std::vector<std::string> flags = {"--seeds",     "2",  "--betas",  "3",
                                          "--particles", "20", "--no-plot"};
  const auto a = run_process(command(tmp.path() / "a", flags), "", 60.0);
  const auto b = run_process(command(tmp.path() / "b", flags), "", 60.0);
  REQUIRE(a.status == 0);
  REQUIRE(b.status == 0);
  CHECK(read_text(tmp.path() / "a" / "entropy_validation.csv") ==
        read_text(tmp.path() / "b" / "entropy_validation.csv"));
  CHECK(a.out.find("plot not drawn (--no-plot)") != std::string::npos);
  CHECK_FALSE(fs::exists(tmp.path() / "a" / "entropy_validation.png"));
}

TEST_CASE("experiment entropy-validation: bad input exits 2 with one stderr line, no files") {
  const TempDir tmp;
  const fs::path file = tmp.path() / "regular_file";
  { std::ofstream(file) << "x"; }

  struct Case {
    fs::path out;
    std::vector<std::string> flags;
  };
  const std::vector<Case> cases = {
      {file / "sub", {}},  // a path under a regular file cannot be created
      {file, {}},          // a regular file is not a directory
      {tmp.path() / "p0", {"--particles", "0"}},
      {tmp.path() / "s-1", {"--seeds", "-1"}},
      {tmp.path() / "s0", {"--seeds=0"}},
      {tmp.path() / "rho", {"--rho", "1"}},
      {tmp.path() / "betas", {"--betas", "1"}},
      {tmp.path() / "range", {"--beta-min", "2", "--beta-max", "1"}},
      {tmp.path() / "huge", {"--beta-max", "1e300"}},  // exited 0 with NaN rows
      {tmp.path() / "tiny", {"--beta-min", "1e-300"}},
      {tmp.path() / "inf", {"--beta-max", "inf"}},
      {tmp.path() / "rho_n", {"--rho", "101"}},  // more neighbours than particles
      {tmp.path() / "nan", {"--particles", "many"}},
  };
  for (const auto& c : cases) {
    const auto argv = command(c.out, c.flags);
    std::string joined;
    for (const auto& a : argv) joined += a + " ";
    const auto r = run_process(argv, "", 30.0);
    INFO(joined, "\nstderr: ", r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.rfind("tbe_sim: error: ", 0) == 0);
    if (c.out.filename() == "huge" || c.out.filename() == "tiny" || c.out.filename() == "inf") {
      CHECK(r.err.find("must satisfy 1e-06 <= min < max <= 1e+06") != std::string::npos);
    }
  }
  // Nothing but the regular file was created, and it is untouched.
  CHECK(entries_in(tmp.path()) == 1);
  CHECK(read_text(file) == "x");
}
