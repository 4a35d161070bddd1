#include "tbe/engine/rollouts/lazy_prediction.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/finite.hpp"
#include "core/headroom.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/engine/rollouts/panda_rollouts.hpp"

namespace tbe {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using detail::all_finite;

}  // namespace

TouchWindow touch_window(const double* dist, std::size_t stride, std::span<const double> sweep,
                         double margin) {
  TouchWindow w;
  if (sweep.empty()) {
    if (!(dist[0] >= margin)) w.any = true;
    return w;
  }
  for (std::size_t s = 0; s < sweep.size(); ++s) {
    const double a = dist[s * stride], b = dist[(s + 1) * stride];
    if (std::isnan(a) || std::isnan(b) || !(std::min(a, b) >= sweep[s] + margin)) {
      if (!w.any) w.first = s;
      w.any = true;
      w.last = s;
    }
  }
  return w;
}

void NearSearchWorkspace::reserve(std::size_t queries, std::size_t primitives) {
  const auto room = [](auto& v, std::size_t n) {
    if (v.capacity() < n) v.reserve(n + n / 2);
  };
  room(order, queries);
  room(active, queries);
  for (auto* v : {&x, &y, &z, &qw, &qx, &qy, &qz, &dist}) room(*v, queries);
  room(prims, primitives);
}

void first_near_steps(const PandaRollouts& rollouts, const ArmOnlyBuffers& arm, std::size_t b,
                      const kernels::BoxPoses& boxes, std::span<const NearQuery> queries,
                      double margin, mjData& d, NearSearchWorkspace& ws,
                      std::span<std::size_t> out) {
  if (out.size() != queries.size()) {
    throw InputError("first_near_steps: out must hold one step per query");
  }
  if (b >= arm.batch || arm.steps == 0) {
    throw InputError("first_near_steps: the arm-only rollout's steps were not recorded");
  }
  for (const NearQuery& q : queries) {
    if (q.first_step > q.last_step || q.last_step >= arm.steps || q.particle >= boxes.x.size()) {
      throw InputError("first_near_steps: a query's steps or particle are out of range");
    }
  }
  std::fill(out.begin(), out.end(), kNoStop);
  const std::size_t nq = queries.size();
  if (nq == 0) return;
  detail::resize_with_headroom(ws.order, nq);
  std::iota(ws.order.begin(), ws.order.end(), std::size_t{0});
  std::sort(ws.order.begin(), ws.order.end(), [&](std::size_t a, std::size_t c) {
    return queries[a].first_step < queries[c].first_step ||
           (queries[a].first_step == queries[c].first_step && a < c);
  });
  if (ws.active.capacity() < nq) ws.active.reserve(nq + nq / 2);
  ws.active.clear();
  for (auto* v : {&ws.x, &ws.y, &ws.z, &ws.qw, &ws.qx, &ws.qy, &ws.qz, &ws.dist}) {
    detail::resize_with_headroom(*v, nq);
  }
  detail::resize_with_headroom(ws.prims, rollouts.primitive_count());

  std::size_t next = 0;  // the next query (in ws.order) to open
  std::size_t k = queries[ws.order[0]].first_step;
  for (;;) {
    while (next < nq && queries[ws.order[next]].first_step <= k)
      ws.active.push_back(ws.order[next++]);
    std::erase_if(ws.active, [&](std::size_t q) { return queries[q].last_step < k; });
    if (ws.active.empty()) {
      if (next == nq) break;
      k = queries[ws.order[next]].first_step;
      continue;
    }
    const double* state = arm.step_state_at(b, k);
    const std::size_t m = ws.active.size();
    if (!all_finite(state, static_cast<int>(kRobotStateSize))) {
      std::fill_n(ws.dist.begin(), m, kNaN);  // a missing step may hold a touch
    } else {
      rollouts.pose_primitives(d, state, ws.prims);
      for (std::size_t j = 0; j < m; ++j) {
        const std::size_t i = queries[ws.active[j]].particle;
        ws.x[j] = boxes.x[i];
        ws.y[j] = boxes.y[i];
        ws.z[j] = boxes.z[i];
        ws.qw[j] = boxes.qw[i];
        ws.qx[j] = boxes.qx[i];
        ws.qy[j] = boxes.qy[i];
        ws.qz[j] = boxes.qz[i];
      }
      const auto col = [m](const std::vector<double>& v) {
        return std::span<const double>(v.data(), m);
      };
      kernels::object_distance(
          ws.prims, *rollouts.index().object.shape,
          {col(ws.x), col(ws.y), col(ws.z), col(ws.qw), col(ws.qx), col(ws.qy), col(ws.qz)},
          {ws.dist.data(), m});
    }
    std::size_t kept = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t q = ws.active[j];
      if (!(ws.dist[j] > margin)) {
        out[q] = k;  // near (or unknown): full physics from here
      } else {
        ws.active[kept++] = q;
      }
    }
    ws.active.resize(kept);
    ++k;
  }
}

void LazyWorkspace::reserve(std::size_t n, std::size_t primitives, std::size_t intervals) {
  sweep.reserve(intervals);
  if (queries.capacity() < n) queries.reserve(n + n / 2);
  if (steps.capacity() < n) steps.reserve(n + n / 2);
  near.reserve(n, primitives);
}

LazyPredictor::LazyPredictor(const PandaRollouts& rollouts, LazyConfig cfg)
    : rollouts_(&rollouts), cfg_(cfg) {
  if (!(cfg_.near_contact_margin >= 0) || !std::isfinite(cfg_.near_contact_margin) ||
      !(cfg_.touch_step_margin >= 0) || !std::isfinite(cfg_.touch_step_margin)) {
    throw InputError("LazyPredictor: the margins must be finite and >= 0");
  }
}

