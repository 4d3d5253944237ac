// Frame-to-frame RGB-D odometry with OpenCV contrib's cv::rgbd (RgbdOdometry, RgbdICPOdometry,
// ICPOdometry): the classical peer of the DeepTAM tracker (issue #8). Frames come through the
// project's dataset reader and canonical resampler (the same 320x240 inputs the networks see),
// and every method writes a TUM trajectory that `deeptam eval traj` scores, so the peer and the
// tracker share one metric implementation. A tool, not library code: it allocates freely.
//
//   deeptam_opencv_odometry_peer --sequence DIR [--frames 400:599] [--out DIR]
//       [--methods rgbd,rgbd_icp,icp] [--size 320x240] [--resize canonical|half]
// --resize canonical (default): geometry::resample_* to the networks' camera (285.17 px at 320x240,
// a few padded border pixels for 7-Scenes). --resize half: a plain 2x decimation for comparison
// (colour cv::INTER_AREA, depth cv::INTER_NEAREST, K = 585/2 with centres (c + 0.5)/2 - 0.5).
// writes OUT/<method>.txt per method and OUT/identity.txt (every pose = the first one).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>
#include <string>
#include <vector>

#include "deeptam/geometry/camera.h"
#include "deeptam/geometry/resample.h"
#include "host/dataset/dataset_source.h"
#include "host/dataset/trajectory.h"
#include "ports/capture/calibration.h"

namespace {

using deeptam::Status;
namespace ds = deeptam::dataset;
namespace geo = deeptam::geometry;

struct Method {
  const char* name;     // output file stem and --methods token
  const char* cv_name;  // cv::rgbd::Odometry::create() name
  cv::Ptr<cv::rgbd::Odometry> odometry;
  std::vector<ds::StampedPose> trajectory;
  Eigen::Isometry3d c2w = Eigen::Isometry3d::Identity();
  int failures = 0;
};

int usage(const char* why) {
  std::fprintf(stderr,
               "opencv_odometry_peer: %s\n"
               "usage: deeptam_opencv_odometry_peer --sequence DIR [--frames A:B] [--out DIR]\n"
               "         [--methods rgbd,rgbd_icp,icp] [--size WxH] [--resize canonical|half]\n",
               why);
  return 2;
}

ds::StampedPose stamped(double t, const Eigen::Isometry3d& c2w) {
  ds::StampedPose sp;
  sp.t = t;
  sp.p = c2w.translation();
  sp.q = Eigen::Quaterniond(c2w.rotation()).normalized();
  return sp;
}

// OpenCV's Rt maps source-frame points to destination-frame points (dst_p = Rt * src_p), i.e.
// T_cur<-prev for src = previous, dst = current.
Eigen::Isometry3d from_cv(const cv::Mat& rt) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = rt.at<double>(r, c);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.matrix() = m;
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  std::string sequence, frames = "400:599", out = ".", methods = "rgbd,rgbd_icp,icp";
  std::string resize = "canonical";
  int width = geo::kCanonicalWidth, height = geo::kCanonicalHeight;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage(("missing value after " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--sequence") {
      sequence = v;
    } else if (a == "--frames") {
      frames = v;
    } else if (a == "--out") {
      out = v;
    } else if (a == "--methods") {
      methods = v;
    } else if (a == "--resize") {
      if (v != "canonical" && v != "half") return usage("--resize: canonical or half");
      resize = v;
    } else if (a == "--size") {
      if (std::sscanf(v.c_str(), "%dx%d", &width, &height) != 2 || width <= 0 || height <= 0)
        return usage("--size: expected WxH");
    } else {
      return usage(("unknown option " + a).c_str());
    }
  }
  if (sequence.empty()) return usage("--sequence is required");

