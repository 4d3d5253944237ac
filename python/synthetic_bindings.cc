// Python bindings of the synthetic renderer (module deeptam_py), for the training scripts.
// Frames are bit-identical to `deeptam render` for the same settings (both go through
// SyntheticSettings -> make_config -> SyntheticSource). Arrays are exposed through the buffer
// protocol, so numpy.asarray(frame.rgb) is zero-copy and numpy is not required.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "host/io/image_io.h"
#include "host/synthetic/settings.h"
#include "host/synthetic/synthetic_source.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace deeptam {
namespace synthetic {
namespace {

// An owned, typed, C-contiguous array exposed through the buffer protocol.
struct Array {
  std::vector<uint8_t> bytes;
  std::vector<py::ssize_t> shape;
  py::ssize_t itemsize = 1;
  std::string format;
  py::buffer_info info() {
    std::vector<py::ssize_t> strides(shape.size());
    py::ssize_t s = itemsize;
    for (size_t i = shape.size(); i-- > 0;) {
      strides[i] = s;
      s *= shape[i];
    }
    return py::buffer_info(bytes.data(), itemsize, format, static_cast<py::ssize_t>(shape.size()),
                           shape, strides);
  }
  template <typename T>
  T* as() {
    return reinterpret_cast<T*>(bytes.data());
  }
};

std::shared_ptr<Array> make_array(std::vector<py::ssize_t> shape, py::ssize_t itemsize,
                                  const char* fmt) {
  auto a = std::make_shared<Array>();
  size_t n = 1;
  for (py::ssize_t d : shape) n *= static_cast<size_t>(d);
  a->bytes.resize(n * static_cast<size_t>(itemsize));
  a->shape = std::move(shape);
  a->itemsize = itemsize;
  a->format = fmt;
  return a;
}

bool c_contiguous(const py::buffer_info& b) {
  py::ssize_t s = b.itemsize;
  for (size_t i = b.shape.size(); i-- > 0;) {
    if (b.shape[i] != 1 && b.strides[i] != s) return false;
    s *= b.shape[i];
  }
  return true;
}

struct PyFrame {
  std::shared_ptr<Array> rgb, depth, depth_u16, face;
  int scene = 0, index = 0;
  double timestamp = 0;
  float exposure = 1;
  std::vector<double> c2w;         // 16, row-major camera-to-world
  std::vector<double> intrinsics;  // fx fy cx cy width height
};

class PySource {
 public:
  explicit PySource(const SyntheticSettings& s) {
    std::string err;
    if (make_config(s, &cfg_, &err) != Status::kOk) throw std::invalid_argument(err);
    if (src_.open(cfg_) != Status::kOk)
      throw std::invalid_argument("invalid settings or unreadable texture folder");
  }

  PyFrame render(int scene, int index, bool with_face) {
    if (scene < 0 || scene >= cfg_.scenes || index < 0 || index >= cfg_.frames)
      throw py::index_error("frame out of range");
    const py::ssize_t H = cfg_.height, W = cfg_.width;
    PyFrame f;
    f.rgb = make_array({H, W, 3}, 1, "B");
    f.depth = make_array({H, W}, 4, "f");
    f.depth_u16 = make_array({H, W}, 2, "H");
    if (with_face) f.face = make_array({H, W}, 4, "i");
    Frame fr;
    fr.rgb = f.rgb->as<uint8_t>();
    fr.depth = f.depth->as<float>();
    fr.face = with_face ? f.face->as<int32_t>() : nullptr;
    Status st;
    {
      py::gil_scoped_release release;
      st = src_.render(scene, index, &fr);
      if (st == Status::kOk)
        depth_to_u16(fr.depth, static_cast<size_t>(H * W), kTumDepthFactor,
                     f.depth_u16->as<uint16_t>());
    }
    if (st != Status::kOk) throw std::runtime_error("render failed");
    f.scene = scene;
    f.index = index;
    f.timestamp = fr.timestamp;
    f.exposure = fr.exposure;
    const Eigen::Matrix4d M = fr.T_c2w.matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) f.c2w.push_back(M(r, c));
    const Intrinsics& k = fr.intrinsics;
    f.intrinsics = {
        k.fx, k.fy, k.cx, k.cy, static_cast<double>(k.width), static_cast<double>(k.height)};
    return f;
  }

