#include "tbe/render/replay.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <unordered_map>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "tbe/engine/core/errors.hpp"

namespace tbe::render {
namespace {

using nlohmann::json;

using Limits = LogLimits;

// The log file's lines, read through a descriptor opened without blocking (a FIFO fails at once
// instead of waiting for a writer) and checked to be a regular file; at most
// LogLimits::file_bytes in all and LogLimits::line_bytes a line, one line held at a time.
class LogFile {
 public:
  explicit LogFile(const std::filesystem::path& log) : log_(log) {
    fd_.fd = ::open(log.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd_.fd < 0) fail_errno();
    struct stat st {};
    if (::fstat(fd_.fd, &st) != 0) fail_errno();
    if (!S_ISREG(st.st_mode)) {
      throw InputError(
          log_.string() +
          ": cannot be read: not a regular file (a directory, FIFO, socket or device)");
    }
    if (static_cast<std::uintmax_t>(st.st_size) > Limits::file_bytes) too_big();
  }

  // The next line (without its '\n') into `line`; false at the end of the file. `line_no` is
  // the line's number, for the error of a line too long.
  bool next_line(std::string& line, std::size_t line_no) {
    line.clear();
    for (;;) {
      const std::size_t nl = buf_.find('\n', pos_);
      const std::size_t end = nl == std::string::npos ? buf_.size() : nl;
      if (line.size() + (end - pos_) > Limits::line_bytes) {
        throw InputError(
            fmt::format("{}: line {}: more than {} bytes in a line (the limit of a "
                        "log, LogLimits)",
                        log_.string(), line_no, Limits::line_bytes));
      }
      line.append(buf_, pos_, end - pos_);
      if (nl != std::string::npos) {
        pos_ = nl + 1;
        return true;
      }
      pos_ = 0;
      buf_.resize(std::size_t{1} << 16);
      ssize_t got = 0;
      do {
        got = ::read(fd_.fd, buf_.data(), buf_.size());
      } while (got < 0 && errno == EINTR);
      if (got < 0) fail_errno();
      buf_.resize(static_cast<std::size_t>(got));
      read_ += static_cast<std::uintmax_t>(got);
      if (read_ > Limits::file_bytes) too_big();  // it grew while read
      if (got == 0) return !line.empty();
    }
  }

 private:
  [[noreturn]] void fail_errno() const {
    throw InputError(fmt::format("{}: cannot be read ({})", log_.string(), std::strerror(errno)));
  }
  [[noreturn]] void too_big() const {
    throw InputError(fmt::format("{}: more than {} bytes (the limit of a log, LogLimits)",
                                 log_.string(), Limits::file_bytes));
  }