void LazyPredictor::find(const ArmOnlyBuffers& arm, std::size_t b, std::size_t samples,
                         std::size_t period, std::size_t end_step, const kernels::BoxPoses& boxes,
                         std::span<double> dist, std::span<const std::uint8_t> eligible, mjData* d,
                         LazyWorkspace& ws, std::vector<LazyRollout>& out) const {
  const std::size_t n = boxes.x.size();
  const bool step_exact = cfg_.start == LazyStart::near_step;
  if (b >= arm.batch || samples == 0 || samples > arm.samples || period == 0 ||
      dist.size() < samples * n || (!eligible.empty() && eligible.size() != n) ||
      (step_exact && !d)) {
    throw InputError("LazyPredictor::find: sizes do not fit the arm-only rollout");
  }
  // Every particle's distance at every sample, its object resting.
  const kernels::ObjectShape& shape = *rollouts_->index().object.shape;
  for (std::size_t s = 0; s < samples; ++s) {
    kernels::object_distance(arm.primitives_at(b, s), shape, boxes, dist.subspan(s * n, n));
  }
  detail::resize_with_headroom(ws.sweep, samples - 1);
  PandaRollouts::primitive_sweep(arm, b, ws.sweep);

  // The touch windows; at the window's first sample, or searched for the first near step.
  out.clear();
  ws.queries.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!eligible.empty() && !eligible[i]) continue;
    const TouchWindow w = touch_window(dist.data() + i, n, ws.sweep, cfg_.near_contact_margin);
    if (!w.any) continue;  // never near: the box rests, the kernel distances stand
    LazyRollout r;
    r.particle = i;
    r.window = w;
    r.stop_if_untouched_at = std::min(end_step, (w.last + 1) * period);
    if (step_exact) {
      ws.queries.push_back({i, w.first * period, r.stop_if_untouched_at});
    } else {
      r.start_step = w.first * period;
      r.start = arm.robot_state_at(b, w.first);
    }
    out.push_back(r);
  }
  if (!step_exact) return;
  ws.steps.resize(ws.queries.size());
  first_near_steps(*rollouts_, arm, b, boxes, ws.queries, cfg_.touch_step_margin, *d, ws.near,
                   ws.steps);
  std::size_t kept = 0;
  for (std::size_t q = 0; q < out.size(); ++q) {
    if (ws.steps[q] == kNoStop) continue;  // never within the margin at a step: untouched
    out[q].start_step = ws.steps[q];
    out[q].start = unflatten(arm.step_state_at(b, ws.steps[q]));
    out[kept++] = out[q];
  }
  out.resize(kept);
}

LazyPipeline::LazyPipeline(PandaRollouts& rollouts, LazyConfig cfg)
    : rollouts_(&rollouts), predictor_(rollouts, cfg) {}

void LazyPipeline::reserve(std::size_t motions, std::size_t slots, std::size_t n,
                           std::size_t intervals) {
  if (pairs_.size() < motions) pairs_.resize(motions);
  if (ws_.size() < slots) ws_.resize(slots);
  for (LazyWorkspace& ws : ws_) ws.reserve(n, rollouts_->primitive_count(), intervals);
}

void LazyPipeline::find(std::size_t m, std::size_t slot, const ArmOnlyBuffers& arm, std::size_t b,
                        std::size_t samples, std::size_t period, std::size_t end_step,
                        const kernels::BoxPoses& boxes, std::span<double> dist,
                        std::span<const std::uint8_t> eligible, mjData* d) {
  if (m >= pairs_.size() || slot >= ws_.size()) {
    throw InputError("LazyPipeline::find: the motion or slot is beyond reserve()");
  }
  std::vector<LazyRollout>& pairs = pairs_[m];
  pairs.reserve(boxes.x.size());  // at most one per particle: never grows again
  predictor_.find(arm, b, samples, period, end_step, boxes, dist, eligible, d, ws_[slot], pairs);
}

void LazyPipeline::clear() {
  specs_.clear();
  motion_.clear();
  particle_.clear();
}

void LazyPipeline::add_found(std::size_t m, const JointTrajectory& trajectory, std::size_t end_step,
                             const Belief& b) {
  if (m >= pairs_.size()) throw InputError("LazyPipeline::add_found: no such motion");
  for (const LazyRollout& r : pairs_[m]) {
    // From the start step (the arm-only state is exact there) to the motion's end, or untouched
    // to the sample after the window.
    PandaRolloutSpec spec{&trajectory, r.start_step, r.start, b.pose(r.particle)};
    spec.stop_if_untouched_at = r.stop_if_untouched_at;
    spec.end_at = end_step;
    add(m, r.particle, spec);
  }
}

void LazyPipeline::add(std::size_t m, std::size_t particle, const PandaRolloutSpec& spec) {
  if (spec.end_at == kNoStop) throw InputError("LazyPipeline::add: the spec needs its end_at");
  specs_.push_back(spec);
  motion_.push_back(m);
  particle_.push_back(particle);
}

void LazyPipeline::run(const PandaRolloutOptions& opt) {
  period_ = opt.sample_every;
  rollouts_->run(specs_, opt, full_);
}

LazyTake LazyPipeline::take(std::size_t q) const {
  const PandaRolloutSpec& sp = specs_[q];
  const RolloutStatus& st = full_.status[q];
  LazyTake t{motion_[q], particle_[q], st, st.end_step - sp.start_step};
  t.first_sample = (sp.start_step + period_ - 1) / period_;
  // An untouched rollout that stopped early left its later samples unwritten; a touched one
  // stopped by the early-stop force repeated its last state up to its end.
  const bool untouched_stop = !st.touched && st.end_step < sp.end_at;
  t.last_sample = (untouched_stop ? st.end_step : sp.end_at) / period_;
  return t;
}

}  // namespace tbe
