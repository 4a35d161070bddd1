// tbe.kernels: the numeric kernels on numpy arrays (no copy of the inputs).
#include <array>
#include <string>
#include <vector>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"
#include "tbe/kernels/box_distance.hpp"
#include "tbe/kernels/expected_entropy.hpp"
#include "tbe/kernels/isa.hpp"
#include "tbe/kernels/likelihood.hpp"
#include "tbe/kernels/uniform_kernel.hpp"
#include "tbe/kernels/weight_entropy.hpp"

namespace tbe::python {

namespace {

namespace k = tbe::kernels;

k::Isa isa_of(const std::string& name) {
  for (const k::Isa i : {k::Isa::best, k::Isa::scalar, k::Isa::sse2, k::Isa::avx2,
                         k::Isa::fma3_avx2, k::Isa::avx512f}) {
    if (name == k::isa_name(i)) return i;
  }
  throw InputError("unknown isa '" + name + "'");
}

k::ContactModel model_of(const std::string& name) {
  if (name == "smooth") return k::ContactModel::smooth;
  if (name == "binary") return k::ContactModel::binary;
  throw InputError("model must be 'smooth' or 'binary', not '" + name + "'");
}

std::span<const double> span_of(const py::array& a) {
  return {data_of(a), static_cast<std::size_t>(a.size())};
}

std::span<const std::uint8_t> byte_span(const py::array& a) {
  return {static_cast<const std::uint8_t*>(a.data()), static_cast<std::size_t>(a.size())};
}

// (rows, n) coordinates as SoA column pointers.
std::vector<const double*> columns_of(const py::array& coords) {
  std::vector<const double*> cols;
  for (py::ssize_t d = 0; d < coords.shape(0); ++d)
    cols.push_back(data_of(coords) + d * coords.shape(1));
  return cols;
}

}  // namespace

void bind_kernels(py::module_& parent) {
  py::module_ m = parent.def_submodule(
      "kernels", "The engine's numeric kernels on float64 numpy arrays (C-contiguous, finite).");
  m.def("dispatched_isa", [] { return std::string(k::dispatched_isa_name()); });

  m.def(
      "log_sum_exp",
      [](const py::object& x, const std::string& isa) {
        return k::log_sum_exp(span_of(doubles(x, "x", {-1}, Finite::or_minus_inf)), isa_of(isa));
      },
      py::arg("x"), py::arg("isa") = "best");
  m.def(
      "weight_entropy",
      [](const py::object& log_w, const std::string& isa) {
        return k::weight_entropy(span_of(doubles(log_w, "log_w", {-1}, Finite::or_minus_inf)),
                                 isa_of(isa));
      },
      py::arg("log_w"), py::arg("isa") = "best",
      "H_w = -sum w log w (nats) of the normalised exp(log_w).");
  m.def(
      "expected_weight_entropy",
      [](const py::object& log_w0, const py::object& p_contact, const py::object& hyp_contact,
         const std::string& form, const std::string& isa) {
        const py::array w = doubles(log_w0, "log_w0", {-1}, Finite::or_minus_inf);
        const py::array p = doubles(p_contact, "p_contact", {w.shape(0)});
        const py::array z = bytes(hyp_contact, "hyp_contact");
        if (z.shape(0) != w.shape(0))
          throw InputError("hyp_contact must have the length of log_w0");
        if (form == "grouped") {
          return k::expected_weight_entropy_grouped(span_of(w), span_of(p), byte_span(z),
                                                    isa_of(isa));
        }
        if (form != "pairwise") throw InputError("form must be 'grouped' or 'pairwise'");
        std::vector<double> scratch(k::pairwise_scratch_size(length(w)));
        return k::expected_weight_entropy_pairwise(span_of(w), span_of(p), byte_span(z), scratch,
                                                   isa_of(isa));
      },
      py::arg("log_w0"), py::arg("p_contact"), py::arg("hyp_contact"), py::arg("form") = "grouped",
      py::arg("isa") = "best", "E[H_w] (Eqs. 9-10): hypothesis j reads hyp_contact[j].");

  const auto params = [](double tp, double fp, double gamma) {
    k::ContactModelParams p;
    p.alpha_tp = tp;
    p.alpha_fp = fp;
    p.gamma = gamma;
    return p;
  };
  m.def(
      "contact_probability",
      [params](const py::object& distance, const std::string& model, double alpha_tp,
               double alpha_fp, double gamma, const std::string& isa) {
        const py::array d = doubles(distance, "distance", {-1});
        py::array_t<double> out(d.shape(0));
        k::contact_probability(model_of(model), params(alpha_tp, alpha_fp, gamma), span_of(d),
                               {out.mutable_data(), length(d)}, isa_of(isa));
        return out;
      },
      py::arg("distance"), py::arg("model") = "smooth", py::arg("alpha_tp") = 0.5,
      py::arg("alpha_fp") = 0.1, py::arg("gamma") = 1000.0, py::arg("isa") = "best",
      "P(z = 1 | d) per distance (m): Eq. 21 (smooth) or Hebert et al.'s (binary).");
  m.def(
      "contact_log_likelihood",
      [params](const py::object& distance, bool z, const std::string& model, double alpha_tp,
               double alpha_fp, double gamma, const std::string& isa) {
        const py::array d = doubles(distance, "distance", {-1});
        py::array_t<double> out(d.shape(0));
        k::contact_log_likelihood(model_of(model), params(alpha_tp, alpha_fp, gamma), z, span_of(d),
                                  {out.mutable_data(), length(d)}, isa_of(isa));
        return out;
      },
      py::arg("distance"), py::arg("z"), py::arg("model") = "smooth", py::arg("alpha_tp") = 0.5,
      py::arg("alpha_fp") = 0.1, py::arg("gamma") = 1000.0, py::arg("isa") = "best");

  m.def(
      "particle_entropy",
      [](const py::object& coords, const py::object& log_w, std::size_t rho,
         const std::string& isa) {
        const py::array c = doubles(coords, "coords", {-1, -1});
        const auto n = static_cast<std::size_t>(c.shape(1));
        const py::array w = doubles(log_w, "log_w", {c.shape(1)}, Finite::or_minus_inf);
        const auto dims = static_cast<std::size_t>(c.shape(0));
        const std::vector<const double*> cols = columns_of(c);
        std::vector<double> omega(dims), scratch(k::uniform_kernel_scratch_size(n, dims));
        const k::ParticleEntropy e =
            k::particle_entropy(cols, n, span_of(w), rho, omega, scratch, isa_of(isa));
        return py::dict(py::arg("h_w") = e.h_w, py::arg("h_omega") = e.h_omega,
                        py::arg("log_volume") = e.log_volume, py::arg("h_upper") = e.h_upper,
                        py::arg("omega") = copy_of(omega.data(), {static_cast<py::ssize_t>(dims)}));
      },
      py::arg("coords"), py::arg("log_w"), py::arg("rho") = k::kDefaultRho, py::arg("isa") = "best",
      "Every entropy term of a weighted set: coords (d, n) SoA rows, log_w (n,). Eqs. 4, 5, 8.");

  m.def(
      "box_distance",
      [](const py::object& types, const py::object& sizes, const py::object& positions,
         const py::object& rotations, std::array<double, 3> half_size, const Belief& boxes,
         const std::string& isa) {
        const py::array t = py::array::ensure(types);
        if (!t || t.ndim() != 1 || !(t.dtype().kind() == 'i' || t.dtype().kind() == 'u')) {
          throw InputError("types must be a 1-D integer array (0 sphere, 1 capsule, 2 box)");
        }
        validate(boxes, "box_distance: boxes");
        const py::ssize_t p = t.shape(0);
        const py::array s = doubles(sizes, "sizes", {p, 3});
        const py::array x = doubles(positions, "positions", {p, 3});
        const py::array r = doubles(rotations, "rotations", {p, 3, 3});
        std::vector<k::Primitive> prims(static_cast<std::size_t>(p));
        const py::array_t<std::int64_t> ti = t.cast<py::array_t<std::int64_t>>();
        for (py::ssize_t i = 0; i < p; ++i) {
          const std::int64_t ty = ti.at(i);
          if (ty < 0 || ty > 2)
            throw InputError("types[" + std::to_string(i) + "] must be 0, 1 or 2");
          auto& pr = prims[static_cast<std::size_t>(i)];
          pr.type = static_cast<k::PrimitiveType>(ty);
          std::copy_n(data_of(s) + 3 * i, 3, pr.size);
          std::copy_n(data_of(x) + 3 * i, 3, pr.pos);
          std::copy_n(data_of(r) + 9 * i, 9, pr.mat);
        }
        k::BoxPoses poses{boxes.x, boxes.y, boxes.z, boxes.qw, boxes.qx, boxes.qy, boxes.qz};
        py::array_t<double> out(static_cast<py::ssize_t>(boxes.size()));
        k::box_distance(prims, half_size, poses, {out.mutable_data(), boxes.size()}, isa_of(isa));
        return out;
      },
      py::arg("types"), py::arg("sizes"), py::arg("positions"), py::arg("rotations"),
      py::arg("half_size"), py::arg("boxes"), py::arg("isa") = "best",
      "Signed distance (m) from the primitives (MuJoCo geom conventions) to each box of a "
      "Belief (its columns are read in place; every pose finite and unit, else InputError).");
}

}  // namespace tbe::python
