// The Python module deeptam_py: one register_<part>() per bindings file.
#ifndef DEEPTAM_PYTHON_BINDINGS_H_
#define DEEPTAM_PYTHON_BINDINGS_H_

#include <pybind11/pybind11.h>

namespace deeptam {
namespace python {

void register_synthetic(pybind11::module_& m);  // synthetic_bindings.cc: the renderer
void register_geometry(pybind11::module_& m);   // geometry_bindings.cc: lib/geometry
void register_mapping(pybind11::module_& m);    // mapping_bindings.cc: lib/mapping cost volumes
void register_quant(pybind11::module_& m);  // quant_bindings.cc: quant/ int8 quantizer, executor

}  // namespace python
}  // namespace deeptam

#endif  // DEEPTAM_PYTHON_BINDINGS_H_
