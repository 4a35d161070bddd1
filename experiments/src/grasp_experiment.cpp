#include "tbe/experiments/grasp_experiment.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <utility>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/robot/robot_interface.hpp"
#include "tbe/experiments/paired_statistics.hpp"
#include "tbe/sim/simulated_episode.hpp"

namespace tbe {
namespace {

const char* const kCsvHeader =
    "method,episode,success,iterations,grasp_probability,estimate_error_mm,wall_s,"
    "mean_planning_latency_s,grasp_end,error";

// An error message as a CSV field: characters that could split or end the field are spaces.
std::string csv_safe(const std::string& text) {
  std::string out;
  for (char c : text) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) ||
                    std::string_view(" ._:;/()'=<>[]-").find(c) != std::string_view::npos;
    out += ok ? c : ' ';
  }
  return out.empty() ? "error" : out;
}

// Fields of a CSV line split at every comma.
std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> f(1);
  for (char c : line) {
    if (c == ',') {
      f.emplace_back();
    } else {
      f.back() += c;
    }
  }
  return f;
}

template <class T>
bool parse_number(const std::string& text, T& out) {
  if (text.empty() || text.size() > 64) return false;
  const char* end = text.data() + text.size();
  const auto [p, ec] = std::from_chars(text.data(), end, out);
  if (ec != std::errc() || p != end) return false;
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(out);
  return true;
}

nlohmann::json sweep_json(const GraspSweep& s) {
  return {{"seed", s.seed},
          {"episodes_total", s.episodes},
          {"particles", s.particles},
          {"candidates", s.candidates},
          {"max_iterations", s.max_iterations},
          {"config", s.config},
          {"methods", s.methods}};
}

// The provenance as JSON; without `of_run` only what ties rows to their sweep (sweep.json): not
// the command line, nor the paths (the same files may sit elsewhere on another node).
nlohmann::json provenance_json(const SweepProvenance& p, bool of_run) {
  nlohmann::json scene = {{"sha256", p.scene_sha256}, {"fingerprint", p.scene_fingerprint}};
  nlohmann::json config = {{"sha256", p.config_sha256}, {"content", p.config_content}};
  nlohmann::json j = {{"tbe_version", p.tbe_version}, {"git_commit", p.git_commit}};
  if (of_run) {
    scene["path"] = p.scene_path;
    config["path"] = p.config_path;
    j["command_line"] = p.command_line;
  }
  j["scene"] = scene;
  j["config"] = config;
  j["scenario"] = p.scenario;
  return j;
}

SweepProvenance parse_provenance(const nlohmann::json& j) {
  SweepProvenance p;
  p.tbe_version = j.at("tbe_version").get<std::string>();
  p.git_commit = j.at("git_commit").get<std::string>();
  p.command_line = j.at("command_line").get<std::vector<std::string>>();
  const nlohmann::json& s = j.at("scene");
  p.scene_path = s.at("path").get<std::string>();
  p.scene_sha256 = s.at("sha256").get<std::string>();
  p.scene_fingerprint = s.at("fingerprint").get<std::string>();
  const nlohmann::json& c = j.at("config");
  p.config_path = c.at("path").get<std::string>();
  p.config_sha256 = c.at("sha256").get<std::string>();
  p.config_content = c.at("content").get<std::string>();
  p.scenario = j.at("scenario").get<std::string>();
  return p;
}

}  // namespace

std::string provenance_difference(const SweepProvenance& a, const SweepProvenance& b) {
  const std::pair<const char*, bool> checks[] = {
      {"the tbe version", a.tbe_version == b.tbe_version},
      {"the git commit", a.git_commit == b.git_commit},
      {"the scene's SHA-256", a.scene_sha256 == b.scene_sha256},
      {"the scene's fingerprint", a.scene_fingerprint == b.scene_fingerprint},
      {"the config's SHA-256", a.config_sha256 == b.config_sha256},
      {"the config's content", a.config_content == b.config_content},
      {"the scenario", a.scenario == b.scenario}};
  for (const auto& [what, same] : checks) {
    if (!same) return what;
  }
  return "";
}

