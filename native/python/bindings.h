#pragma once
// Each binding file registers its stage with HEAD_RECON_BINDINGS(stage) { ... }; module.cpp
// runs them all (in name order) after registering the exception types. Long stages release
// the GIL (py::call_guard<py::gil_scoped_release>) so Blender's UI thread keeps running.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace head_recon::python {

namespace py = pybind11;
using Binder = void (*)(py::module_&);

/// Adds a binder to the registry; called from static initialisers only.
int add_binder(const char* name, Binder binder);

/// The result of f(), run with the GIL released; the GIL is held again on return, so the
/// caller can turn the (C++-only) result into Python objects.
template <class F>
auto without_gil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

}  // namespace head_recon::python

#define HEAD_RECON_BINDINGS(stage)                                                          \
  static void bind_##stage(::head_recon::python::py::module_&);                             \
  [[maybe_unused]] static const int registered_##stage =                                    \
      ::head_recon::python::add_binder(#stage, &bind_##stage);                              \
  static void bind_##stage(::head_recon::python::py::module_& m)
