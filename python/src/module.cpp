// `import tbe`: the module, its exception types, the checks of numpy arguments and the guard
// on objects made without __init__.
#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>

#include "common.hpp"
#include "tbe/engine/core/errors.hpp"

namespace tbe::python {

namespace {

std::string dtype_name(const py::array& a) {
  return py::str(a.dtype()).cast<std::string>();
}

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) {
    s += (d ? ", " : "") + std::to_string(a.shape(d));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string shape_text(std::initializer_list<py::ssize_t> shape) {
  std::string s = "(";
  bool first = true;
  for (const py::ssize_t e : shape) {
    s += (first ? "" : ", ") + (e < 0 ? std::string("n") : std::to_string(e));
    first = false;
  }
  return s + (shape.size() == 1 ? ",)" : ")");
}

py::array checked_array(const py::handle& obj, const char* name) {
  if (!py::isinstance<py::array>(obj)) {
    throw InputError(std::string(name) + " must be a numpy array, not " +
                     py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>());
  }
  return py::reinterpret_borrow<py::array>(obj);
}

void check_contiguous(const py::array& a, const char* name) {
  if (!(a.flags() & py::array::c_style)) {
    throw InputError(std::string(name) +
                     " must be C-contiguous (a strided view would need a copy; use "
                     "numpy.ascontiguousarray)");
  }
}

// The guard on uninitialised objects. cls.__new__(cls) makes an object whose __init__ never ran:
// it holds no C++ value, and pybind11 2.10, the first time a method or an argument reads it,
// allocates one with the type's operator_new and uses that memory as the value, never
// constructed (type_caster_generic::load_value) -- a crash, or garbage. Every class the module
// registers gets, as that operator_new, refuse_uninitialised<I>: it allocates nothing and throws
// a TypeError naming the class (slot I of guarded_names), which pybind11's dispatcher raises. It
// is the only use pybind11 makes of operator_new; __init__ (py::init) allocates with new.
constexpr std::size_t kGuardSlots = 64;
std::array<std::string, kGuardSlots> guarded_names;

template <std::size_t I>
void* refuse_uninitialised(std::size_t /*size*/) {
  throw py::type_error(guarded_names[I] +
                       ": uninitialised object (made by __new__ without __init__); it holds no "
                       "value to read");
}

template <std::size_t... I>
constexpr std::array<void* (*)(std::size_t), sizeof...(I)> refusers(std::index_sequence<I...>) {
  return {&refuse_uninitialised<I>...};
}

std::unordered_set<py::detail::type_info*> registered_classes() {
  std::unordered_set<py::detail::type_info*> out;
  for (const auto& entry : py::detail::get_internals().registered_types_cpp) {
    out.insert(entry.second);
  }
  return out;
}

// Guards every class registered since `before` (the module's, whatever bind_* added).
void guard_uninitialised(const std::unordered_set<py::detail::type_info*>& before) {
  static constexpr auto slots = refusers(std::make_index_sequence<kGuardSlots>());
  std::size_t used = 0;
  for (py::detail::type_info* info : registered_classes()) {
    if (before.count(info) != 0) continue;
    if (used == kGuardSlots) py::pybind11_fail("tbe: more bound classes than kGuardSlots");
    const py::handle cls(reinterpret_cast<PyObject*>(info->type));
    std::string module = py::str(cls.attr("__module__"));
    if (module.rfind("tbe._tbe", 0) == 0) module = "tbe" + module.substr(8);
    guarded_names[used] = module + "." + py::str(cls.attr("__qualname__")).cast<std::string>();
    info->operator_new = slots[used++];
  }
}

}  // namespace

py::array doubles(const py::handle& obj, const char* name, std::initializer_list<py::ssize_t> shape,
                  Finite finite) {
  py::array a = checked_array(obj, name);
  if (!a.dtype().is(py::dtype::of<double>())) {
    throw InputError(std::string(name) + " must have dtype float64, not " + dtype_name(a));
  }
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  py::ssize_t d = 0;
  for (const py::ssize_t e : shape) {
    if (!ok) break;
    ok = e < 0 || a.shape(d) == e;
    ++d;
  }
  if (!ok) {
    throw InputError(std::string(name) + " must have shape " + shape_text(shape) + ", not " +
                     shape_text(a));
  }
  check_contiguous(a, name);
  const double* p = data_of(a);
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    const double v = p[i];
    if (std::isfinite(v) || (finite == Finite::or_minus_inf && v == -INFINITY)) continue;
    throw InputError(std::string(name) + " holds " + (std::isnan(v) ? "a NaN" : "an infinity") +
                     " at flat index " + std::to_string(i));
  }
  return a;
}

