// libFuzzer target: the sweep directories that `tbe_sim experiment grasp --resume` and
// `experiment merge` read back (tools/tbe_sim/sweep_dir.hpp: sweep.json, episodes/*.csv,
// summary.json, grasp.csv), without Python and without running an episode. An input is a small
// archive of up to three directories s0, s1, s2:
//   shard K/N                    (optional first line: the shard --resume reads s0 as; 1/1)
//   == s0/sweep.json             a regular file: the lines up to the next "== " line, as they are
//   == s0/episodes/proposed-000001.csv
//   == fifo s0/episodes/uninformed-000001.csv   (also: dir, link to the same path in s0)
// In a summary.json "@SHA@" stands for the SHA-256 of the grasp.csv beside it, in sweep.json
// "@IDENTITY@" for the sweep.json of the sweep --resume runs (4 episodes of both methods, at
// most 3 iterations), so that inputs get past those checks. The archive is written out, then s0
// is read as --resume reads it (sweep.json, then the kept rows) and s0, s1, s2 (those present)
// as merge reads its shards. Each must give its result or a UsageError / InputError; any other
// exception, a crash, a sanitizer report, or a result that breaks what the readers promise (a
// kept row of another episode or shard, a merge that is not the whole sweep once, a row that
// does not read back as written) is a finding. Nothing is ever opened that would block.
#include <sys/stat.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "errors.hpp"
#include "fuzz_support.hpp"
#include "provenance.hpp"
#include "sweep_dir.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/experiments/grasp_experiment.hpp"

namespace {

namespace fs = std::filesystem;

struct Entry {
  std::string kind;  // "file", "fifo", "dir", "link"
  std::string path;  // s<k>/...
  std::string content;
};

// A path of the archive: s0, s1 or s2, then up to two names of [A-Za-z0-9._-] (not . or ..).
bool valid_path(const std::string& p) {
  if (p.size() < 4 || p.size() > 80 || p[0] != 's' || p[1] < '0' || p[1] > '2' || p[2] != '/') {
    return false;
  }
  int parts = 0;
  std::size_t from = 3;
  while (from <= p.size()) {
    const std::size_t slash = p.find('/', from);
    const std::string part = p.substr(from, slash == std::string::npos ? slash : slash - from);
    if (part.empty() || part == "." || part == ".." || ++parts > 2) return false;
    for (const char c : part) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      c == '.' || c == '_' || c == '-';
      if (!ok) return false;
    }
    if (slash == std::string::npos) break;
    from = slash + 1;
  }
  return true;
}

std::vector<Entry> parse_archive(const std::string& text, std::string& shard) {
  std::vector<Entry> entries;
  std::size_t at = 0;
  bool first = true;
  while (at < text.size()) {
    const std::size_t eol = text.find('\n', at);
    const std::size_t next = eol == std::string::npos ? text.size() : eol + 1;
    const std::string line = text.substr(at, (eol == std::string::npos ? text.size() : eol) - at);
    if (line.rfind("== ", 0) == 0) {
      Entry e;
      std::string rest = line.substr(3);
      e.kind = "file";
      for (const char* k : {"fifo ", "dir ", "link "}) {
        if (rest.rfind(k, 0) == 0) {
          e.kind = std::string(k, std::string(k).size() - 1);
          rest = rest.substr(std::string(k).size());
        }
      }
      e.path = rest;
      entries.push_back(std::move(e));
    } else if (!entries.empty()) {
      entries.back().content += text.substr(at, next - at);
    } else if (first && line.rfind("shard ", 0) == 0) {
      shard = line.substr(6);
    }
    first = false;
    at = next;
  }
  return entries;
}

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) {
    s.replace(at, from.size(), to);
  }
}

tbe::GraspSweep resume_sweep() {
  tbe::GraspSweep s;
  s.seed = 1;
  s.episodes = 4;
  s.particles = 10;
  s.candidates = 3;
  s.max_iterations = 3;
  s.methods = {"proposed", "uninformed"};
  s.provenance.tbe_version = "0.1.0";
  s.provenance.git_commit = "fuzz";
  s.provenance.scene_sha256 = std::string(64, '0');
  s.provenance.scene_fingerprint = "0123456789abcdef";
  s.provenance.scenario = "paper";
  return s;
}