  std::vector<Method> runs;
  const Method known[] = {{"rgbd", "RgbdOdometry", {}, {}, {}, 0},
                          {"rgbd_icp", "RgbdICPOdometry", {}, {}, {}, 0},
                          {"icp", "ICPOdometry", {}, {}, {}, 0}};
  for (size_t s = 0; s <= methods.size();) {
    size_t e = methods.find(',', s);
    if (e == std::string::npos) e = methods.size();
    const std::string tok = methods.substr(s, e - s);
    bool found = false;
    for (const Method& m : known) {
      if (tok == m.name) {
        runs.push_back(m);
        found = true;
      }
    }
    if (!found)
      return usage(("--methods: unknown method '" + tok + "' (rgbd, rgbd_icp, icp)").c_str());
    s = e + 1;
  }

  ds::DatasetOptions dopt;
  std::string error;
  if (!ds::parse_frame_range(frames, &dopt.range, &error))
    return usage(("--frames: " + error).c_str());
  ds::DatasetSource src;
  if (src.open(sequence, dopt) != Status::kOk) {
    std::fprintf(stderr, "opencv_odometry_peer: %s\n", src.last_error());
    return 1;
  }
  const deeptam::capture::SourceInfo& info = src.info();
  if (!info.has_depth) {
    std::fprintf(stderr, "opencv_odometry_peer: %s has no depth\n", sequence.c_str());
    return 1;
  }

  // The project's canonical resampling (docs/design.md 2.6): the networks' camera at WxH.
  geo::ResamplePlan plan;
  if (geo::plan_canonical_resample(deeptam::capture::camera_calibration(info.calibration),
                                   geo::kCanonicalIntrinsics, width, height,
                                   &plan) != Status::kOk) {
    std::fprintf(stderr, "opencv_odometry_peer: cannot map the camera to %dx%d\n", width, height);
    return 1;
  }
  const geo::PinholeCamera cam =
      geo::PinholeCamera::from_normalized(geo::kCanonicalIntrinsics, width, height);
  // The project puts pixel centres at x + 0.5 (PinholeCamera::pixel_ray), OpenCV at x: shift c.
  cv::Mat K =
      (cv::Mat_<float>(3, 3) << cam.fx, 0, cam.cx - 0.5f, 0, cam.fy, cam.cy - 0.5f, 0, 0, 1);
  const bool half = resize == "half";
  if (half) {
    if (info.calibration.width != 2 * width || info.calibration.height != 2 * height) {
      std::fprintf(stderr, "opencv_odometry_peer: --resize half needs a %dx%d source\n", 2 * width,
                   2 * height);
      return 1;
    }
    const deeptam::capture::Calibration& c = info.calibration;
    K = (cv::Mat_<float>(3, 3) << c.fx / 2, 0, (c.cx + 0.5) / 2 - 0.5, 0, c.fy / 2,
         (c.cy + 0.5) / 2 - 0.5, 0, 0, 1);
  }
  for (Method& m : runs) {
    m.odometry = cv::rgbd::Odometry::create(m.cv_name);
    if (m.odometry.empty()) {
      std::fprintf(stderr, "opencv_odometry_peer: cv::rgbd has no %s\n", m.cv_name);
      return 1;
    }
    m.odometry->setCameraMatrix(K);
  }