  // Renders into caller buffers (e.g. numpy arrays of a training batch): rgb uint8 HxWx3,
  // depth float32 HxW, both C-contiguous and writable. Returns the camera-to-world pose.
  std::vector<double> render_into(int scene, int index, py::buffer rgb, py::buffer depth) {
    if (scene < 0 || scene >= cfg_.scenes || index < 0 || index >= cfg_.frames)
      throw py::index_error("frame out of range");
    py::buffer_info bi = rgb.request(true), di = depth.request(true);
    const size_t n = static_cast<size_t>(cfg_.width) * static_cast<size_t>(cfg_.height);
    if (bi.itemsize != 1 || static_cast<size_t>(bi.size) != 3 * n || di.itemsize != 4 ||
        di.format != "f" || static_cast<size_t>(di.size) != n || !c_contiguous(bi) ||
        !c_contiguous(di)) {
      throw std::invalid_argument("rgb must be uint8 HxWx3 and depth float32 HxW");
    }
    Frame fr;
    fr.rgb = static_cast<uint8_t*>(bi.ptr);
    fr.depth = static_cast<float*>(di.ptr);
    Status st;
    {
      py::gil_scoped_release release;
      st = src_.render(scene, index, &fr);
    }
    if (st != Status::kOk) throw std::runtime_error("render failed");
    std::vector<double> out;
    const Eigen::Matrix4d M = fr.T_c2w.matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) out.push_back(M(r, c));
    return out;
  }

  const SyntheticConfig& config() const { return cfg_; }

 private:
  SyntheticConfig cfg_;
  SyntheticSource src_;
};

std::shared_ptr<Array> png_rgb8(const std::string& path) {
  HeapArray<uint8_t> rgb;
  int w = 0, h = 0;
  if (read_image_rgb8(path.c_str(), &rgb, &w, &h) != Status::kOk)
    throw std::runtime_error("cannot read " + path);
  auto a = make_array({h, w, 3}, 1, "B");
  std::memcpy(a->bytes.data(), rgb.data(), rgb.size());
  return a;
}

std::shared_ptr<Array> png_gray16(const std::string& path) {
  HeapArray<uint16_t> d;
  int w = 0, h = 0;
  if (read_png_gray16(path.c_str(), &d, &w, &h) != Status::kOk)
    throw std::runtime_error("cannot read " + path);
  auto a = make_array({h, w}, 2, "H");
  std::memcpy(a->bytes.data(), d.data(), d.size() * 2);
  return a;
}

}  // namespace
}  // namespace synthetic
}  // namespace deeptam