  struct Fd {  // closed however the constructor ends
    int fd = -1;
    Fd() = default;
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() {
      if (fd >= 0) ::close(fd);
    }
  };
  std::filesystem::path log_;
  Fd fd_;
  std::string buf_;
  std::size_t pos_ = 0;
  std::uintmax_t read_ = 0;
};

// Errors name the file and the line; `where` is "line N" or "line N, field F". Counts what the
// log holds so far against LogLimits.
class Reader {
 public:
  explicit Reader(std::filesystem::path log) : log_(std::move(log)) {}

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw InputError(fmt::format("{}: {}: {}", log_.string(), where, what));
  }
  [[noreturn]] void over(const std::string& where, std::size_t limit, const char* what) const {
    fail(where, fmt::format("more than {} {} (the limit of a log, LogLimits)", limit, what));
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
  std::vector<std::array<double, 3>> points(const json& j, const std::string& where) {
    if (!j.is_array()) fail(where, "not an array");
    if (j.size() > Limits::path_points) over(where, Limits::path_points, "points in a path");
    path_points_ += j.size();
    if (path_points_ > Limits::log_path_points) {
      over(where, Limits::log_path_points, "path points in all");
    }
    std::vector<std::array<double, 3>> out;
    out.reserve(j.size());
    for (const json& e : j) {
      const auto p = numbers(e, 3, where);
      out.push_back({p[0], p[1], p[2]});
    }
    return out;
  }
  std::vector<ReplayParticle> belief(const json& j, const std::string& where) {
    if (!j.is_array() || j.empty()) fail(where, "not a non-empty array of particles");
    if (j.size() > Limits::particles) over(where, Limits::particles, "particles in a belief");
    particles_ += j.size();
    if (particles_ > Limits::log_particles) {
      over(where, Limits::log_particles, "particles in all the beliefs");
    }
    std::vector<ReplayParticle> out;
    out.reserve(j.size());
    for (const json& e : j) {
      const auto p = numbers(e, 5, where);
      if (p[4] < 0 || p[4] > 1) fail(where, "a weight outside [0, 1]");
      for (int k = 0; k < 4; ++k) {
        if (std::abs(p[k]) > Limits::coordinate) {
          fail(where, fmt::format("a particle's x, y, z or yaw beyond +-{}", Limits::coordinate));
        }
      }
      out.push_back({p[0], p[1], p[2], p[3], p[4]});
    }
    return out;
  }
  // Replay rows; their times increase through the whole log and lie in [0, LogLimits::time].
  std::vector<double> rows(const json& replay, const std::string& where) {
    const json& r = field(replay, "rows", where);
    const std::string at = where + ", field rows";
    if (!r.is_array()) fail(at, "not an array");
    if (r.size() > Limits::replay_rows - rows_) over(at, Limits::replay_rows, "replay rows");
    rows_ += r.size();
    std::vector<double> out;
    out.reserve(r.size() * kReplayWidth);
    for (const json& e : r) {
      const auto row = numbers(e, kReplayWidth, at);
      if (row[0] < 0 || row[0] > Limits::time) {
        fail(at, fmt::format("a time outside [0, {}] s", Limits::time));
      }
      if (last_t_ && row[0] <= *last_t_) fail(at, "times not increasing");
      last_t_ = row[0];
      out.insert(out.end(), row.begin(), row.end());
    }
    return out;
  }

 private:
  std::filesystem::path log_;
  std::size_t particles_ = 0;
  std::size_t path_points_ = 0;
  std::size_t rows_ = 0;
  std::optional<double> last_t_;
};

}  // namespace

EpisodeReplay read_episode_log(const std::filesystem::path& log) {
  LogFile lines(log);
  Reader rd(log);
  EpisodeReplay out;
  std::size_t line_no = 0;
  std::optional<json> grasp_line;  // the last line
  std::size_t grasp_line_no = 0;
  std::vector<ReplayParticle> before;
  double p_before = 0;
  std::string text;
  while (lines.next_line(text, line_no + 1)) {
    ++line_no;
    const std::string where = fmt::format("line {}", line_no);
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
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
    const json& it = f("iteration");
    if (!it.is_number_unsigned() || it.get<std::size_t>() != out.iterations + 1) {
      rd.fail(at("iteration"), fmt::format("expected iteration {}", out.iterations + 1));
    }
    if (out.iterations == Limits::iterations) rd.over(where, Limits::iterations, "iterations");
    const json& scene = f("scene");
    const json& file = rd.field(scene, "file", at("scene"));
    const json& fp = rd.field(scene, "fingerprint", at("scene"));
    if (!file.is_string() || !fp.is_string())
      rd.fail(at("scene"), "file and fingerprint must be strings");
    const auto half = rd.numbers(f("box_half_size"), 3, at("box_half_size"));
    if (out.iterations == 0) {
      out.scene_file = file.get<std::string>();
      out.fingerprint = fp.get<std::string>();
      // The object the episode localised (logs since issue 34): body and support by name.
      if (scene.contains("object")) {
        const json& obj = scene.at("object");
        const json& body = rd.field(obj, "body", at("scene"));
        const json& support = rd.field(obj, "support", at("scene"));
        if (!body.is_string() || !support.is_string()) {
          rd.fail(at("scene"), "object body and support must be strings");
        }
        out.object = {body.get<std::string>(), support.get<std::string>()};
      }
      // The robot it ran (logs since issue 35), read back by the config's own section reader.
      if (scene.contains("robot")) {
        if (!scene.at("robot").is_object()) rd.fail(at("scene"), "robot must be a JSON object");
        out.robot_json = scene.at("robot").dump();
      }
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
      if (!z[k].is_number_integer() || (z[k] != 0 && z[k] != 1))
        rd.fail(at("z"), "not an array of 0 and 1");
      if (z[k] == 1) {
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

namespace {

double last_time(const EpisodeReplay& replay) {
  double t = 0;
  for (const ReplaySegment& seg : replay.segments) {
    if (!seg.rows.empty()) t = seg.rows[seg.rows.size() - kReplayWidth];
  }
  return t;
}

}  // namespace

std::vector<PlannedPicture> plan_pictures(const EpisodeReplay& replay, double fps) {
  if (!(fps > 0 && fps <= 1000)) throw InputError("render: fps must be in (0, 1000]");
  const double step = 1.0 / fps;
  std::vector<PlannedPicture> out;
  // Frame k shows the episode at t_first + k / fps: the last replay row at or before that time.
  std::optional<double> t_first;
  std::size_t k = 0;
  std::size_t frames = 0;
  for (std::size_t si = 0; si < replay.segments.size(); ++si) {
    const ReplaySegment& seg = replay.segments[si];
    const std::size_t n = seg.rows.size() / kReplayWidth;
    if (n == 0) continue;
    const double t_start = seg.rows[0];
    const double t_last = seg.rows[(n - 1) * kReplayWidth];
    if (!t_first) t_first = t_start;
    std::size_t i = 0;
    for (;; ++k) {
      const double t = *t_first + static_cast<double>(k) * step;
      if (t > t_last + 1e-9) break;
      // Every pass makes a frame: the limit bounds this loop whatever the times.
      if (frames == LogLimits::frames) {
        throw InputError(fmt::format(
            "render: more than {} frames (frame_00000..frame_99999): the episode's {:.6g} s at {} "
            "fps; lower --fps",
            LogLimits::frames, last_time(replay) - *t_first, fps));
      }
      while (i + 1 < n && seg.rows[(i + 1) * kReplayWidth] <= t + 1e-9) ++i;
      out.push_back({si, i, t - t_start, false});
      ++frames;
    }
    if (seg.iteration > 0) out.push_back({si, n - 1, t_last - t_start, true});
  }
  return out;
}

namespace {

// merge_near_particles' nearness, as drawn since the start (the reference of the grid below).
bool near(const ReplayParticle& p, const ReplayParticle& d, double yaw_period) {
  // A box turned by pi looks the same (yaw_period pi), any other object only by a full turn.
  const double dyaw = std::remainder(p.yaw - d.yaw, yaw_period);
  return std::abs(p.x - d.x) <= 0.005 && std::abs(p.y - d.y) <= 0.005 &&
         std::abs(p.z - d.z) <= 0.005 && std::abs(dyaw) <= 0.05;
}

// The grid: cells of 10.5 mm in x, y, z and yaw_period / 31 (pi / 31 = 0.101 rad, 2 pi / 31 =
// 0.203 rad) in yaw modulo yaw_period (yaw cells wrap around), each at least twice the
// nearness. The particles near p then lie in p's own cell or the neighbour on the side of the
// cell's middle that p lies on (p under half a cell from the lower edge: none in the cell above,
// else none in the one below), with a margin far above the rounding of coordinates within
// LogLimits::coordinate: 2 cells a dimension, 16 in all.
constexpr double kCell = 0.0105;
constexpr int kYawCells = 31;
constexpr std::int64_t kCellReach = (std::int64_t{1} << 18) - 1;  // clamped: 19 bits a coordinate

// v's cell and the neighbour on v's side of its middle, clamped to +-kCellReach.
std::array<std::int64_t, 2> position_cells(double v) {
  const double c = std::floor(v / kCell);
  if (std::isnan(c)) return {0, 0};  // NaN is near nothing: any cell will do
  const double side = v / kCell - c < 0.5 ? -1 : 1;
  const auto clamped = [](double x) {
    return static_cast<std::int64_t>(
        std::clamp(x, static_cast<double>(-kCellReach), static_cast<double>(kCellReach)));
  };
  return {clamped(c), clamped(c + side)};
}

std::array<std::int64_t, 2> yaw_cells(double yaw, double yaw_period) {
  const double width = yaw_period / kYawCells;
  double u = std::fmod(yaw, yaw_period);  // exact
  if (std::isnan(u)) return {0, 0};
  if (u < 0) u += yaw_period;
  const int c = std::min(static_cast<int>(u / width), kYawCells - 1);
  const int side = u / width - c < 0.5 ? -1 : 1;
  return {c, (c + side + kYawCells) % kYawCells};
}

std::uint64_t cell_key(std::int64_t x, std::int64_t y, std::int64_t z, std::int64_t yaw) {
  const auto part = [](std::int64_t c) { return static_cast<std::uint64_t>(c + kCellReach + 1); };
  return (((part(x) << 19 | part(y)) << 19 | part(z)) << 5) | static_cast<std::uint64_t>(yaw);
}

}  // namespace

std::vector<DrawnParticle> merge_near_particles(const std::vector<ReplayParticle>& belief,
                                                double yaw_period) {
  if (yaw_period != std::numbers::pi && yaw_period != 2 * std::numbers::pi) {
    throw std::invalid_argument("merge_near_particles: yaw_period must be pi or 2 pi");
  }
  constexpr std::size_t none = static_cast<std::size_t>(-1);
  std::vector<DrawnParticle> drawn;
  std::vector<std::size_t> next;  // the next drawn box in the same cell, or none
  struct Chain {
    std::size_t head, tail;
  };
  std::unordered_map<std::uint64_t, Chain> cells;  // each cell's drawn boxes, in order
  cells.reserve(belief.size());
  for (const ReplayParticle& p : belief) {
    const auto cx = position_cells(p.x);
    const auto cy = position_cells(p.y);
    const auto cz = position_cells(p.z);
    const auto cyaw = yaw_cells(p.yaw, yaw_period);
    // The first drawn box near p: the least index over the cells where one can lie.
    std::size_t first = none;
    for (int k = 0; k < 16; ++k) {
      const auto c =
          cells.find(cell_key(cx[k & 1], cy[(k >> 1) & 1], cz[(k >> 2) & 1], cyaw[k >> 3]));
      if (c == cells.end()) continue;
      for (std::size_t d = c->second.head; d != none && d < first; d = next[d]) {
        if (near(p, drawn[d].p, yaw_period)) first = d;
      }
    }
    if (first != none) {
      drawn[first].weight += p.weight;
      continue;
    }
    const std::size_t d = drawn.size();
    drawn.push_back({p, p.weight});
    next.push_back(none);
    const auto [c, fresh] = cells.try_emplace(cell_key(cx[0], cy[0], cz[0], cyaw[0]), Chain{d, d});
    if (!fresh) {
      next[c->second.tail] = d;
      c->second.tail = d;
    }
  }
  return drawn;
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