py::array bytes(const py::handle& obj, const char* name) {
  py::array a = checked_array(obj, name);
  if (!a.dtype().is(py::dtype::of<bool>()) && !a.dtype().is(py::dtype::of<std::uint8_t>())) {
    throw InputError(std::string(name) + " must have dtype bool or uint8, not " + dtype_name(a));
  }
  if (a.ndim() != 1) {
    throw InputError(std::string(name) + " must have shape (n,), not " + shape_text(a));
  }
  check_contiguous(a, name);
  return a;
}

int threads_arg(const py::handle& threads) {
  const std::string bound =
      "threads must be an integer in [0, " + std::to_string(kMaxThreads) + "] (0: all cores), not ";
  const py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(threads.ptr()));
  if (!index) {
    PyErr_Clear();
    std::string shown = py::repr(threads);
    if (shown.size() > 40) shown = shown.substr(0, 37) + "...";
    throw InputError(bound + shown);
  }
  int overflow = 0;
  const long long n = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0) throw InputError(bound + "an integer beyond 64 bits");
  if (n < 0 || n > kMaxThreads) throw InputError(bound + std::to_string(n));
  return static_cast<int>(n);
}

std::filesystem::path path_arg(const py::handle& path) {
  const py::bytes encoded = py::module_::import("os").attr("fsencode")(path);
  return std::filesystem::path(static_cast<std::string>(encoded));  // the size, not strlen
}

py::array_t<double> copy_of(const double* src, std::initializer_list<py::ssize_t> shape) {
  py::array_t<double> out{std::vector<py::ssize_t>(shape)};
  std::copy_n(src, out.size(), out.mutable_data());
  return out;
}

py::array column_view(AlignedVector& column, const py::handle& owner) {
  return py::array_t<double>({static_cast<py::ssize_t>(column.size())}, {sizeof(double)},
                             column.data(), owner);
}

}  // namespace tbe::python

PYBIND11_MODULE(_tbe, m) {
  namespace py = pybind11;
  using namespace tbe::python;
  m.doc() = "tbe: tactile belief-space exploration (the C++ engine, bound with pybind11)";
  m.attr("__version__") = TBE_VERSION;

  // tbe.Error and its subclasses; InputError and SceneError are ValueErrors, MujocoError a
  // RuntimeError. Created once, held for the life of the process.
  static PyObject* error = PyErr_NewException("tbe.Error", PyExc_Exception, nullptr);
  static PyObject* input = PyErr_NewException(
      "tbe.InputError", py::make_tuple(py::handle(error), py::handle(PyExc_ValueError)).ptr(),
      nullptr);
  static PyObject* scene = PyErr_NewException(
      "tbe.SceneError", py::make_tuple(py::handle(error), py::handle(PyExc_ValueError)).ptr(),
      nullptr);
  static PyObject* mujoco = PyErr_NewException(
      "tbe.MujocoError", py::make_tuple(py::handle(error), py::handle(PyExc_RuntimeError)).ptr(),
      nullptr);
  m.attr("Error") = py::handle(error);
  m.attr("InputError") = py::handle(input);
  m.attr("SceneError") = py::handle(scene);
  m.attr("MujocoError") = py::handle(mujoco);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const tbe::InputError& e) {
      PyErr_SetString(input, e.what());
    } catch (const tbe::SceneError& e) {
      PyErr_SetString(scene, e.what());
    } catch (const tbe::MujocoError& e) {
      PyErr_SetString(mujoco, e.what());
    } catch (const tbe::Error& e) {
      PyErr_SetString(error, e.what());
    } catch (const std::invalid_argument& e) {  // the kernels' argument checks
      PyErr_SetString(input, e.what());
    } catch (const std::domain_error& e) {  // a kernel result that would not be a number
      PyErr_SetString(input, e.what());
    }
  });

  const auto before = registered_classes();
  bind_belief(m);
  bind_object(m);
  bind_planning(m);
  bind_kernels(m);
  bind_episode(m);
  guard_uninitialised(before);  // every class just registered, whichever file bound it
}
