// Shared pieces of the Python bindings: the checks every numpy argument goes through, and the
// exception types (tbe.Error and its subclasses, created in module.cpp).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <string>

#include "tbe/engine/core/belief.hpp"
#include "tbe/engine/task/episode.hpp"

namespace tbe {
struct ObjectSelection;
}

namespace tbe::python {

namespace py = pybind11;

// What non-finite values an array may hold: none, or -inf too (log-weights of weight 0).
enum class Finite { all, or_minus_inf };

// `obj` as a float64, C-contiguous numpy array of `shape` (-1: any extent) whose every value is
// finite (or -inf, with Finite::or_minus_inf); no copy. Anything else is a tbe::InputError naming
// `name`: not an array, another dtype, another shape, a strided view, a NaN.
py::array doubles(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
                  Finite finite = Finite::all);
// The same for a 1-D bool or uint8 array (contact readings), any length.
py::array bytes(const py::handle& obj, const char* name);

inline const double* data_of(const py::array& a) {
  return static_cast<const double*>(a.data());
}
inline std::size_t length(const py::array& a) {
  return static_cast<std::size_t>(a.shape(0));
}

// A new float64 array of `shape` holding a copy of `src`.
py::array_t<double> copy_of(const double* src, std::initializer_list<py::ssize_t> shape);

// A writable 1-D numpy view of `column`, keeping `owner` (the Python object holding it) alive.
py::array column_view(AlignedVector& column, const py::handle& owner);

// The most worker threads a `threads` argument may ask for: the CLI's --threads bound.
inline constexpr int kMaxThreads = 1024;
// A `threads` argument as an int in [0, kMaxThreads] (0: all cores). Anything else (not an
// integer, negative, above the bound) is a one-line tbe::InputError naming threads and the bound.
int threads_arg(const py::handle& threads);

// A path argument (str, bytes or os.PathLike) as os.fsencode gives its bytes, whole: a NUL byte
// stays in it, for the engine's loaders to refuse (a C path would end there: another file,
// silently). Anything else is os.fsencode's TypeError.
std::filesystem::path path_arg(const py::handle& path);

// The episode keys (the `object:` and `robot:` sections among them) of a `config` argument:
// None, a tbe.Config or a dict of YAML keys, read as tbe.Config reads it (bind_planning.cpp); a
// bad key or value is a tbe.InputError naming it.
EpisodeConfig episode_config_of(const py::object& config);

// Runs `f` with the GIL released.
template <class F>
decltype(auto) without_gil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

void bind_belief(py::module_& m);
void bind_object(py::module_& m);
void bind_planning(py::module_& m);
void bind_kernels(py::module_& m);
void bind_episode(py::module_& m);

}  // namespace tbe::python