void deeptam::python::register_synthetic(py::module_& m) {
  using namespace deeptam::synthetic;
  py::class_<Array, std::shared_ptr<Array>>(m, "Array", py::buffer_protocol())
      .def_buffer([](Array& a) { return a.info(); })
      .def_property_readonly("shape", [](const Array& a) { return py::tuple(py::cast(a.shape)); })
      .def("tobytes", [](const Array& a) {
        return py::bytes(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
      });
  py::class_<PyFrame>(m, "Frame")
      .def_readonly("rgb", &PyFrame::rgb, "uint8 HxWx3 (buffer protocol)")
      .def_readonly("depth", &PyFrame::depth, "float32 HxW metres, 0 = invalid")
      .def_readonly("depth_u16", &PyFrame::depth_u16, "uint16 HxW, metres x 5000 (as the PNG)")
      .def_readonly("face", &PyFrame::face, "int32 HxW visible face (with_face=True), else None")
      .def_readonly("scene", &PyFrame::scene)
      .def_readonly("index", &PyFrame::index)
      .def_readonly("timestamp", &PyFrame::timestamp)
      .def_readonly("exposure", &PyFrame::exposure)
      .def_readonly("c2w", &PyFrame::c2w, "camera-to-world 4x4, row-major, 16 floats")
      .def_readonly("intrinsics", &PyFrame::intrinsics, "fx fy cx cy width height (0.5-centred)");
  py::class_<PySource>(m, "Source")
      .def(py::init([](int scenes, int frames, const std::string& size, uint64_t seed,
                       const std::string& textures, int threads, const std::string& trajectory,
                       double fps, double max_speed, double max_angular, bool exact_limits,
                       double shake, double exposure_variation, const std::string& intrinsics,
                       bool no_mipmap, bool no_shading, bool clean, float vignetting,
                       float read_noise, float shot_noise, bool depth_noise, bool depth_holes,
                       float min_depth, float max_depth, const std::string& sensor,
                       float depth_hole_fraction, const std::string& depth_shift, float motion_blur,
                       int blur_samples, bool ao, int supersample) {
             SyntheticSettings s;
             s.scenes = scenes, s.frames = frames, s.size = size, s.seed = seed,
             s.textures = textures;
             s.threads = threads, s.trajectory = trajectory, s.fps = fps, s.max_speed = max_speed;
             s.max_angular = max_angular, s.exact_limits = exact_limits, s.shake = shake,
             s.exposure_variation = exposure_variation;
             s.intrinsics = intrinsics, s.no_mipmap = no_mipmap, s.no_shading = no_shading,
             s.clean = clean;
             s.vignetting = vignetting, s.read_noise = read_noise, s.shot_noise = shot_noise;
             s.depth_noise = depth_noise, s.depth_holes = depth_holes, s.min_depth = min_depth,
             s.max_depth = max_depth;
             s.sensor = sensor, s.depth_hole_fraction = depth_hole_fraction,
             s.depth_shift = depth_shift;
             s.motion_blur = motion_blur, s.blur_samples = blur_samples, s.ao = ao,
             s.supersample = supersample;
             return std::make_unique<PySource>(s);
           }),
           "Same options and defaults as `deeptam render` (dashes become underscores).",
           py::arg("scenes") = 1, py::arg("frames") = 100, py::arg("size") = "320x240",
           py::arg("seed") = 0, py::arg("textures") = "", py::arg("threads") = 1,
           py::arg("trajectory") = "mixed", py::arg("fps") = 30.0, py::arg("max_speed") = 1.0,
           py::arg("max_angular") = 90.0, py::arg("exact_limits") = false, py::arg("shake") = 1.0,
           py::arg("exposure_variation") = 0.15, py::arg("intrinsics") = "",
           py::arg("no_mipmap") = false, py::arg("no_shading") = false, py::arg("clean") = false,
           py::arg("vignetting") = 0.25f, py::arg("read_noise") = 1.0f,
           py::arg("shot_noise") = 0.04f, py::arg("depth_noise") = false,
           py::arg("depth_holes") = false, py::arg("min_depth") = 0.0f, py::arg("max_depth") = 0.0f,
           py::arg("sensor") = "exact", py::arg("depth_hole_fraction") = 0.0f,
           py::arg("depth_shift") = "", py::arg("motion_blur") = 0.0f, py::arg("blur_samples") = 5,
           py::arg("ao") = false, py::arg("supersample") = 1)
      .def("render", &PySource::render, py::arg("scene"), py::arg("index"),
           py::arg("with_face") = false,
           "Renders frame `index` of scene `scene` (releases the GIL).")
      .def("render_into", &PySource::render_into, py::arg("scene"), py::arg("index"),
           py::arg("rgb"), py::arg("depth"),
           "Renders into writable buffers (uint8 HxWx3, float32 HxW); returns c2w (16 floats).")
      .def_property_readonly("scenes", [](const PySource& s) { return s.config().scenes; })
      .def_property_readonly("frames", [](const PySource& s) { return s.config().frames; })
      .def_property_readonly("width", [](const PySource& s) { return s.config().width; })
      .def_property_readonly("height", [](const PySource& s) { return s.config().height; })
      .def("__len__", [](const PySource& s) { return s.config().scenes * s.config().frames; });
  m.def("read_png_rgb8", &png_rgb8, "Decodes a PNG/JPEG to uint8 HxWx3");
  m.def("read_png_gray16", &png_gray16, "Decodes a 16-bit greyscale PNG to uint16 HxW");
}
