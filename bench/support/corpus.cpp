#include "support/corpus.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace tbe::bench {
namespace {

// %.6f of a double, "-inf" for a dropped particle's weight; "-0.000000" is written as such (the
// same value always gives the same bytes).
std::string fixed6(double v) {
  if (std::isinf(v)) return v < 0 ? "-inf" : "inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f", v);
  return buf;
}

std::string exact(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

[[noreturn]] void bad(const std::string& path, std::size_t line, const std::string& what) {
  throw std::runtime_error(path + ":" + std::to_string(line) + ": " + what);
}

}  // namespace

std::string phase_of(std::size_t iteration, std::size_t iterations) {
  const std::size_t third = 3 * (iteration - 1) / std::max<std::size_t>(iterations, 1);
  return third == 0 ? "early" : third == 1 ? "middle" : "late";
}

void write_entry(std::ostream& out, const CorpusEntry& e) {
  const Belief& b = e.belief;
  out << "entry " << e.seed << ' ' << e.iteration << ' ' << e.iterations << ' ' << e.phase << ' '
      << b.size() << ' ' << e.chosen << ' ' << exact(e.expected_gain) << '\n';
  double s[kRobotStateSize];
  flatten(e.start, s);
  out << "start";
  for (double v : s) out << ' ' << exact(v);
  out << '\n';
  for (std::size_t i = 0; i < b.size(); ++i) {
    out << fixed6(b.x[i]) << ' ' << fixed6(b.y[i]) << ' ' << fixed6(b.z[i]) << ' ';
    // Upright (tilted by at most 1e-6 rad, the rounding's size): its yaw says it all.
    if (std::hypot(b.qx[i], b.qy[i]) <= 0.5e-6) {
      out << fixed6(b.yaw(i));
    } else {
      out << fixed6(b.qw[i]) << ' ' << fixed6(b.qx[i]) << ' ' << fixed6(b.qy[i]) << ' '
          << fixed6(b.qz[i]);
    }
    out << ' ' << fixed6(b.log_w[i]) << '\n';
  }
}

std::vector<CorpusEntry> read_corpus(const std::string& path, std::string* config_yaml) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open the corpus " + path);
  std::vector<CorpusEntry> out;
  if (config_yaml != nullptr) config_yaml->clear();
  std::string text;
  std::size_t line = 0;
  const auto next = [&](std::istringstream& ls) {
    do {
      if (!std::getline(in, text)) bad(path, line, "unexpected end of file");
      ++line;
    } while (text.empty() || text[0] == '#');
    ls.clear();
    ls.str(text);
  };
  std::istringstream ls;
  while (true) {
    do {
      if (!std::getline(in, text)) return out;
      ++line;
      if (text.rfind("config", 0) == 0 && (text.size() == 6 || text[6] == ' ')) {
        if (!out.empty()) bad(path, line, "a 'config' line after the first entry");
        if (config_yaml != nullptr) {
          *config_yaml += text.substr(std::min<std::size_t>(7, text.size())) + "\n";
        }
        text.clear();
      }
    } while (text.empty() || text[0] == '#');
    ls.clear();
    ls.str(text);
    CorpusEntry e;
    std::string tag;
    std::size_t n = 0;
    if (!(ls >> tag >> e.seed >> e.iteration >> e.iterations >> e.phase >> n >> e.chosen >>
          e.expected_gain) ||
        tag != "entry" || n == 0) {
      bad(path, line, "expected 'entry SEED ITERATION ITERATIONS PHASE N CHOSEN GAIN'");
    }
    next(ls);
    double s[kRobotStateSize];
    ls >> tag;
    for (double& v : s) ls >> v;
    if (!ls || tag != "start") bad(path, line, "expected 'start' and 18 numbers");
    e.start = unflatten(s);
    e.belief.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      next(ls);
      // strtod, not >>, so that a dropped particle's "-inf" reads back.
      double v[8];
      std::size_t fields = 0;
      const char* p = text.c_str();
      for (; fields < 8; ++fields) {
        char* end = nullptr;
        const double x = std::strtod(p, &end);
        if (end == p) break;
        v[fields] = x;
        p = end;
      }
      Pose pose{{v[0], v[1], v[2]}, {1, 0, 0, 0}};
      if (fields == 5) {
        pose.quat = with_yaw(v[3]);
      } else if (fields == 8) {
        const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
        if (!(norm > 0)) bad(path, line, "a zero quaternion");
        pose.quat = {v[3] / norm, v[4] / norm, v[5] / norm, v[6] / norm};
      } else {
        bad(path, line, "expected 'x y z yaw log_w' or 'x y z qw qx qy qz log_w'");
      }
      e.belief.set_pose(i, pose);
      e.belief.log_w[i] = v[fields - 1];
    }
    e.belief.normalise();
    out.push_back(std::move(e));
  }
}

namespace {

struct LoadedCorpus {
  std::vector<CorpusEntry> entries;
  std::string config_yaml;
};

// The file named by the environment variable `env`, else `file`.
LoadedCorpus load_corpus(const char* env, const char* file) {
  const char* named = std::getenv(env);
  LoadedCorpus c;
  c.entries = read_corpus(
      named != nullptr && *named != '\0' ? std::string(named) : std::string(file), &c.config_yaml);
  return c;
}

const LoadedCorpus& loaded_corpus() {
  static const LoadedCorpus corpus = load_corpus("TBE_BENCH_CORPUS", TBE_CORPUS_FILE);
  return corpus;
}

const LoadedCorpus& loaded_cylinder_corpus() {
  static const LoadedCorpus corpus =
      load_corpus("TBE_BENCH_CYLINDER_CORPUS", TBE_CYLINDER_CORPUS_FILE);
  return corpus;
}

}  // namespace

const std::vector<CorpusEntry>& in_episode_corpus() {
  return loaded_corpus().entries;
}

const std::string& in_episode_corpus_config() {
  return loaded_corpus().config_yaml;
}

const std::vector<CorpusEntry>& cylinder_corpus() {
  return loaded_cylinder_corpus().entries;
}

const std::string& cylinder_corpus_config() {
  return loaded_cylinder_corpus().config_yaml;
}

Rng plan_rng(const CorpusEntry& e) {
  return Rng(e.seed).split(RngPurpose::experiment).split(e.iteration).split(1);
}

Belief resample_to(const Belief& b, std::size_t n, const Rng& rng, const PoseNoise& jitter) {
  const std::vector<double> w = b.weights();
  Belief out(n);
  Rng offset = rng.split(RngPurpose::resample);
  const Rng noise = rng.split(RngPurpose::resample_noise);
  const double step = 1.0 / static_cast<double>(n);
  const double u0 = offset.uniform() * step;
  std::size_t a = 0;
  double cum = w.empty() ? 0.0 : w[0];
  std::size_t last_ancestor = b.size();  // none yet
  for (std::size_t j = 0; j < n; ++j) {
    const double u = u0 + static_cast<double>(j) * step;
    while (u >= cum && a + 1 < b.size()) cum += w[++a];
    Pose p = b.pose(a);
    if (a == last_ancestor) {
      Rng r = noise.split(j);
      p.pos[0] += r.normal(0.0, jitter.x);
      p.pos[1] += r.normal(0.0, jitter.y);
      p.quat = with_yaw(r.normal(0.0, jitter.yaw), p.quat);
    }
    last_ancestor = a;
    out.set_pose(j, p);
    out.log_w[j] = 0.0;
  }
  out.normalise();
  return out;
}

}  // namespace tbe::bench