  // The reader wants 64-byte aligned buffers: over-allocate and align (align64).
  std::vector<uint8_t> rgb_in(info.rgb_bytes() + 64);
  std::vector<float> depth_in(info.depth_elements() + 16);
  auto align64 = [](void* p) {
    return reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(p) + 63) & ~uintptr_t{63});
  };
  deeptam::capture::Frame f;
  f.rgb = static_cast<uint8_t*>(align64(rgb_in.data()));
  f.rgb_capacity = info.rgb_bytes();
  f.depth_m = static_cast<float*>(align64(depth_in.data()));
  f.depth_capacity = info.depth_elements();
  std::vector<uint64_t> rgb_scratch(geo::resample_rgb_scratch_bytes(plan) / 8 + 1);
  std::vector<uint64_t> depth_scratch(geo::resample_depth_scratch_bytes(plan) / 8 + 1);

  cv::Mat rgb(height, width, CV_8UC3), prev_grey, prev_depth, grey, depth(height, width, CV_32FC1);
  std::vector<ds::StampedPose> identity;
  Eigen::Isometry3d first_c2w = Eigen::Isometry3d::Identity();
  int n = 0;
  while (true) {
    if (src.next(&f) != Status::kOk) {
      std::fprintf(stderr, "opencv_odometry_peer: %s\n", src.last_error());
      return 1;
    }
    if (f.end_of_stream) break;
    if (!f.has_depth) {
      std::fprintf(stderr, "opencv_odometry_peer: frame %lld has no depth\n",
                   static_cast<long long>(f.index));
      return 1;
    }
    if (half) {
      const cv::Mat full_rgb(f.height, f.width, CV_8UC3, f.rgb),
          full_depth(f.height, f.width, CV_32FC1, f.depth_m);
      cv::resize(full_rgb, rgb, rgb.size(), 0, 0, cv::INTER_AREA);
      cv::resize(full_depth, depth, depth.size(), 0, 0, cv::INTER_NEAREST);
      depth.setTo(std::numeric_limits<float>::quiet_NaN(), depth <= 0);  // the reader's 0 = invalid
    } else if (geo::resample_rgb_u8(plan, f.rgb, static_cast<size_t>(f.width) * 3,
                                    rgb.ptr<uint8_t>(), rgb_scratch.data(),
                                    rgb_scratch.size() * 8) != Status::kOk ||
               geo::resample_depth(plan, f.depth_m, depth.ptr<float>(), depth_scratch.data(),
                                   depth_scratch.size() * 8) != Status::kOk) {
      std::fprintf(stderr, "opencv_odometry_peer: resampling frame %lld failed\n",
                   static_cast<long long>(f.index));
      return 1;
    }
    // Invalid depth is NaN here, which is also cv::rgbd's convention (rescaleDepth).
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    if (n == 0) {
      // Start at the ground-truth pose so the trajectories overlay gt (RPE does not depend on it).
      if (f.has_pose) first_c2w = f.T_c2w();
      for (Method& m : runs) m.c2w = first_c2w;
    } else {
      for (Method& m : runs) {
        cv::Mat rt;
        if (m.odometry->compute(prev_grey, prev_depth, cv::Mat(), grey, depth, cv::Mat(), rt) &&
            !rt.empty()) {
          m.c2w = m.c2w * from_cv(rt).inverse();
        } else {
          ++m.failures;  // keep the previous pose (zero motion), as a tracker that lost the frame
        }
      }
    }
    for (Method& m : runs) m.trajectory.push_back(stamped(f.timestamp, m.c2w));
    identity.push_back(stamped(f.timestamp, first_c2w));
    grey.copyTo(prev_grey);
    depth.copyTo(prev_depth);
    ++n;
  }

  auto write = [&](const std::string& name, const std::vector<ds::StampedPose>& t) {
    std::string err;
    const std::string path = out + "/" + name + ".txt";
    if (ds::write_tum_trajectory(path, t.data(), t.size(), &err) != Status::kOk) {
      std::fprintf(stderr, "opencv_odometry_peer: %s\n", err.c_str());
      return false;
    }
    return true;
  };
  std::printf("frames %d at %dx%d (%s), OpenCV K fx %.4f fy %.4f cx %.2f cy %.2f\n", n, width,
              height, resize.c_str(), static_cast<double>(K.at<float>(0, 0)),
              static_cast<double>(K.at<float>(1, 1)), static_cast<double>(K.at<float>(0, 2)),
              static_cast<double>(K.at<float>(1, 2)));
  for (const Method& m : runs) {
    if (!write(m.name, m.trajectory)) return 1;
    std::printf("%-9s %-16s failures %d of %d\n", m.name, m.cv_name, m.failures, n > 0 ? n - 1 : 0);
  }
  if (!write("identity", identity)) return 1;
  return 0;
}
