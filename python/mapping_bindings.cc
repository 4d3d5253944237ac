// Python bindings of lib/mapping's cost volumes (module deeptam_py.mapping), so training builds
// cost volumes with the code that ships. numpy in, new numpy out.
// Layouts: images u8 H×W×3 (RGB, the camera / resampler output) or float32 3×H×W in
// [−0.5, 0.5]; depth / base H×W inverse depth; rotations 3×3 row-major or angle-axis (3,)
// (converted with the op's Rodrigues); outputs float32 NCHW without batch (N×h×w, the
// reference's layout) or, with layout="nhwc", h×w×N; conf h×w. The int8 path returns the
// network input [1, h, w, channels].
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/geometry/se3.h"
#include "deeptam/mapping/cost_volume.h"
#include "deeptam/status.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace deeptam {
namespace python {
namespace {

using namespace deeptam::mapping;  // NOLINT(google-build-using-namespace): binding file
using FArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using U8Array = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

void check(Status s, const char* what) {
  if (s != Status::kOk) throw std::invalid_argument(std::string(what) + ": " + status_string(s));
}

// 64-byte aligned scratch.
struct Scratch {
  explicit Scratch(size_t bytes) : storage(bytes + 64) {}
  void* data() {
    auto p = reinterpret_cast<uintptr_t>(storage.data());
    return reinterpret_cast<void*>((p + 63) / 64 * 64);
  }
  std::vector<uint8_t> storage;
};

CostVolumeConfig make_config(int32_t labels, const std::string& band, const std::string& resolution,
                             int32_t frames, int32_t width, int32_t height) {
  CostVolumeConfig c;
  c.labels = labels;
  if (band == "fixed")
    c.band = CostVolumeBand::kFixed;
  else if (band == "narrow")
    c.band = CostVolumeBand::kNarrow;
  else
    throw std::invalid_argument("band must be 'fixed' or 'narrow'");
  if (resolution == "full")
    c.resolution = CostVolumeResolution::kFull;
  else if (resolution == "half")
    c.resolution = CostVolumeResolution::kHalf;
  else
    throw std::invalid_argument("resolution must be 'full' or 'half'");
  c.frames = frames;
  c.width = width;
  c.height = height;
  check(validate_cost_volume_config(c), "cost volume configuration");
  return c;
}

geometry::NormalizedIntrinsics intrinsics(const py::object& k) {
  if (k.is_none()) return geometry::kCanonicalIntrinsics;
  const FArray a = FArray::ensure(k);
  if (!a || a.size() != 4)
    throw std::invalid_argument("intrinsics must be [fx/W, fy/H, cx/W, cy/H]");
  return {a.data()[0], a.data()[1], a.data()[2], a.data()[3]};
}

Eigen::Matrix3f rotation(const FArray& r) {
  if (r.size() == 3) {
    return geometry::angle_axis_to_rotation_matrix(
        Eigen::Vector3f(r.data()[0], r.data()[1], r.data()[2]));
  }
  if (r.size() != 9) throw std::invalid_argument("rotation must be 3x3 or an angle-axis 3-vector");
  Eigen::Matrix3f R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = r.data()[i * 3 + j];
  return R;
}

Eigen::Vector3f translation(const FArray& t) {
  if (t.size() != 3) throw std::invalid_argument("translation must have 3 elements");
  return {t.data()[0], t.data()[1], t.data()[2]};
}

// u8 H×W×3 image of the given size.
const uint8_t* rgb_u8(const U8Array& a, int32_t* w, int32_t* h) {
  if (a.ndim() != 3 || a.shape(2) != 3) throw std::invalid_argument("u8 images must be HxWx3");
  *h = static_cast<int32_t>(a.shape(0));
  *w = static_cast<int32_t>(a.shape(1));
  return a.data();
}

// A float 3×h×w image from either u8 H×W×3 or float 3×H×W.
std::vector<float> image_chw(const py::array& im, int32_t* w, int32_t* h) {
  if (im.dtype().kind() == 'u' && im.itemsize() == 1) {
    const U8Array a = U8Array::ensure(im);
    const uint8_t* p = rgb_u8(a, w, h);
    std::vector<float> out(static_cast<size_t>(3 * *w * *h));
    check(geometry::decimate_rgb_u8(p, *w, *h, 0, out.data()), "image");
    return out;
  }
  const FArray a = FArray::ensure(im);
  if (!a || a.ndim() != 3 || a.shape(0) != 3) {
    throw std::invalid_argument("float images must be 3xHxW in [-0.5, 0.5]");
  }
  *h = static_cast<int32_t>(a.shape(1));
  *w = static_cast<int32_t>(a.shape(2));
  return std::vector<float>(a.data(), a.data() + a.size());
}

const float* base_of(const CostVolumeConfig& c, const py::object& base, FArray* keep) {
  if (c.band == CostVolumeBand::kFixed) return nullptr;
  if (base.is_none()) throw std::invalid_argument("the narrow band needs base (D_prev, hxw)");
  *keep = FArray::ensure(base);
  if (!*keep || keep->size() != int64_t{c.cv_width()} * c.cv_height()) {
    throw std::invalid_argument("base must be h x w at the cost-volume size");
  }
  return keep->data();
}

// N×h×w planar -> requested layout.
FArray volume_out(const std::vector<float>& v, int32_t n, int32_t h, int32_t w,
                  const std::string& layout) {
  const size_t plane = static_cast<size_t>(h) * static_cast<size_t>(w);
  if (layout == "nchw") {
    FArray out({n, h, w});
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
  }
  if (layout != "nhwc") throw std::invalid_argument("layout must be 'nchw' or 'nhwc'");
  FArray out({h, w, n});
  float* o = out.mutable_data();
  for (size_t p = 0; p < plane; ++p)
    for (int32_t l = 0; l < n; ++l)
      o[p * static_cast<size_t>(n) + static_cast<size_t>(l)] =
          v[static_cast<size_t>(l) * plane + p];
  return out;
}

FArray py_labels(int32_t labels, const std::string& band, const py::object& base, int32_t height,
                 int32_t width, const std::string& layout) {
  const CostVolumeConfig c = make_config(labels, band, "full", 1, width, height);
  FArray keep;
  const float* b = base_of(c, base, &keep);
  std::vector<float> Z(static_cast<size_t>(labels) * static_cast<size_t>(width * height));
  check(cost_volume_labels_f32(c, b, Z.data()), "labels");
  return volume_out(Z, labels, height, width, layout);
}

py::tuple py_frame(const py::array& key, const py::array& frame, const FArray& R, const FArray& t,
                   const py::object& k, int32_t labels, const std::string& band,
                   const py::object& base, const std::string& layout) {
  int32_t w, h, w2, h2;
  const std::vector<float> kc = image_chw(key, &w, &h), fc = image_chw(frame, &w2, &h2);
  if (w != w2 || h != h2) throw std::invalid_argument("key and frame sizes differ");
  const CostVolumeConfig c = make_config(labels, band, "full", 1, w, h);
  FArray keep;
  const float* b = base_of(c, base, &keep);
  const size_t plane = static_cast<size_t>(w * h);
  std::vector<float> rho(static_cast<size_t>(labels) * plane), Z(rho.size());
  FArray conf({h, w});
  Scratch s(cost_volume_frame_f32_scratch_bytes(c));
  check(cost_volume_frame_f32(c, intrinsics(k), kc.data(), fc.data(), rotation(R), translation(t),
                              b, rho.data(), conf.mutable_data(), s.data(),
                              cost_volume_frame_f32_scratch_bytes(c)),
        "cost_volume_frame");
  check(cost_volume_labels_f32(c, b, Z.data()), "labels");
  return py::make_tuple(volume_out(rho, labels, h, w, layout), conf,
                        volume_out(Z, labels, h, w, layout));
}

struct Frames {
  std::vector<U8Array> keep;
  std::vector<CostVolumeFrame> frames;
};

Frames frames_of(const std::vector<py::array>& images, const std::vector<FArray>& rotations,
                 const std::vector<FArray>& translations, int32_t w, int32_t h) {
  if (images.empty() || images.size() != rotations.size() || images.size() != translations.size()) {
    throw std::invalid_argument(
        "frames, rotations and translations must be non-empty, same length");
  }
  Frames f;
  for (size_t i = 0; i < images.size(); ++i) {
    f.keep.push_back(U8Array::ensure(images[i]));
    int32_t fw, fh;
    CostVolumeFrame fr;
    fr.rgb = rgb_u8(f.keep.back(), &fw, &fh);
    if (fw != w || fh != h) throw std::invalid_argument("frame size differs from the keyframe");
    fr.R = rotation(rotations[i]);
    fr.t = translation(translations[i]);
    f.frames.push_back(fr);
  }
  return f;
}

py::tuple py_cost_volume(const U8Array& key, const std::vector<py::array>& images,
                         const std::vector<FArray>& rotations,
                         const std::vector<FArray>& translations, const py::object& k,
                         int32_t labels, const std::string& band, const std::string& resolution,
                         const py::object& base, const std::string& layout) {
  int32_t w, h;
  const uint8_t* kp = rgb_u8(key, &w, &h);
  const Frames f = frames_of(images, rotations, translations, w, h);
  const auto n = static_cast<int32_t>(f.frames.size());
  const CostVolumeConfig c = make_config(labels, band, resolution, n, w, h);
  FArray keep;
  const float* b = base_of(c, base, &keep);
  const size_t vol =
      static_cast<size_t>(labels) * static_cast<size_t>(c.cv_width() * c.cv_height());
  std::vector<float> C(vol), Z(vol);
  Scratch s(cost_volume_f32_scratch_bytes(c));
  check(cost_volume_f32(c, intrinsics(k), kp, f.frames.data(), n, b, C.data(), Z.data(), s.data(),
                        cost_volume_f32_scratch_bytes(c)),
        "cost_volume");
  return py::make_tuple(volume_out(C, labels, c.cv_height(), c.cv_width(), layout),
                        volume_out(Z, labels, c.cv_height(), c.cv_width(), layout));
}

py::array_t<int8_t> py_cost_volume_s8(const U8Array& key, const std::vector<py::array>& images,
                                      const std::vector<FArray>& rotations,
                                      const std::vector<FArray>& translations, const FArray& scales,
                                      const py::array_t<int32_t>& zero_points, const py::object& k,
                                      int32_t labels, const std::string& band,
                                      const std::string& resolution, const py::object& base,
                                      int32_t cost_channel, bool write_rgb) {
  int32_t w, h;
  const uint8_t* kp = rgb_u8(key, &w, &h);
  const Frames f = frames_of(images, rotations, translations, w, h);
  const auto n = static_cast<int32_t>(f.frames.size());
  const CostVolumeConfig c = make_config(labels, band, resolution, n, w, h);
  FArray keep;
  const float* b = base_of(c, base, &keep);
  const int32_t channels = cost_channel + labels;
  const py::array_t<int32_t, py::array::c_style | py::array::forcecast> zp = zero_points;
  if (scales.size() != zp.size() || (scales.size() != 1 && scales.size() != channels)) {
    throw std::invalid_argument("scales / zero_points: one per tensor or one per channel");
  }
  QuantParams qp;
  qp.scale = scales.data();
  qp.zero_point = zp.data();
  qp.count = static_cast<int32_t>(scales.size());
  qp.axis = 3;
  CostVolumeQuant q;
  check(cost_volume_prepare_s8(c, qp, channels, cost_channel, write_rgb, &q), "prepare");
  py::array_t<int8_t> out({1, c.cv_height(), c.cv_width(), channels});
  std::fill(out.mutable_data(), out.mutable_data() + out.size(), int8_t{0});
  TensorView v;
  v.data = out.mutable_data();
  v.dtype = DType::kS8;
  v.h = c.cv_height();
  v.w = c.cv_width();
  v.c = channels;
  v.pixel_stride = channels;
  v.quant = qp;
  Scratch s(cost_volume_scratch_bytes(c));
  check(cost_volume_s8(c, q, intrinsics(k), kp, f.frames.data(), n, b, v, s.data(),
                       cost_volume_scratch_bytes(c)),
        "cost_volume_s8");
  return out;
}

py::tuple py_frame_pose(const DArray& R_key, const DArray& t_key, const DArray& R_frame,
                        const DArray& t_frame) {
  const auto se3 = [](const DArray& R, const DArray& t) {
    if (R.size() != 9 || t.size() != 3) throw std::invalid_argument("poses: R 3x3, t (3,)");
    geometry::Se3 s;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) s.R(i, j) = R.data()[i * 3 + j];
      s.t[i] = t.data()[i];
    }
    return s;
  };
  Eigen::Matrix3f R;
  Eigen::Vector3f t;
  cost_volume_frame_pose(se3(R_key, t_key), se3(R_frame, t_frame), &R, &t);
  FArray Ro({3, 3}), to(3);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) Ro.mutable_data()[i * 3 + j] = R(i, j);
    to.mutable_data()[i] = t[i];
  }
  return py::make_tuple(Ro, to);
}

}  // namespace

