// Python bindings of lib/geometry (module deeptam_py), so training renders virtual keyframes and
// builds tracking inputs with exactly the code that ships. numpy arrays in, new numpy arrays out
// (float32 C order; inputs are converted with forcecast). Layouts as the reference ops: images
// C×H×W, depth H×W (or 1×H×W), flow 2×H×W; u8 RGB H×W×3.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/image_ops.h"
#include "deeptam/geometry/render.h"
#include "deeptam/geometry/resample.h"
#include "deeptam/geometry/rotation.h"
#include "deeptam/geometry/tracking_input.h"
#include "deeptam/status.h"
#include "python/bindings.h"

namespace py = pybind11;

namespace deeptam {
namespace python {
namespace {

using namespace deeptam::geometry;  // NOLINT(google-build-using-namespace): binding file
using FArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using U8Array = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

void check(Status s, const char* what) {
  if (s != Status::kOk) throw std::invalid_argument(std::string(what) + ": " + status_string(s));
}

Eigen::Vector3f vec3(const FArray& a, const char* name) {
  if (a.size() != 3) throw std::invalid_argument(std::string(name) + " must have 3 elements");
  const float* p = a.data();
  return {p[0], p[1], p[2]};
}

NormalizedIntrinsics intrinsics(const FArray& a) {
  if (a.size() != 4) throw std::invalid_argument("intrinsics must be [fx/W, fy/H, cx/W, cy/H]");
  const float* p = a.data();
  return {p[0], p[1], p[2], p[3]};
}

FArray vec_out(const Eigen::Vector3f& v) {
  FArray a(3);
  for (int i = 0; i < 3; ++i) a.mutable_data()[i] = v[i];
  return a;
}

// (H, W) of a depth map given as H×W or 1×H×W.
void depth_hw(const FArray& d, int32_t* h, int32_t* w) {
  if (d.ndim() == 2) {
    *h = static_cast<int32_t>(d.shape(0));
    *w = static_cast<int32_t>(d.shape(1));
  } else if (d.ndim() == 3 && d.shape(0) == 1) {
    *h = static_cast<int32_t>(d.shape(1));
    *w = static_cast<int32_t>(d.shape(2));
  } else {
    throw std::invalid_argument("depth must be HxW or 1xHxW");
  }
}

// C×H×W (or H×W as one channel) float image.
void image_chw(const FArray& im, int32_t* c, int32_t* h, int32_t* w) {
  if (im.ndim() == 3) {
    *c = static_cast<int32_t>(im.shape(0));
    *h = static_cast<int32_t>(im.shape(1));
    *w = static_cast<int32_t>(im.shape(2));
  } else if (im.ndim() == 2) {
    *c = 1;
    *h = static_cast<int32_t>(im.shape(0));
    *w = static_cast<int32_t>(im.shape(1));
  } else {
    throw std::invalid_argument("image must be CxHxW or HxW");
  }
}

FArray py_aa_to_R(const FArray& aa) {
  const Eigen::Matrix3f R = angle_axis_to_rotation_matrix(vec3(aa, "aa"));
  FArray out({3, 3});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.mutable_data()[i * 3 + j] = R(i, j);
  return out;
}

FArray py_R_to_aa(const FArray& Rm) {
  if (Rm.size() != 9) throw std::invalid_argument("R must be 3x3 (row-major)");
  Eigen::Matrix3f R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R(i, j) = Rm.data()[i * 3 + j];
  return vec_out(rotation_matrix_to_angle_axis(R));
}

py::tuple py_compose(const FArray& r_prev, const FArray& t_prev, const FArray& dr,
                     const FArray& dt) {
  RelativePose prev, inc;
  prev.r = vec3(r_prev, "r_prev");
  prev.t = vec3(t_prev, "t_prev");
  inc.r = vec3(dr, "dr");
  inc.t = vec3(dt, "dt");
  const RelativePose next = compose_increment(prev, inc);
  return py::make_tuple(vec_out(next.r), vec_out(next.t));
}

FArray py_replace_nonfinite(const FArray& x, float value) {
  FArray y(std::vector<py::ssize_t>(x.shape(), x.shape() + x.ndim()));
  replace_nonfinite(x.data(), static_cast<size_t>(x.size()), value, y.mutable_data());
  return y;
}

FArray py_decimate(const FArray& x, int32_t steps) {
  int32_t c, h, w;
  image_chw(x, &c, &h, &w);
  int32_t oh = h, ow = w;
  for (int32_t s = 0; s < steps; ++s) {
    oh = decimated_size(oh);
    ow = decimated_size(ow);
  }
  FArray y = x.ndim() == 3 ? FArray({c, oh, ow}) : FArray({oh, ow});
  check(decimate(x.data(), c, w, h, steps, y.mutable_data()), "decimate");
  return y;
}

py::tuple py_transfer(const FArray& image, const FArray& depth, const FArray& k,
                      const FArray& rotation, const FArray& translation, bool pass_near,
                      bool inverse_depth, float threshold) {
  int32_t c, h, w, dh, dw;
  image_chw(image, &c, &h, &w);
  depth_hw(depth, &dh, &dw);
  if (dh != h || dw != w) throw std::invalid_argument("image and depth sizes differ");
  TransferOptions opt;
  opt.pass_near = pass_near;
  opt.inverse_depth = inverse_depth;
  opt.depth_visible_threshold = threshold;
  FArray img2({c, h, w}), dep2({1, h, w});
  std::vector<uint8_t> scratch(transfer_keyframe_scratch_bytes(w, h, c));
  check(transfer_keyframe(image.data(), c, depth.data(), w, h, intrinsics(k),
                          angle_axis_to_rotation_matrix(vec3(rotation, "rotation")),
                          vec3(translation, "translation"), opt, img2.mutable_data(),
                          dep2.mutable_data(), scratch.data(), scratch.size()),
        "transfer_keyframe");
  return py::make_tuple(img2, dep2);
}

FArray py_depth_to_flow(const FArray& depth, const FArray& k, const FArray& rotation,
                        const FArray& translation, bool inverse_depth, bool normalize_flow) {
  int32_t h, w;
  depth_hw(depth, &h, &w);
  FArray flow({2, h, w});
  check(depth_to_flow(depth.data(), w, h, intrinsics(k),
                      angle_axis_to_rotation_matrix(vec3(rotation, "rotation")),
                      vec3(translation, "translation"), inverse_depth, normalize_flow,
                      flow.mutable_data()),
        "depth_to_flow");
  return flow;
}

FArray py_warp(const FArray& input, const FArray& flow) {
  int32_t c, h, w;
  image_chw(input, &c, &h, &w);
  if (flow.ndim() != 3 || flow.shape(0) != 2) throw std::invalid_argument("flow must be 2xHxW");
  const auto oh = static_cast<int32_t>(flow.shape(1)), ow = static_cast<int32_t>(flow.shape(2));
  FArray out = input.ndim() == 3 ? FArray({c, oh, ow}) : FArray({oh, ow});
  check(warp_bilinear(input.data(), c, w, h, flow.data(), ow, oh, out.mutable_data()), "warp");
  return out;
}

// u8 H×W×3 or float 3×H×W; keeps the converted array alive in *hold.
ImageRef image_ref(const py::array& a, py::object* hold) {
  ImageRef r;
  if (a.dtype().is(py::dtype::of<uint8_t>())) {
    U8Array u = U8Array::ensure(a);
    if (u.ndim() != 3 || u.shape(2) != 3) throw std::invalid_argument("u8 images are HxWx3");
    r.format = ImageFormat::kRgbU8Hwc;
    r.height = static_cast<int32_t>(u.shape(0));
    r.width = static_cast<int32_t>(u.shape(1));
    r.data = u.data();
    *hold = u;
  } else {
    FArray f = FArray::ensure(a);
    if (!f || f.ndim() != 3 || f.shape(0) != 3) {
      throw std::invalid_argument("float images are 3xHxW in [-0.5, 0.5]");
    }
    r.format = ImageFormat::kRgbF32Chw;
    r.height = static_cast<int32_t>(f.shape(1));
    r.width = static_cast<int32_t>(f.shape(2));
    r.data = f.data();
    *hold = f;
  }
  return r;
}

py::tuple py_tracking_input(const py::array& key_image, const FArray& key_inverse_depth,
                            const py::array& current_image, const FArray& k, const FArray& rotation,
                            const FArray& translation, int32_t level) {
  py::object hold_k, hold_c;
  const ImageRef key = image_ref(key_image, &hold_k);
  const ImageRef cur = image_ref(current_image, &hold_c);
  int32_t h, w;
  depth_hw(key_inverse_depth, &h, &w);
  if (h != key.height || w != key.width) throw std::invalid_argument("depth size != image size");
  const int32_t steps = tracking_level_steps(level);
  if (steps < 0) throw std::invalid_argument("level must be 1 (coarse), 2 or 3 (fine)");
  const int32_t lh = h >> steps, lw = w >> steps;
  FArray flow_input({1, lh, lw, 14}), depth_input({1, lh, lw, 2});
  RelativePose guess;
  guess.r = vec3(rotation, "rotation");
  guess.t = vec3(translation, "translation");
  std::vector<uint8_t> scratch(tracking_input_scratch_bytes(w, h, level));
  check(build_tracking_input(key, key_inverse_depth.data(), cur, intrinsics(k), guess, level,
                             flow_input.mutable_data(), depth_input.mutable_data(), scratch.data(),
                             scratch.size()),
        "build_tracking_input");
  return py::make_tuple(flow_input, depth_input);
}

CameraCalibration calibration(double fx, double fy, double cx, double cy, int32_t width,
                              int32_t height, const py::object& distortion) {
  CameraCalibration c;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.width = width;
  c.height = height;
  if (!distortion.is_none()) {
    const auto d = distortion.cast<std::vector<double>>();
    if (d.size() != 5) throw std::invalid_argument("distortion is (k1, k2, p1, p2, k3)");
    c.has_distortion = true;
    c.k1 = d[0];
    c.k2 = d[1];
    c.p1 = d[2];
    c.p2 = d[3];
    c.k3 = d[4];
  }
  return c;
}

py::dict py_plan(double fx, double fy, double cx, double cy, int32_t width, int32_t height,
                 const py::object& distortion, int32_t out_w, int32_t out_h) {
  ResamplePlan p;
  check(plan_canonical_resample(calibration(fx, fy, cx, cy, width, height, distortion),
                                kCanonicalIntrinsics, out_w, out_h, &p),
        "plan_canonical_resample");
  py::dict d;
  d["sx"] = p.sx;
  d["sy"] = p.sy;
  d["resized_width"] = p.resized_width;
  d["resized_height"] = p.resized_height;
  d["x0"] = p.x0;
  d["y0"] = p.y0;
  d["bilinear"] = p.bilinear;
  d["needs_padding"] = p.needs_padding;
  return d;
}

py::tuple py_canonical_resample(const U8Array& rgb, const py::object& depth_m, double fx, double fy,
                                double cx, double cy, const py::object& distortion, int32_t out_w,
                                int32_t out_h) {
  if (rgb.ndim() != 3 || rgb.shape(2) != 3) throw std::invalid_argument("rgb must be HxWx3 u8");
  const auto h = static_cast<int32_t>(rgb.shape(0)), w = static_cast<int32_t>(rgb.shape(1));
  ResamplePlan p;
  check(plan_canonical_resample(calibration(fx, fy, cx, cy, w, h, distortion), kCanonicalIntrinsics,
                                out_w, out_h, &p),
        "plan_canonical_resample");
  U8Array out_rgb({out_h, out_w, 3});
  std::vector<uint64_t> scratch((resample_rgb_scratch_bytes(p) + 7) / 8);
  check(resample_rgb_u8(p, rgb.data(), static_cast<size_t>(w) * 3, out_rgb.mutable_data(),
                        scratch.data(), scratch.size() * 8),
        "resample_rgb_u8");
  py::object out_depth = py::none();
  if (!depth_m.is_none()) {
    FArray d = FArray::ensure(depth_m);
    if (!d || d.ndim() != 2 || d.shape(0) != h || d.shape(1) != w) {
      throw std::invalid_argument("depth must be HxW metres, same size as rgb");
    }
    FArray od({out_h, out_w});
    std::vector<uint64_t> ds((resample_depth_scratch_bytes(p) + 7) / 8 + 1);
    check(resample_depth(p, d.data(), od.mutable_data(), ds.data(), ds.size() * 8),
          "resample_depth");
    out_depth = od;
  }
  return py::make_tuple(out_rgb, out_depth);
}

}  // namespace

void register_geometry(py::module_& m) {
  py::module_ g = m.def_submodule(
      "geometry", "lib/geometry: rendering, flow, warping, rotations, tracking inputs");
  g.attr("CANONICAL_INTRINSICS") = py::make_tuple(kCanonicalIntrinsics.fx, kCanonicalIntrinsics.fy,
                                                  kCanonicalIntrinsics.cx, kCanonicalIntrinsics.cy);
  g.def("angle_axis_to_rotation_matrix", &py_aa_to_R, py::arg("aa"),
        "Rodrigues (float32, reference order); identity for |aa| <= 1e-6. Returns 3x3.");
  g.def("rotation_matrix_to_angle_axis", &py_R_to_aa, py::arg("R"));
  g.def("compose_increment", &py_compose, py::arg("r_prev"), py::arg("t_prev"), py::arg("dr"),
        py::arg("dt"), "§4.6: R = Rot(dr)·Rot(r_prev), t = dt + Rot(dr)·t_prev. Returns (r, t).");
  g.def("replace_nonfinite", &py_replace_nonfinite, py::arg("x"), py::arg("value") = 0.0f);
  g.def("decimate", &py_decimate, py::arg("x"), py::arg("steps") = 1,
        "§2.5 decimation (x[..., 2y, 2x] per step) of a CxHxW or HxW float array.");
  g.def(
      "transfer_keyframe", &py_transfer, py::arg("image"), py::arg("depth"), py::arg("intrinsics"),
      py::arg("rotation"), py::arg("translation"), py::arg("pass_near") = true,
      py::arg("inverse_depth") = true, py::arg("depth_visible_threshold") = 0.9f,
      "TransferKeyFrame2: returns (image2 CxHxW, depth2 1xHxW); holes NaN / 0 (near) / +inf (far).");
  g.def("depth_to_flow", &py_depth_to_flow, py::arg("depth"), py::arg("intrinsics"),
        py::arg("rotation"), py::arg("translation"), py::arg("inverse_depth") = true,
        py::arg("normalize_flow") = false, "DepthToFlow: returns 2xHxW.");
  g.def("warp", &py_warp, py::arg("input"), py::arg("flow"),
        "Bilinear backward warp (tf.contrib.resampler, zero border) at (x+fx, y+fy).");
  g.def("build_tracking_input", &py_tracking_input, py::arg("key_image"),
        py::arg("key_inverse_depth"), py::arg("current_image"), py::arg("intrinsics"),
        py::arg("rotation"), py::arg("translation"), py::arg("level"),
        "Full-resolution inputs (u8 HxWx3 or float 3xHxW images, HxW inverse depth) -> "
        "(flow_input [1,h,w,14], depth_input [1,h,w,2]) of level 1 (coarse) .. 3 (fine).");
  g.def("canonical_resample_plan", &py_plan, py::arg("fx"), py::arg("fy"), py::arg("cx"),
        py::arg("cy"), py::arg("width"), py::arg("height"), py::arg("distortion") = py::none(),
        py::arg("out_width") = kCanonicalWidth, py::arg("out_height") = kCanonicalHeight);
  g.def("canonical_resample", &py_canonical_resample, py::arg("rgb"), py::arg("depth") = py::none(),
        py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
        py::arg("distortion") = py::none(), py::arg("out_width") = kCanonicalWidth,
        py::arg("out_height") = kCanonicalHeight,
        "§2.6: (rgb u8 HxWx3, depth metres HxW or None) -> (rgb, depth with NaN invalid).");
}

}  // namespace python
}  // namespace deeptam
