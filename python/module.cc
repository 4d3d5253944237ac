// deeptam_py: the project's C++ exposed to the training scripts (train), so that training
// uses the implementation that ships: renderer, keyframe rendering, cost volumes.
#include <pybind11/pybind11.h>

#include "python/bindings.h"

PYBIND11_MODULE(deeptam_py, m) {
  m.doc() = "deeptam-edge C++ for training: synthetic renderer, geometry, cost volumes";
  deeptam::python::register_synthetic(m);
  deeptam::python::register_geometry(m);
  deeptam::python::register_mapping(m);
  deeptam::python::register_quant(m);
}
