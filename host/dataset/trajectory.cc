#include "host/dataset/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "host/io/durable_file.h"

namespace deeptam {
namespace dataset {

Status read_tum_trajectory(TextFile* file, List<StampedPose>* out, std::string* error) {
  out->clear();
  List<int> line_of;
  TextLine line;
  while (file->next(&line, /*commas=*/true)) {
    if (line.count != 8 || line.overflow) {
      *error =
          file->error_at(line.number, "expected 8 fields (timestamp tx ty tz qx qy qz qw), found " +
                                          std::to_string(line.count));
      return Status::kInvalidArgument;
    }
    double v[8];
    if (!parse_doubles(*file, line, 0, 8, v, error)) return Status::kInvalidArgument;
    StampedPose& s = out->emplace_back();
    s.t = v[0];
    s.p = Eigen::Vector3d(v[1], v[2], v[3]);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    const double n = q.norm();
    if (!(n > 1e-9)) {
      *error = file->error_at(line.number, "zero quaternion");
      return Status::kInvalidArgument;
    }
    if (!std::isfinite(n)) {
      *error = file->error_at(line.number, "quaternion norm overflows (not finite)");
      return Status::kInvalidArgument;
    }
    s.q = Eigen::Quaterniond(q.coeffs() / n);
    line_of.push_back(line.number);
  }
  // Sort by stamp (stable: equal stamps keep file order, so the duplicate error names the later).
  List<size_t> order;
  for (size_t i = 0; i < out->size(); ++i) order.push_back(i);
  std::stable_sort(order.data(), order.data() + order.size(),
                   [&](size_t x, size_t y) { return (*out)[x].t < (*out)[y].t; });
  for (size_t k = 1; k < order.size(); ++k) {
    if ((*out)[order[k]].t == (*out)[order[k - 1]].t) {
      *error = file->error_at(line_of[order[k]], "duplicate timestamp (also on line " +
                                                     std::to_string(line_of[order[k - 1]]) + ")");
      return Status::kInvalidArgument;
    }
  }
  List<StampedPose> sorted;
  for (size_t k = 0; k < order.size(); ++k) sorted.push_back((*out)[order[k]]);
  *out = std::move(sorted);
  return Status::kOk;
}

Status read_tum_trajectory(const std::string& path, List<StampedPose>* out, std::string* error) {
  TextFile f;
  DEEPTAM_RETURN_IF_ERROR(f.open(path, error));
  return read_tum_trajectory(&f, out, error);
}

std::string format_tum_line(const StampedPose& pose) {
  Eigen::Quaterniond q = pose.q.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  char line[256];
  std::snprintf(line, sizeof line, "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", pose.t, pose.p.x(),
                pose.p.y(), pose.p.z(), q.x(), q.y(), q.z(), q.w());
  return line;
}

Status write_tum_trajectory(const std::string& path, const StampedPose* poses, size_t n,
                            std::string* error) {
  std::string text;
  for (size_t i = 0; i < n; ++i) text += format_tum_line(poses[i]);
  return io::write_file_atomic(path, text.data(), text.size(), error);
}

void associate(const double* a, size_t na, const double* b, size_t nb, double max_difference,
               List<Match>* out) {
  out->clear();
  List<size_t> bs;  // b sorted by stamp
  for (size_t j = 0; j < nb; ++j) bs.push_back(j);
  std::sort(bs.data(), bs.data() + bs.size(), [&](size_t x, size_t y) { return b[x] < b[y]; });
  struct Candidate {
    double diff;
    size_t a, b;
  };
  List<Candidate> cand;
  for (size_t i = 0; i < na; ++i) {
    const double lo = a[i] - max_difference;
    const size_t* first = std::lower_bound(bs.data(), bs.data() + bs.size(), lo,
                                           [&](size_t j, double v) { return b[j] < v; });
    for (const size_t* it = first; it != bs.data() + bs.size() && b[*it] <= a[i] + max_difference;
         ++it) {
      const double d = std::abs(a[i] - b[*it]);
      if (d < max_difference) cand.push_back({d, i, *it});
    }
  }
  std::sort(cand.data(), cand.data() + cand.size(), [&](const Candidate& x, const Candidate& y) {
    if (x.diff != y.diff) return x.diff < y.diff;
    if (a[x.a] != a[y.a]) return a[x.a] < a[y.a];
    if (b[x.b] != b[y.b]) return b[x.b] < b[y.b];
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  synthetic::HeapArray<uint8_t> used_a(na), used_b(nb);
  for (size_t k = 0; k < cand.size(); ++k) {
    const Candidate& c = cand[k];
    if (used_a[c.a] || used_b[c.b]) continue;
    used_a[c.a] = 1;
    used_b[c.b] = 1;
    out->push_back({c.a, c.b});
  }
  std::sort(out->data(), out->data() + out->size(), [&](const Match& x, const Match& y) {
    return a[x.a] != a[y.a] ? a[x.a] < a[y.a] : x.a < y.a;
  });
}

}  // namespace dataset
}  // namespace deeptam