void register_mapping(py::module_& m) {
  py::module_ g = m.def_submodule(
      "mapping", "lib/mapping: cost volumes (float32 reference and the int8 fast path)");
  g.attr("COST_DENOMINATOR") = kCostVolumeCostDenominator;
  g.def(
      "downsample2",
      [](const U8Array& rgb) {
        int32_t w, h;
        const uint8_t* p = rgb_u8(rgb, &w, &h);
        py::array_t<uint8_t> out({h / 2, w / 2, 3});
        check(downsample2_rgb_u8(p, w, h, out.mutable_data()), "downsample2");
        return out;
      },
      py::arg("rgb"), "2x2 box mean, rounded half up (u8 HxWx3 -> (H/2)x(W/2)x3).");
  g.def(
      "label_scales",
      [](int32_t labels, const std::string& band) {
        const CostVolumeConfig c = make_config(labels, band, "full", 1, 320, 240);
        FArray out(labels);
        for (int32_t l = 0; l < labels; ++l) out.mutable_data()[l] = cost_volume_label_scale(c, l);
        return out;
      },
      py::arg("labels") = 32, py::arg("band") = "fixed", "lambda_l as float32 linspace.");
  g.def("labels", &py_labels, py::arg("labels") = 32, py::arg("band") = "fixed",
        py::arg("base") = py::none(), py::arg("height") = 240, py::arg("width") = 320,
        py::arg("layout") = "nchw", "Label tensor Z = B * lambda_l (N x h x w).");
  g.def("cost_volume_frame", &py_frame, py::arg("key"), py::arg("frame"), py::arg("rotation"),
        py::arg("translation"), py::arg("intrinsics") = py::none(), py::arg("labels") = 32,
        py::arg("band") = "fixed", py::arg("base") = py::none(), py::arg("layout") = "nchw",
        "Section 7.1 for one frame at the images' size: returns (rho, conf, Z).");
  g.def("cost_volume", &py_cost_volume, py::arg("key"), py::arg("frames"), py::arg("rotations"),
        py::arg("translations"), py::arg("intrinsics") = py::none(), py::arg("labels") = 32,
        py::arg("band") = "fixed", py::arg("resolution") = "full", py::arg("base") = py::none(),
        py::arg("layout") = "nchw",
        "Float32 reference from u8 images (7.1 per frame, 7.2 aggregation): returns (C, Z).");
  g.def("cost_volume_s8", &py_cost_volume_s8, py::arg("key"), py::arg("frames"),
        py::arg("rotations"), py::arg("translations"), py::arg("scales"), py::arg("zero_points"),
        py::arg("intrinsics") = py::none(), py::arg("labels") = 32, py::arg("band") = "fixed",
        py::arg("resolution") = "full", py::arg("base") = py::none(), py::arg("cost_channel") = 3,
        py::arg("write_rgb") = true,
        "Fixed-point fast path: the int8 network input [1, h, w, cost_channel + N].");
  g.def("frame_pose", &py_frame_pose, py::arg("R_key"), py::arg("t_key"), py::arg("R_frame"),
        py::arg("t_frame"), "Keyframe->frame (R, t) from world-to-camera poses, as the mapper.");
  g.def(
      "scratch_bytes",
      [](int32_t labels, const std::string& band, const std::string& resolution, int32_t frames,
         int32_t width, int32_t height) {
        const CostVolumeConfig c = make_config(labels, band, resolution, frames, width, height);
        return py::make_tuple(cost_volume_scratch_bytes(c), cost_volume_f32_scratch_bytes(c));
      },
      py::arg("labels") = 32, py::arg("band") = "fixed", py::arg("resolution") = "full",
      py::arg("frames") = 10, py::arg("width") = 320, py::arg("height") = 240,
      "(fast path, float pipeline) scratch bytes.");
}

}  // namespace python
}  // namespace deeptam