SelectionMethod selection_method(const std::string& name) {
  if (name == "proposed") return SelectionMethod::proposed;
  if (name == "uninformed") return SelectionMethod::uninformed;
  throw InputError("unknown method \"" + name + "\" (proposed or uninformed)");
}

std::optional<GraspEpisodeRow> run_grasp_episode(const PandaScene& scene,
                                                 const SimulatedEpisodeConfig& base,
                                                 const GraspSweep& sweep, const std::string& method,
                                                 int episode, const std::function<bool()>& stop) {
  SimulatedEpisodeConfig cfg = base;
  cfg.episode.particles = static_cast<std::size_t>(sweep.particles);
  cfg.episode.planner.candidates.count = static_cast<std::size_t>(sweep.candidates);
  cfg.episode.max_iterations = static_cast<std::size_t>(sweep.max_iterations);
  cfg.episode.planner.method = selection_method(method);
  const Rng rng = Rng(sweep.seed).split(static_cast<std::uint64_t>(episode));
  const auto e0 = std::chrono::steady_clock::now();
  GraspEpisodeRow row;
  row.method = method;
  row.episode = episode;
  // Thrown from the iteration callback when `stop` says so: no std::exception, so that it is
  // not taken for the episode's own error.
  struct Stopped {};
  IterationCallback after_iteration;
  if (stop) {
    after_iteration = [&stop](const IterationRecord&) {
      if (stop()) throw Stopped{};
    };
  }
  EpisodeResult r;
  try {
    r = run_simulated_episode(scene, cfg, random_true_pose(scene, cfg.episode, rng), rng, 1,
                              after_iteration);
  } catch (const Stopped&) {
    return std::nullopt;
  } catch (const std::exception& e) {
    row.grasp_end = "none";
    row.error = csv_safe(fmt::format("episode {} of {}: {}", episode, method, e.what()));
    row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
    return row;
  }
  row.success = r.success;
  row.iterations = r.iterations;
  row.grasp_probability = r.grasp_probability;
  row.grasp_end = to_string(r.grasp_end, '+');
  // Against where the box was when the grasp started: a localising motion may have pushed it.
  const Pose& truth = r.true_pose_at_grasp.value_or(r.true_pose);
  row.error_mm =
      1000 * std::hypot(r.estimate.pos[0] - truth.pos[0], r.estimate.pos[1] - truth.pos[1]);
  row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - e0).count();
  double lat = 0;
  for (double l : r.planning_latency_s) lat += l;
  row.mean_latency_s =
      r.planning_latency_s.empty() ? 0 : lat / static_cast<double>(r.planning_latency_s.size());
  return row;
}

std::array<int, 2> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  int k = 0, n = 0;
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() <= 6 &&
           std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (slash == std::string::npos || !digits(text.substr(0, slash)) ||
      !digits(text.substr(slash + 1)) || !parse_number(text.substr(0, slash), k) ||
      !parse_number(text.substr(slash + 1), n) || k < 1 || k > n || n > kMaxShards) {
    throw InputError(fmt::format(
        "--shard must be K/N, digits only, with 1 <= K <= N <= {} (got {})", kMaxShards, text));
  }
  return {k, n};
}

