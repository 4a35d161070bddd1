#include "tbe/render/replay.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <optional>
#include <string_view>
#include <system_error>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "tbe/engine/core/errors.hpp"

namespace tbe::render {
namespace {

using nlohmann::json;

// Errors name the file and the line; `where` is "line N" or "line N, field F".
class Reader {
 public:
  explicit Reader(std::filesystem::path log) : log_(std::move(log)) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError(fmt::format("{}: {}: {}", log_.string(), where, what));
  }

  const json& field(const json& j, const char* key, const std::string& where) const {
    if (!j.is_object() || !j.contains(key)) fail(where, fmt::format("no field \"{}\"", key));
    return j.at(key);
  }
  double number(const json& j, const std::string& where) const {
    if (!j.is_number()) fail(where, "not a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(where, "not finite");
    return v;
  }
  // A number, or null (how nlohmann::json writes NaN) read as `fallback`.
  double number_or(const json& j, double fallback, const std::string& where) const {
    return j.is_null() ? fallback : number(j, where);
  }
  std::vector<double> numbers(const json& j, std::size_t width, const std::string& where) const {
    if (!j.is_array() || j.size() != width) {
      fail(where, fmt::format("not an array of {} numbers", width));
    }
    std::vector<double> v;
    v.reserve(width);
    for (const json& e : j) v.push_back(number(e, where));
    return v;
  }
  std::vector<std::array<double, 3>> points(const json& j, const std::string& where) const {
    if (!j.is_array()) fail(where, "not an array");
    std::vector<std::array<double, 3>> out;
    for (const json& e : j) {
      const auto p = numbers(e, 3, where);
      out.push_back({p[0], p[1], p[2]});
    }
    return out;
  }
  std::vector<ReplayParticle> belief(const json& j, const std::string& where) const {
    if (!j.is_array() || j.empty()) fail(where, "not a non-empty array of particles");
    std::vector<ReplayParticle> out;
    for (const json& e : j) {
      const auto p = numbers(e, 5, where);
      if (p[4] < 0 || p[4] > 1) fail(where, "a weight outside [0, 1]");
      out.push_back({p[0], p[1], p[2], p[3], p[4]});
    }
    return out;
  }
  std::vector<double> rows(const json& replay, const std::string& where) const {
    const json& r = field(replay, "rows", where);
    if (!r.is_array()) fail(where + ", field rows", "not an array");
    std::vector<double> out;
    out.reserve(r.size() * kReplayWidth);
    double last_t = -1;
    for (const json& e : r) {
      const auto row = numbers(e, kReplayWidth, where + ", field rows");
      if (row[0] <= last_t) fail(where + ", field rows", "times not increasing");
      last_t = row[0];
      out.insert(out.end(), row.begin(), row.end());
    }
    return out;
  }

 private:
  std::filesystem::path log_;
};

}  // namespace

EpisodeReplay read_episode_log(const std::filesystem::path& log) {
  const Reader rd(log);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(log, ec)) {
    throw InputError(log.string() + ": cannot be read (no such file)");
  }
  std::ifstream in(log, std::ios::binary);
  if (!in) throw InputError(log.string() + ": cannot be read");
  EpisodeReplay out;
  std::string text;
  std::size_t line_no = 0;
  std::optional<json> grasp_line;  // the last line
  std::size_t grasp_line_no = 0;
  std::vector<ReplayParticle> before;
  double p_before = 0;
  while (std::getline(in, text)) {
    ++line_no;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = fmt::format("line {}", line_no);
    json j;
    try {
      j = json::parse(text);
    } catch (const json::exception&) {
      rd.fail(where, "not JSON");
    }
    if (!j.is_object()) rd.fail(where, "not a JSON object");
    if (grasp_line) rd.fail(where, "follows the grasp line, which ends the log");
    if (j.contains("grasp") && !j.contains("iteration")) {
      grasp_line = std::move(j);
      grasp_line_no = line_no;
      continue;
    }
    const auto f = [&](const char* key) -> const json& { return rd.field(j, key, where); };
    const auto at = [&](const char* key) { return where + ", field " + key; };
    const json& scene = f("scene");
    const json& file = rd.field(scene, "file", at("scene"));
    const json& fp = rd.field(scene, "fingerprint", at("scene"));
    if (!file.is_string() || !fp.is_string())
      rd.fail(at("scene"), "file and fingerprint must be strings");
    const json& it = f("iteration");
    if (!it.is_number_unsigned() || it.get<std::size_t>() != out.iterations + 1) {
      rd.fail(at("iteration"), fmt::format("expected iteration {}", out.iterations + 1));
    }
    const auto half = rd.numbers(f("box_half_size"), 3, at("box_half_size"));
    if (out.iterations == 0) {
      out.scene_file = file.get<std::string>();
      out.fingerprint = fp.get<std::string>();
      out.box_half_size = {half[0], half[1], half[2]};
      before = rd.belief(f("initial_belief"), at("initial_belief"));
    } else if (file.get<std::string>() != out.scene_file.string() ||
               fp.get<std::string>() != out.fingerprint) {
      rd.fail(at("scene"), "differs from the first line's");
    }
    ReplaySegment s;
    s.iteration = ++out.iterations;
    s.rows = rd.rows(f("replay"), at("replay"));
    s.belief_before = before;
    s.belief_after = rd.belief(f("belief"), at("belief"));
    s.grasp_probability_before = p_before;
    s.grasp_probability = rd.number_or(f("grasp_probability"), 0.0, at("grasp_probability"));
    if (!f("contact").is_boolean()) rd.fail(at("contact"), "not a boolean");
    s.contact = f("contact").get<bool>();
    const double period = rd.number(f("measurement_period"), at("measurement_period"));
    if (!(period > 0)) rd.fail(at("measurement_period"), "not positive");
    const json& z = f("z");
    const auto tcp = rd.points(f("executed_tcp_path"), at("executed_tcp_path"));
    if (!z.is_array() || z.size() != tcp.size()) {
      rd.fail(at("z"), "not an array as long as executed_tcp_path");
    }
    for (std::size_t k = 0; k < z.size(); ++k) {
      if (!z[k].is_number_integer()) rd.fail(at("z"), "not an array of 0 and 1");
      if (z[k].get<int>() != 0) {
        s.contacts.push_back(tcp[k]);
        s.contact_times.push_back(static_cast<double>(k + 1) * period);
      }
    }
    const json& chosen = f("chosen");
    const json& cands = f("candidates");
    if (!chosen.is_number_unsigned() || !cands.is_array()) {
      rd.fail(at("chosen"), "not an index into candidates");
    }
    if (chosen.get<std::size_t>() < cands.size()) {
      s.chosen_path =
          rd.points(rd.field(cands[chosen.get<std::size_t>()], "tcp_path", at("candidates")),
                    at("candidates"));
    }
    before = s.belief_after;
    p_before = s.grasp_probability;
    out.segments.push_back(std::move(s));
  }
  if (in.bad()) throw InputError(log.string() + ": cannot be read");
  if (out.iterations == 0) throw InputError(log.string() + ": no iterations in the log");
  if (!grasp_line) {
    throw InputError(log.string() + ": no grasp line (the episode did not finish)");
  }
  const std::string where = fmt::format("line {}, field grasp", grasp_line_no);
  const json& g = rd.field(*grasp_line, "grasp", fmt::format("line {}", grasp_line_no));
  ReplaySegment s;
  s.iteration = 0;
  s.rows = rd.rows(rd.field(g, "replay", where), where);
  s.belief_before = before;
  s.belief_after = before;
  s.grasp_probability_before = p_before;
  s.grasp_probability = p_before;
  const json& end = rd.field(g, "end", where);
  const json& lifted = rd.field(g, "lifted", where);
  if (!end.is_string() || !lifted.is_boolean())
    rd.fail(where, "end must be a string, lifted a boolean");
  s.grasp_end = end.get<std::string>();
  s.lifted = lifted.get<bool>();
  out.segments.push_back(std::move(s));
  std::size_t samples = 0;
  for (const ReplaySegment& seg : out.segments) samples += seg.rows.size();
  if (samples == 0) throw InputError(log.string() + ": no replay rows in the log");
  return out;
}

void check_same_scene(const EpisodeReplay& replay, const PandaScene& scene,
                      const std::filesystem::path& log) {
  const std::string fp = scene_fingerprint(*scene.model);
  if (fp != replay.fingerprint) {
    throw InputError(fmt::format("{}: the episode ran in scene {} (fingerprint {}), not in {} ({})",
                                 log.string(), replay.scene_file.string(), replay.fingerprint,
                                 scene.path.string(), fp));
  }
}

}  // namespace tbe::render