// With TBE_FUZZ_VERBOSE set, each reader's outcome on stderr (to see where a corpus input goes).
void note(const char* reader, const std::string& outcome) {
  static const bool verbose = std::getenv("TBE_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "%s: %s\n", reader, outcome.c_str());
}

[[noreturn]] void broken(const char* promise) {
  std::fprintf(stderr, "fuzz_sweep_dir: broken promise: %s\n", promise);
  std::abort();
}

// A row the readers gave back reads back the same once written again.
void check_round_trip(const tbe::GraspEpisodeRow& r, const tbe::GraspSweep& sweep) {
  const std::string line = tbe::grasp_csv_line(r);
  if (tbe::grasp_csv_line(tbe::parse_grasp_row(line, sweep, "again")) != line) {
    broken("a row reads back as written");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return 0;
  std::string shard_text = "1/1";
  const std::vector<Entry> entries =
      parse_archive(std::string(reinterpret_cast<const char*>(data), size), shard_text);
  std::array<int, 2> shard{1, 1};
  try {
    shard = tbe::parse_shard(shard_text);
  } catch (const tbe::InputError&) {
    shard_text = "1/1";
  }
  const tbe::GraspSweep sweep = resume_sweep();
  const std::string identity = tbe::sweep_identity_json(sweep, shard_text);

  const fs::path root = tbe::fuzz::scratch_dir() / "sweep";
  std::error_code ec;
  fs::remove_all(root, ec);
  fs::create_directories(root / "s0" / "episodes", ec);
  // The grasp.csv texts, for @SHA@.
  std::string csv_of[3];
  for (const Entry& e : entries) {
    if (e.kind == "file" && valid_path(e.path) && e.path.substr(2) == "/grasp.csv") {
      csv_of[e.path[1] - '0'] = e.content;
    }
  }
  for (std::size_t k = 0; k < entries.size() && k < 64; ++k) {
    const Entry& e = entries[k];
    if (!valid_path(e.path)) continue;
    const fs::path p = root / e.path;
    fs::create_directories(p.parent_path(), ec);
    fs::remove_all(p, ec);
    if (e.kind == "fifo") {
      ::mkfifo(p.c_str(), 0644);
    } else if (e.kind == "dir") {
      fs::create_directories(p / "inside", ec);
    } else if (e.kind == "link") {
      fs::create_symlink(root / "s0" / e.path.substr(3), p, ec);
    } else {
      std::string content = e.content;
      if (p.filename() == "summary.json") {
        replace_all(content, "@SHA@", tbe::cli::sha256_hex(csv_of[e.path[1] - '0']));
      }
      // identity ends in a newline, as the line "@IDENTITY@" does.
      if (p.filename() == "sweep.json") {
        replace_all(content, "@IDENTITY@", identity.substr(0, identity.size() - 1));
      }
      std::ofstream(p, std::ios::binary | std::ios::trunc) << content;
    }
  }

  // --resume: sweep.json, then the kept rows.
  try {
    tbe::cli::check_sweep_identity(root / "s0", identity);
    note("sweep.json", "this sweep's");
  } catch (const tbe::cli::UsageError& e) {
    note("sweep.json", e.what());
  } catch (const tbe::InputError& e) {
    note("sweep.json", e.what());
  }
  try {
    const tbe::cli::KeptRows kept = tbe::cli::read_kept_rows(root / "s0", sweep, shard);
    std::set<std::pair<std::string, int>> seen;
    for (const auto& r : kept.rows) {
      if (!tbe::in_shard(r.episode, shard)) broken("a kept row is of the shard");
      if (!seen.insert({r.method, r.episode}).second) broken("a kept row is there once");
      check_round_trip(r, sweep);
    }
    for (const auto& m : kept.missing) {
      if (!seen.insert(m).second) broken("a missing episode has no row");
    }
    std::size_t in_slice = 0;
    for (int e = 0; e < sweep.episodes; ++e) in_slice += tbe::in_shard(e, shard) ? 1 : 0;
    if (seen.size() != in_slice * sweep.methods.size()) broken("kept + missing = the shard");
    note("resume", std::to_string(kept.rows.size()) + " rows kept, " +
                       std::to_string(kept.missing.size()) + " missing");
  } catch (const tbe::cli::UsageError& e) {
    note("resume", e.what());
  } catch (const tbe::InputError& e) {
    note("resume", e.what());
  }

  // merge: the directories present, in order.
  std::vector<std::string> dirs;
  for (const char* d : {"s0", "s1", "s2"}) {
    if (fs::exists(fs::symlink_status(root / d, ec))) dirs.push_back((root / d).string());
  }
  try {
    const tbe::cli::ShardsRead in = tbe::cli::read_shards(dirs);
    std::set<std::pair<std::string, int>> seen;
    for (const auto& r : in.rows) {
      if (!seen.insert({r.method, r.episode}).second) broken("a merged row is there once");
      check_round_trip(r, in.sweep);
    }
    if (seen.size() != in.sweep.methods.size() * static_cast<std::size_t>(in.sweep.episodes)) {
      broken("a merge is the whole sweep");
    }
    (void)tbe::grasp_tables(in.sweep, in.rows, "1/1");
    note("merge", std::to_string(in.rows.size()) + " rows merged");
  } catch (const tbe::cli::UsageError& e) {
    note("merge", e.what());
  } catch (const tbe::InputError& e) {
    note("merge", e.what());
  }
  return 0;
}