std::array<double, 2> wilson95(int k, int n) {
  if (n == 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = static_cast<double>(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

void sort_rows(const GraspSweep& sweep, std::vector<GraspEpisodeRow>& rows) {
  const auto method_rank = [&](const std::string& m) {
    return std::find(sweep.methods.begin(), sweep.methods.end(), m) - sweep.methods.begin();
  };
  std::stable_sort(rows.begin(), rows.end(),
                   [&](const GraspEpisodeRow& a, const GraspEpisodeRow& b) {
                     const auto ra = method_rank(a.method), rb = method_rank(b.method);
                     return ra != rb ? ra < rb : a.episode < b.episode;
                   });
}

GraspTables grasp_tables(const GraspSweep& sweep, const std::vector<GraspEpisodeRow>& rows,
                         const std::string& shard) {
  GraspTables t;
  t.csv = std::string(kCsvHeader) + "\n";
  for (const GraspEpisodeRow& r : rows) t.csv += grasp_csv_line(r) + "\n";
  nlohmann::json summary = sweep_json(sweep);
  summary["shard"] = shard;
  summary["provenance"] = provenance_json(sweep.provenance, true);
  t.table_md =
      "| method | episodes | success rate | 95 % CI | iterations (mean +- std) | iterations until "
      "success (mean) |\n"
      "|---|---|---|---|---|---|\n";
  std::string errors_md;
  for (const std::string& m : sweep.methods) {
    int n = 0, k = 0, errored = 0;
    double s = 0, s2 = 0, s_success = 0;
    std::vector<double> walls;
    for (const GraspEpisodeRow& r : rows) {
      if (r.method != m) continue;
      if (!r.error.empty()) {
        ++errored;
        continue;
      }
      ++n;
      k += r.success;
      s += static_cast<double>(r.iterations);
      s2 += static_cast<double>(r.iterations * r.iterations);
      if (r.success) s_success += static_cast<double>(r.iterations);
      walls.push_back(r.wall_s);
    }
    const double mean = n ? s / n : 0;
    const double sd = n > 1 ? std::sqrt(std::max(0.0, (s2 - n * mean * mean) / (n - 1))) : 0;
    const double mean_success = k ? s_success / k : 0;
    std::sort(walls.begin(), walls.end());
    const auto ci = wilson95(k, n);
    summary[m] = {{"episodes", n + errored},
                  {"errored", errored},
                  {"success_rate", n ? static_cast<double>(k) / n : 0.0},
                  {"success_ci95", {ci[0], ci[1]}},
                  {"iterations_mean", mean},
                  {"iterations_std", sd},
                  {"iterations_successful_mean", mean_success},
                  {"median_wall_s", walls.empty() ? 0.0 : walls[walls.size() / 2]}};
    t.table_md += fmt::format("| {} | {} | {:.2f} | [{:.2f}, {:.2f}] | {:.1f} +- {:.1f} | {} |\n",
                              m, n + errored, n ? static_cast<double>(k) / n : 0.0, ci[0], ci[1],
                              mean, sd, k ? fmt::format("{:.1f}", mean_success) : "-");
    if (errored > 0) {
      errors_md += fmt::format(
          "- {}: {} of {} episodes raised an error (grasp.csv, column error); the rates and "
          "iterations are over the other {}\n",
          m, errored, n + errored, n);
    }
  }
  if (!errors_md.empty()) t.table_md += "\n" + errors_md;
  const bool two_methods =
      std::find(sweep.methods.begin(), sweep.methods.end(), "proposed") != sweep.methods.end() &&
      std::find(sweep.methods.begin(), sweep.methods.end(), "uninformed") != sweep.methods.end();
  if (two_methods) {
    // Episode e gives both methods the same true box: its two rows are a pair, kept when both
    // exist and neither raised an error. In episode order.
    std::map<int, std::array<const GraspEpisodeRow*, 2>> by_episode;
    for (const GraspEpisodeRow& r : rows) {
      if (r.method == "proposed" || r.method == "uninformed") {
        by_episode[r.episode][r.method == "proposed" ? 0 : 1] = &r;
      }
    }
    std::vector<PairedTrial> proposed, uninformed;
    for (const auto& [episode, pair] : by_episode) {
      if (!pair[0] || !pair[1] || !pair[0]->error.empty() || !pair[1]->error.empty()) continue;
      proposed.push_back({pair[0]->success, static_cast<double>(pair[0]->iterations)});
      uninformed.push_back({pair[1]->success, static_cast<double>(pair[1]->iterations)});
    }
    const PairedSummary p = paired_summary(proposed, uninformed);
    const MeanCi95& d = p.iterations_diff;
    summary["paired"] = {{"episodes", p.pairs},
                         {"only_proposed", p.only_a},
                         {"only_uninformed", p.only_b},
                         {"both", p.both},
                         {"neither", p.neither},
                         {"mcnemar_p", p.mcnemar_p},
                         {"iterations_diff_mean", d.mean},
                         {"iterations_diff_ci95", {d.ci95[0], d.ci95[1]}}};
    t.table_md += fmt::format(
        "\nPaired over {} episodes (episode e gives both methods the same box; a pair with an "
        "errored episode is left out):\n"
        "- success in both {}, only proposed {}, only uninformed {}, neither {}\n"
        "- McNemar p (exact, two-sided, only proposed against only uninformed): {:.4g}\n",
        p.pairs, p.both, p.only_a, p.only_b, p.neither, p.mcnemar_p);
    t.table_md += d.n >= 2
                      ? fmt::format(
                            "- iterations, uninformed - proposed: mean {:.2f}, 95 % CI [{:.2f}, "
                            "{:.2f}] (Student t, over the pairs)\n",
                            d.mean, d.ci95[0], d.ci95[1])
                      : fmt::format(
                            "- iterations, uninformed - proposed: mean {:.2f} (no 95 % CI "
                            "from fewer than 2 pairs)\n",
                            d.mean);
  }
  t.table_md +=
      "\nPaper (real robot, 10 runs each): proposed 80 % success; better than the uninformed "
      "baseline in success rate and iterations.\n";
  t.summary = std::move(summary);
  return t;
}

GraspShardSummary parse_grasp_summary(const std::string& summary_json, const std::string& name) {
  GraspShardSummary out;
  GraspSweep& sweep = out.sweep;
  const auto not_ours = [&](const std::string& what) {
    return InputError(name + ": not a tbe_sim experiment grasp summary (" + what + ")");
  };
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(summary_json);
  } catch (const nlohmann::json::exception&) {
    throw not_ours("not JSON");
  }
  // An integer key within [lo, hi] (a float, a bool or a string is not one).
  const auto integer = [&](const char* key, long long lo, long long hi) {
    const nlohmann::json* v = j.is_object() && j.contains(key) ? &j[key] : nullptr;
    if (v == nullptr || !v->is_number_integer() || v->get<long long>() < lo ||
        v->get<long long>() > hi) {
      throw not_ours(fmt::format("{} is not a whole number in [{}, {}]", key, lo, hi));
    }
    return v->get<long long>();
  };
  if (!j.is_object()) throw not_ours("not a JSON object");
  if (!j.contains("seed") || !j["seed"].is_number_unsigned()) {
    throw not_ours("seed is not a whole number >= 0");
  }
  sweep.seed = j["seed"].get<unsigned long long>();
  sweep.episodes = static_cast<int>(integer("episodes_total", 1, 100000));
  sweep.particles = static_cast<int>(integer("particles", 1, 100000));
  sweep.candidates = static_cast<int>(integer("candidates", 1, 10000));
  sweep.max_iterations = static_cast<int>(integer("max_iterations", 0, 1000));
  try {
    sweep.config = j.at("config").get<std::string>();
    sweep.methods = j.at("methods").get<std::vector<std::string>>();
    sweep.provenance = parse_provenance(j.at("provenance"));
    const std::string shard = j.at("shard").get<std::string>();
    try {
      out.shard = parse_shard(shard);
    } catch (const InputError&) {
      throw not_ours("shard is not K/N with 1 <= K <= N <= " + std::to_string(kMaxShards));
    }
    if (j.contains("files") && j["files"].is_object() && j["files"].contains("grasp.csv")) {
      out.grasp_csv_sha256 = j["files"]["grasp.csv"].get<std::string>();
    }
    if (j.contains("run_id")) out.run_id = j["run_id"].get<std::string>();
  } catch (const nlohmann::json::exception&) {
    throw not_ours("a key missing or of another type");
  }
  const std::vector<std::string>& m = sweep.methods;
  const bool methods_ok =
      !m.empty() && m.size() <= 2 &&
      std::all_of(m.begin(), m.end(),
                  [](const std::string& x) { return x == "proposed" || x == "uninformed"; }) &&
      (m.size() == 1 || m[0] != m[1]);
  if (!methods_ok) throw not_ours("methods are not proposed and uninformed, each at most once");
  return out;
}

std::string grasp_csv_line(const GraspEpisodeRow& r) {
  return fmt::format("{},{},{},{},{:.6f},{:.3f},{:.3f},{:.4f},{},{}", r.method, r.episode,
                     r.success ? 1 : 0, r.iterations, r.grasp_probability, r.error_mm, r.wall_s,
                     r.mean_latency_s, r.grasp_end, r.error);
}

const char* grasp_csv_header() {
  return kCsvHeader;
}

namespace {

// grasp_end of a row: "none" (an errored episode), "ik_failed", or the grasp's motions' MotionEnd
// names joined by '+' (tbe::to_string(GraspOutcome, '+')).
bool valid_grasp_end(const std::string& e) {
  if (e == "none" || e == "ik_failed") return true;
  if (e.empty() || e.size() > 256) return false;
  std::size_t from = 0;
  for (int motions = 0; motions < 16; ++motions) {
    const std::size_t plus = e.find('+', from);
    const std::string_view name = std::string_view(e).substr(
        from, plus == std::string::npos ? std::string::npos : plus - from);
    bool known = false;
    for (int k = 0; k <= static_cast<int>(MotionEnd::cycle_limit); ++k) {
      known = known || to_string(static_cast<MotionEnd>(k)) == name;
    }
    if (!known) return false;
    if (plus == std::string::npos) return true;
    from = plus + 1;
  }
  return false;
}

}  // namespace

GraspEpisodeRow parse_grasp_row(const std::string& line, const GraspSweep& sweep,
                                const std::string& name) {
  const auto bad = [&](const std::string& what) {
    return InputError(name + ": malformed row (" + what + ")");
  };
  const std::vector<std::string> f = split_fields(line);
  if (f.size() != 10) throw bad(fmt::format("{} fields, not 10", f.size()));
  GraspEpisodeRow r;
  if (std::find(sweep.methods.begin(), sweep.methods.end(), f[0]) == sweep.methods.end()) {
    throw bad("method not one of the sweep's");
  }
  r.method = f[0];
  if (!parse_number(f[1], r.episode) || r.episode < 0 || r.episode >= sweep.episodes) {
    throw bad(fmt::format("episode not in [0, {})", sweep.episodes));
  }
  int success = -1;
  if (!parse_number(f[2], success) || (success != 0 && success != 1)) {
    throw bad("success not 0 or 1");
  }
  r.success = success == 1;
  if (!parse_number(f[3], r.iterations) ||
      r.iterations > static_cast<std::size_t>(std::max(0, sweep.max_iterations))) {
    throw bad(fmt::format("iterations not in [0, {}]", sweep.max_iterations));
  }
  if (!parse_number(f[4], r.grasp_probability) || r.grasp_probability < 0 ||
      r.grasp_probability > 1) {
    throw bad("grasp_probability not in [0, 1]");
  }
  const std::pair<double*, const char*> non_negative[] = {
      {&r.error_mm, "estimate_error_mm"},
      {&r.wall_s, "wall_s"},
      {&r.mean_latency_s, "mean_planning_latency_s"}};
  for (std::size_t k = 0; k < 3; ++k) {
    if (!parse_number(f[5 + k], *non_negative[k].first) || *non_negative[k].first < 0) {
      throw bad(std::string(non_negative[k].second) + " not a finite number >= 0");
    }
  }
  if (!valid_grasp_end(f[8])) throw bad("grasp_end not \"none\", \"ik_failed\" or motion ends");
  r.grasp_end = f[8];
  if (csv_safe(f[9]) != (f[9].empty() ? "error" : f[9]))
    throw bad(
        "error holds a character "
        "tbe_sim does not write");
  r.error = f[9];
  // The fields together: what an episode can give.
  if (!r.error.empty()) {
    if (r.success || r.iterations != 0 || r.grasp_probability != 0 || r.error_mm != 0 ||
        r.mean_latency_s != 0 || r.grasp_end != "none") {
      throw bad(
          "an errored episode with a result: its fields but wall_s must be zero, "
          "grasp_end none");
    }
    return r;
  }
  if (r.success && (r.grasp_end == "none" || r.grasp_end == "ik_failed")) {
    throw bad("success without a grasp: grasp_end " + r.grasp_end);
  }
  if (r.grasp_end == "none") throw bad("grasp_end none without an error");
  if (r.iterations == 0 && r.mean_latency_s != 0) throw bad("planning latency without iterations");
  return r;
}

std::string sweep_identity_json(const GraspSweep& sweep, const std::string& shard) {
  nlohmann::json j = sweep_json(sweep);
  j["shard"] = shard;
  j["provenance"] = provenance_json(sweep.provenance, false);
  return j.dump(2) + "\n";
}

bool in_shard(int episode, const std::array<int, 2>& shard) {
  return episode >= 0 && episode % shard[1] == shard[0] - 1;
}

void parse_grasp_csv(const std::string& csv_text, const std::string& csv_name,
                     const GraspSweep& sweep, const std::array<int, 2>& shard,
                     std::vector<GraspEpisodeRow>& rows) {
  std::istringstream csv(csv_text);
  std::string line;
  if (!std::getline(csv, line) || line != kCsvHeader) {
    throw InputError(csv_name + ": not a tbe_sim experiment grasp table");
  }
  if (!csv_text.empty() && csv_text.back() != '\n') {
    throw InputError(csv_name + ": its last row is cut (no final newline)");
  }
  std::map<std::pair<std::string, int>, int> line_of;  // (method, episode) -> its line
  for (int n = 2; std::getline(csv, line); ++n) {
    const std::string where = fmt::format("{}:{}", csv_name, n);
    GraspEpisodeRow r = parse_grasp_row(line, sweep, where);
    if (!in_shard(r.episode, shard)) {
      throw InputError(fmt::format(
          "{}: episode {} is not one of shard {}/{}'s (episode e belongs to shard K/N iff e mod "
          "N = K - 1)",
          where, r.episode, shard[0], shard[1]));
    }
    const auto [at, fresh] = line_of.emplace(std::pair{r.method, r.episode}, n);
    if (!fresh) {
      throw InputError(fmt::format("{}: episode {} of {} again (also line {})", where, r.episode,
                                   r.method, at->second));
    }
    rows.push_back(std::move(r));
  }
}

bool same_sweep(const GraspSweep& a, const GraspSweep& b) {
  return sweep_json(a) == sweep_json(b);
}

void check_whole_sweep(const GraspSweep& merged, const std::vector<GraspEpisodeRow>& rows) {
  std::set<std::pair<std::string, int>> seen;
  for (const GraspEpisodeRow& r : rows) {
    if (!seen.insert({r.method, r.episode}).second) {
      throw InputError(
          fmt::format("episode {} of {} is among the rows twice", r.episode, r.method));
    }
  }
  for (const std::string& m : merged.methods) {
    for (int e = 0; e < merged.episodes; ++e) {
      if (seen.count({m, e}) == 0) {
        throw InputError(fmt::format(
            "episode {} of {} is in none of the shards (they hold {} of the sweep's {} rows)", e, m,
            rows.size(), merged.methods.size() * static_cast<std::size_t>(merged.episodes)));
      }
    }
  }
  if (rows.size() != seen.size() ||
      rows.size() != merged.methods.size() * static_cast<std::size_t>(merged.episodes)) {
    throw InputError("the shards' rows are not those of the sweep");
  }
}

}  // namespace tbe
