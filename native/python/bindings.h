#pragma once
// Each binding file registers its stage with HEAD_RECON_BINDINGS(stage, layer) { ... };
// module.cpp runs them in order of layer, then name, after registering the exception types
// and Mesh. A binder whose signatures name another binder's classes takes a higher layer, so
// those classes exist when its docstrings are written. Long stages release the GIL
// (py::call_guard<py::gil_scoped_release>) so Blender's UI thread keeps running.
//
// Every options and result struct is bound with python::Struct: one Python class with the
// struct's fields, whose defaults are the C++ header's (a function's `options` argument
// defaults to a default-constructed struct, python::options_arg).

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace head_recon::python {

namespace py = pybind11;
using Binder = void (*)(py::module_&);

/// Adds a binder to the registry; called from static initialisers only.
int add_binder(int layer, const char* name, Binder binder);

/// Call guard of a binding that runs without the GIL (the call takes only C++ arguments).
using Release = py::call_guard<py::gil_scoped_release>;

/// repr of a field's value on one line: arrays of more than 6 entries and containers of more
/// than 6 items are shown by their shape or size.
std::string short_repr(py::handle value);

/// "Name(field=value, ...)" for an object of a class bound by Struct.
std::string struct_repr(py::handle self, const std::vector<std::string>& fields);

/// A plain C++ struct as a Python class: `Name(**fields)` starts from the C++ defaults and
/// sets the fields given (an unknown name is a TypeError), every field is read-write with
/// its docstring, `_fields` lists them in order, repr shows them, and copy.copy /
/// copy.deepcopy copy the struct. Arrays (Eigen members) read as NumPy arrays that share
/// the struct's memory (read-only; assign a whole array to change one); nested structs
/// read as references, so `options.rbf.k2 = 2` changes `options`.
template <class T>
class Struct {
 public:
  Struct(py::handle scope, const char* name, const char* doc)
      : class_(scope, name, doc), fields_(std::make_shared<Fields>()) {
    std::shared_ptr<Fields> fields = fields_;
    class_.def(py::init([fields](const py::kwargs& kwargs) {
                 T value;
                 for (const auto& [key, item] : kwargs) {
                   const std::string field = py::str(key);
                   auto found = fields->setters.find(field);
                   if (found == fields->setters.end())
                     throw py::type_error("unexpected field '" + field + "'");
                   found->second(value, item);
                 }
                 return value;
               }),
               "The C++ defaults, with the fields given as keywords set.");
    class_.def("__repr__", [fields](py::handle self) { return struct_repr(self, fields->names); });
    class_.def("__copy__", [](const T& value) { return T(value); });
    class_.def("__deepcopy__", [](const T& value, const py::dict&) { return T(value); },
               py::arg("memo"));
  }

  /// Binds the member as the read-write field `name`.
  template <class D>
  Struct& field(const char* name, D T::*member, const char* doc) {
    class_.def_readwrite(name, member, doc);
    fields_->names.emplace_back(name);
    fields_->setters.emplace(name, [member, name](T& value, py::handle item) {
      try {
        value.*member = item.cast<D>();
      } catch (const py::cast_error&) {
        throw py::type_error(std::string("field '") + name + "' cannot be set from a " +
                             std::string(py::str(py::type::handle_of(item).attr("__name__"))));
      }
    });
    class_.attr("_fields") = py::tuple(py::cast(fields_->names));
    return *this;
  }

  /// The class, for methods beyond the fields.
  py::class_<T>& cls() { return class_; }

 private:
  struct Fields {
    std::vector<std::string> names;
    std::map<std::string, std::function<void(T&, py::handle)>> setters;
  };
  py::class_<T> class_;
  std::shared_ptr<Fields> fields_;
};

/// py::arg("options") defaulting to a default-constructed T (T registered already), shown as
/// "T()" in signatures: the defaults live in the C++ header only.
template <class T>
py::arg_v options_arg() {
  static const std::string shown =
      py::type::of<T>().attr("__name__").template cast<std::string>() + "()";
  return py::arg_v("options", T{}, shown.c_str());
}

}  // namespace head_recon::python

#define HEAD_RECON_BINDINGS(stage, layer)                                                   \
  static void bind_##stage(::head_recon::python::py::module_&);                             \
  [[maybe_unused]] static const int registered_##stage =                                    \
      ::head_recon::python::add_binder(layer, #stage, &bind_##stage);                       \
  static void bind_##stage(::head_recon::python::py::module_& m)
