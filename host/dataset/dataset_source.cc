#include "host/dataset/dataset_source.h"

#include <dirent.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>

#include "host/dataset/calibration_io.h"
#include "host/dataset/text_file.h"
#include "host/io/image_io.h"

namespace deeptam {
namespace dataset {

namespace {

constexpr uint16_t kSevenScenesInvalidDepth = 65535;
constexpr double kTumDepthFactor = 5000.0;
constexpr double kSevenScenesDepthFactor = 1000.0;
constexpr double kSevenScenesFps = 30.0;  // 7-Scenes has no timestamps: frame_no / 30 s

Status read_index_file(const std::string& path, List<IndexLine>* out, std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_index(&f, out, error);
}

// False with "path:line: timestamp T is not after P on line L (...)" unless t > prev.
bool check_increasing(const TextFile& f, int line, double t, double prev, int prev_line,
                      std::string* error) {
  if (prev_line == 0 || t > prev) return true;
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "timestamp %.6f is not after %.6f on line %d (timestamps out of order)", t, prev,
                prev_line);
  *error = f.error_at(line, buf);
  return false;
}

std::string size_string(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

Status read_index(TextFile* file, List<IndexLine>* out, std::string* error) {
  TextLine line;
  while (file->next(&line)) {
    if (line.count != 2) {
      *error =
          file->error_at(line.number, "expected 2 fields (timestamp filename), found " +
                                          std::to_string(line.count) + (line.overflow ? "+" : ""));
      return Status::kInvalidArgument;
    }
    IndexLine& e = out->emplace_back();
    if (!parse_doubles(*file, line, 0, 1, &e.t, error)) return Status::kInvalidArgument;
    e.file = std::string(line.field[1]);
    e.line = line.number;
    if (out->size() > 1) {
      const IndexLine& p = (*out)[out->size() - 2];
      if (!check_increasing(*file, e.line, e.t, p.t, p.line, error))
        return Status::kInvalidArgument;
    }
  }
  return Status::kOk;
}

Status read_associations(TextFile* file, List<AssociationLine>* out, std::string* error) {
  TextLine line;
  while (file->next(&line)) {
    if (line.count != 4) {
      *error = file->error_at(line.number,
                              "expected 4 fields (t_rgb rgb_file t_depth depth_file), found " +
                                  std::to_string(line.count));
      return Status::kInvalidArgument;
    }
    AssociationLine& e = out->emplace_back();
    if (!parse_doubles(*file, line, 0, 1, &e.t_rgb, error) ||
        !parse_doubles(*file, line, 2, 1, &e.t_depth, error)) {
      return Status::kInvalidArgument;
    }
    e.rgb_file = std::string(line.field[1]);
    e.depth_file = std::string(line.field[3]);
    e.line = line.number;
    if (out->size() > 1) {
      const AssociationLine& p = (*out)[out->size() - 2];
      if (!check_increasing(*file, e.line, e.t_rgb, p.t_rgb, p.line, error)) {
        return Status::kInvalidArgument;
      }
    }
  }
  return Status::kOk;
}

bool parse_layout(const std::string& name, Layout* out) {
  if (name == "auto") {
    *out = Layout::kAuto;
  } else if (name == "tum") {
    *out = Layout::kTum;
  } else if (name == "7scenes") {
    *out = Layout::kSevenScenes;
  } else {
    return false;
  }
  return true;
}

const char* layout_name(Layout layout) {
  switch (layout) {
    case Layout::kAuto:
      return "auto";
    case Layout::kTum:
      return "tum";
    case Layout::kSevenScenes:
      return "7scenes";
  }
  return "?";
}

bool parse_frame_range(const std::string& text, FrameRange* out, std::string* error) {
  FrameRange r;
  if (text.empty()) {
    *out = r;
    return true;
  }
  const size_t colon = text.find(':');
  long long a = 0, b = -1;
  const bool ok =
      colon != std::string::npos && parse_int(std::string_view(text).substr(0, colon), &a) &&
      (colon + 1 == text.size() || parse_int(std::string_view(text).substr(colon + 1), &b));
  if (!ok || a < 0 || (colon + 1 != text.size() && b < a)) {
    *error = "frame range '" + text + "': expected A:B (inclusive, 0 <= A <= B) or A:";
    return false;
  }
  r.first = a;
  r.last = colon + 1 == text.size() ? -1 : b;
  *out = r;
  return true;
}

Status DatasetSource::fail(Status s, std::string message) {
  error_ = std::move(message);
  return s;
}

Status DatasetSource::open(const std::string& dir, const DatasetOptions& options) {
  error_.clear();
  entries_.clear();
  info_ = SourceInfo();
  if (!is_dir(dir)) return fail(Status::kInvalidArgument, dir + ": not a directory");
  Layout layout = options.layout;
  if (layout == Layout::kAuto) {
    if (is_file(join_path(dir, "rgb.txt")) || is_file(join_path(dir, "associations.txt"))) {
      layout = Layout::kTum;
    } else {
      layout = Layout::kSevenScenes;
    }
  }
  layout_ = layout;
  DEEPTAM_RETURN_IF_ERROR(layout == Layout::kTum ? open_tum(dir, options)
                                                 : open_7scenes(dir, options));

  // Explicit calibration overrides the folder's.
  if (!options.intrinsics_file.empty()) {
    const double factor =
        options.depth_factor > 0
            ? options.depth_factor
            : (layout == Layout::kTum ? kTumDepthFactor : kSevenScenesDepthFactor);
    Calibration c;
    DEEPTAM_RETURN_IF_ERROR(read_intrinsics_file(options.intrinsics_file, factor, &c, &error_));
    info_.calibration = c;
  }
  if (!(info_.calibration.fx > 0)) {
    return fail(
        Status::kInvalidArgument,
        dir + ": no calibration (" +
            (layout == Layout::kTum ? "intrinsics.txt" : "camera-intrinsics.txt") +
            " is missing): pass an intrinsics file (fx fy cx cy width height [k1 k2 p1 p2 k3])");
  }

  // Range.
  const int64_t n = static_cast<int64_t>(entries_.size());
  if (n == 0) return fail(Status::kInvalidArgument, dir + ": the sequence has no frames");
  first_ = options.range.first;
  last_ = options.range.last < 0 ? n - 1 : options.range.last;
  if (first_ < 0 || first_ > last_ || last_ >= n) {
    return fail(Status::kInvalidArgument,
                dir + ": frame range " + std::to_string(options.range.first) + ":" +
                    (options.range.last < 0 ? std::string() : std::to_string(options.range.last)) +
                    " is outside the sequence's frames 0:" + std::to_string(n - 1));
  }
  cursor_ = first_;
  info_.frame_count = last_ - first_ + 1;
  info_.first_index = first_;
  for (int64_t i = first_; i <= last_; ++i) {
    const FrameEntry& e = entries_[static_cast<size_t>(i)];
    info_.has_depth = info_.has_depth || !e.depth_path.empty();
    info_.has_ground_truth = info_.has_ground_truth || e.has_pose;
  }

  // Image size from the first frame of the range.
  int w = 0, h = 0;
  const char* why = "";
  const std::string& first_rgb = entries_[static_cast<size_t>(first_)].rgb_path;
  if (synthetic::read_image_rgb8(first_rgb.c_str(), &rgb_scratch_, &w, &h, &why) != Status::kOk) {
    return fail(Status::kInvalidArgument,
                first_rgb + ": cannot decode (PNG or JPEG expected): " + why);
  }
  Calibration& c = info_.calibration;
  if (c.width == 0) {
    c.width = w;
    c.height = h;
  } else if (c.width != w || c.height != h) {
    return fail(Status::kInvalidArgument, first_rgb + ": image is " + size_string(w, h) +
                                              " but the calibration says " +
                                              size_string(c.width, c.height));
  }
  return Status::kOk;
}

Status DatasetSource::open_tum(const std::string& dir, const DatasetOptions& o) {
  const std::string rgb_txt = join_path(dir, "rgb.txt"), depth_txt = join_path(dir, "depth.txt"),
                    assoc_txt = join_path(dir, "associations.txt"),
                    gt_txt = join_path(dir, "groundtruth.txt"),
                    k_txt = join_path(dir, "intrinsics.txt");
  const bool have_rgb = is_file(rgb_txt), have_assoc = is_file(assoc_txt);
  if (!have_rgb && !have_assoc) {
    return fail(Status::kInvalidArgument,
                dir + ": neither rgb.txt nor associations.txt (TUM layout)");
  }
  List<IndexLine> rgb;
  if (have_rgb) DEEPTAM_RETURN_IF_ERROR(read_index_file(rgb_txt, &rgb, &error_));

  if (have_assoc) {
    // t_rgb rgb_file t_depth depth_file, one line per frame.
    TextFile f;
    DEEPTAM_RETURN_IF_ERROR(f.open(assoc_txt, &error_));
    List<AssociationLine> assoc;
    DEEPTAM_RETURN_IF_ERROR(read_associations(&f, &assoc, &error_));
    std::map<std::string, size_t> by_name;
    for (size_t i = 0; i < rgb.size(); ++i) by_name.emplace(rgb[i].file, i);
    if (!have_rgb) {
      // Frames are the associations' rgb entries.
      for (size_t i = 0; i < assoc.size(); ++i) {
        IndexLine& e = rgb.emplace_back();
        e.t = assoc[i].t_rgb;
        e.file = assoc[i].rgb_file;
        e.line = assoc[i].line;
        by_name.emplace(e.file, rgb.size() - 1);
      }
    }
    for (size_t i = 0; i < rgb.size(); ++i) {
      FrameEntry& e = entries_.emplace_back();
      e.timestamp = rgb[i].t;
      e.rgb_path = join_path(dir, rgb[i].file);
    }
    for (size_t i = 0; i < assoc.size(); ++i) {
      const AssociationLine& a = assoc[i];
      const auto it = by_name.find(a.rgb_file);
      if (it == by_name.end()) {
        return fail(Status::kInvalidArgument,
                    f.error_at(a.line, "rgb file '" + a.rgb_file + "' is not in rgb.txt"));
      }
      FrameEntry& e = entries_[it->second];
      if (!e.depth_path.empty()) {
        return fail(Status::kInvalidArgument,
                    f.error_at(a.line, "rgb file '" + a.rgb_file + "' is associated twice"));
      }
      e.depth_path = join_path(dir, a.depth_file);
      e.depth_timestamp = a.t_depth;
    }
  } else {
    for (size_t i = 0; i < rgb.size(); ++i) {
      FrameEntry& e = entries_.emplace_back();
      e.timestamp = rgb[i].t;
      e.rgb_path = join_path(dir, rgb[i].file);
    }
    if (is_file(depth_txt)) {
      List<IndexLine> depth;
      DEEPTAM_RETURN_IF_ERROR(read_index_file(depth_txt, &depth, &error_));
      List<double> ta, tb;
      for (size_t i = 0; i < rgb.size(); ++i) ta.push_back(rgb[i].t);
      for (size_t i = 0; i < depth.size(); ++i) tb.push_back(depth[i].t);
      List<Match> m;
      associate(ta.data(), ta.size(), tb.data(), tb.size(), o.max_difference, &m);
      for (size_t k = 0; k < m.size(); ++k) {
        entries_[m[k].a].depth_path = join_path(dir, depth[m[k].b].file);
        entries_[m[k].a].depth_timestamp = depth[m[k].b].t;
      }
    }
  }

  if (is_file(gt_txt)) {
    List<StampedPose> gt;
    DEEPTAM_RETURN_IF_ERROR(read_tum_trajectory(gt_txt, &gt, &error_));
    List<double> ta, tb;
    for (size_t i = 0; i < entries_.size(); ++i) ta.push_back(entries_[i].timestamp);
    for (size_t i = 0; i < gt.size(); ++i) tb.push_back(gt[i].t);
    List<Match> m;
    associate(ta.data(), ta.size(), tb.data(), tb.size(), o.max_difference, &m);
    for (size_t k = 0; k < m.size(); ++k) {
      entries_[m[k].a].has_pose = true;
      entries_[m[k].a].T_c2w = gt[m[k].b].T_c2w();
    }
  }

  if (is_file(k_txt) && o.intrinsics_file.empty()) {
    bool has_size = false;
    DEEPTAM_RETURN_IF_ERROR(read_tum_intrinsics(k_txt, &info_.calibration, &has_size, &error_));
  }
  return Status::kOk;
}

Status DatasetSource::open_7scenes(const std::string& dir, const DatasetOptions& o) {
  const std::string frames = is_dir(join_path(dir, "frames")) ? join_path(dir, "frames") : dir;
  DIR* d = opendir(frames.c_str());
  if (d == nullptr) return fail(Status::kInvalidArgument, frames + ": cannot list");
  struct Item {
    long long number;
    std::string color;
  };
  List<Item> items;
  while (const dirent* ent = readdir(d)) {
    const std::string name = ent->d_name;
    static const char kPrefix[] = "frame-";
    if (name.compare(0, 6, kPrefix) != 0) continue;
    const size_t dot = name.find('.');
    if (dot == std::string::npos) continue;
    const std::string rest = name.substr(dot);
    if (rest != ".color.png" && rest != ".color.jpg") continue;
    long long num = 0;
    if (!parse_int(std::string_view(name).substr(6, dot - 6), &num) || num < 0) continue;
    items.push_back({num, name});
  }
  closedir(d);
  if (items.size() == 0) {
    return fail(Status::kInvalidArgument,
                frames + ": no frame-NNNNNN.color.png / .color.jpg files (7-Scenes layout)");
  }
  std::sort(items.data(), items.data() + items.size(),
            [](const Item& a, const Item& b) { return a.number < b.number; });
  for (size_t i = 1; i < items.size(); ++i) {
    if (items[i].number == items[i - 1].number) {
      return fail(Status::kInvalidArgument, frames + ": frame " + std::to_string(items[i].number) +
                                                " has both a .color.png and a .color.jpg");
    }
  }
  // Poses are parsed for the requested range only (the range is checked again in open()).
  const int64_t n = static_cast<int64_t>(items.size());
  const int64_t lo = std::max<int64_t>(0, o.range.first);
  const int64_t hi = o.range.last < 0 ? n - 1 : std::min<int64_t>(n - 1, o.range.last);
  for (size_t i = 0; i < items.size(); ++i) {
    FrameEntry& e = entries_.emplace_back();
    const std::string stem = join_path(frames, items[i].color.substr(0, items[i].color.find('.')));
    e.timestamp = static_cast<double>(items[i].number) / kSevenScenesFps;
    e.rgb_path = join_path(frames, items[i].color);
    if (is_file(stem + ".depth.png")) {
      e.depth_path = stem + ".depth.png";
      e.depth_timestamp = e.timestamp;
    }
    const int64_t ii = static_cast<int64_t>(i);
    if (ii >= lo && ii <= hi && is_file(stem + ".pose.txt")) {
      const Status pose = read_pose_matrix(stem + ".pose.txt", &e.T_c2w, &error_);
      if (pose != Status::kOk && !o.pose_errors_at_read) return pose;
      if (pose != Status::kOk) e.pose_error = error_;
      e.has_pose = pose == Status::kOk;
    }
  }
  const std::string k_txt = join_path(dir, "camera-intrinsics.txt");
  if (is_file(k_txt) && o.intrinsics_file.empty()) {
    DEEPTAM_RETURN_IF_ERROR(read_camera_matrix(k_txt, &info_.calibration, &error_));
    info_.calibration.depth_factor = kSevenScenesDepthFactor;
  }
  return Status::kOk;
}

Status DatasetSource::rewind() {
  cursor_ = first_;
  return Status::kOk;
}

Status DatasetSource::next(Frame* frame) {
  if (cursor_ > last_) {
    frame->end_of_stream = true;
    return Status::kOk;
  }
  return read(cursor_++, frame);
}

Status DatasetSource::read(int64_t index, Frame* frame) {
  if (index < first_ || index > last_) {
    return fail(Status::kInvalidArgument, "frame " + std::to_string(index) +
                                              " is outside the range " + std::to_string(first_) +
                                              ":" + std::to_string(last_));
  }
  const Status buffers = check_frame_buffers(info_, *frame);
  if (buffers != Status::kOk) {
    return fail(buffers, buffers == Status::kMisaligned
                             ? "frame buffers must be 64-byte aligned"
                             : "frame buffers missing or too small: rgb needs " +
                                   std::to_string(info_.rgb_bytes()) + " bytes, depth " +
                                   std::to_string(info_.depth_elements()) + " elements");
  }
  const FrameEntry& e = entries_[static_cast<size_t>(index)];
  if (!e.pose_error.empty()) return fail(Status::kInvalidArgument, e.pose_error);
  const Calibration& c = info_.calibration;
  int w = 0, h = 0;
  const char* why = "";
  if (synthetic::read_image_rgb8(e.rgb_path.c_str(), &rgb_scratch_, &w, &h, &why) != Status::kOk) {
    return fail(Status::kInvalidArgument,
                e.rgb_path + ": cannot decode (PNG or JPEG expected): " + why);
  }
  if (w != c.width || h != c.height) {
    return fail(Status::kInvalidArgument, e.rgb_path + ": image is " + size_string(w, h) +
                                              ", the sequence is " +
                                              size_string(c.width, c.height));
  }
  std::memcpy(frame->rgb, rgb_scratch_.data(), info_.rgb_bytes());
  frame->has_depth = false;
  const bool want_depth = frame->depth_u16 != nullptr || frame->depth_m != nullptr;
  if (want_depth && !e.depth_path.empty()) {
    if (synthetic::read_png_gray16(e.depth_path.c_str(), &depth_scratch_, &w, &h, &why) !=
        Status::kOk) {
      return fail(Status::kInvalidArgument,
                  e.depth_path + ": cannot decode (16-bit greyscale PNG expected): " + why);
    }
    if (w != c.width || h != c.height) {
      return fail(Status::kInvalidArgument, e.depth_path + ": depth is " + size_string(w, h) +
                                                ", the colour image " +
                                                size_string(c.width, c.height));
    }
    const size_t n = info_.depth_elements();
    const uint16_t* src = depth_scratch_.data();
    for (size_t i = 0; i < n; ++i) {
      // 65535 is 7-Scenes' "no depth" marker (shared/data/README.md, known issue 1).
      const uint16_t v = src[i] == kSevenScenesInvalidDepth ? 0 : src[i];
      if (frame->depth_u16 != nullptr) frame->depth_u16[i] = v;
      if (frame->depth_m != nullptr) frame->depth_m[i] = static_cast<float>(v / c.depth_factor);
    }
    frame->has_depth = true;
  }
  frame->end_of_stream = false;
  frame->index = index;
  frame->timestamp = e.timestamp;
  frame->width = c.width;
  frame->height = c.height;
  frame->has_pose = e.has_pose;
  frame->T_w2c = e.has_pose ? e.T_c2w.inverse() : Eigen::Isometry3d::Identity();
  frame->calibration = c;
  return Status::kOk;
}

}  // namespace dataset
}  // namespace deeptam
