// deeptam eval traj: ATE / RPE with the TUM RGB-D benchmark definitions
// (host/eval/trajectory_eval.h) and the CLI around them (cli/cmd_eval.cc).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "host/dataset/trajectory.h"
#include "host/eval/trajectory_eval.h"

namespace deeptam {
namespace eval {
namespace {

using dataset::associate;
using dataset::List;
using dataset::Match;
using dataset::StampedPose;
using dataset::write_tum_trajectory;

constexpr double kPi = 3.14159265358979323846;

std::string temp_dir() {
  char tmpl[] = "/tmp/deeptam_eval_XXXXXX";
  const char* d = mkdtemp(tmpl);
  return d ? d : "/tmp";
}

StampedPose pose(double t, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  StampedPose s;
  s.t = t;
  s.p = p;
  s.q = q.normalized();
  return s;
}

List<StampedPose> smooth_trajectory(int n, double fps) {
  List<StampedPose> out;
  for (int i = 0; i < n; ++i) {
    const double t = 100.0 + i / fps;
    const double u = i / fps;
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.3 * std::sin(u), Eigen::Vector3d(1, 2, 0).normalized()) *
        Eigen::AngleAxisd(0.2 * u, Eigen::Vector3d::UnitZ()));
    out.push_back(pose(t, Eigen::Vector3d(std::sin(0.7 * u), 0.5 * std::cos(0.4 * u), 0.2 * u), q));
  }
  return out;
}

EvalResult eval(const List<StampedPose>& gt, const List<StampedPose>& est) {
  EvalResult r;
  std::string error;
  EXPECT_EQ(evaluate_trajectory(gt, est, EvalOptions(), &r, &error), Status::kOk) << error;
  return r;
}

TEST(EvalTraj, IdenticalTrajectoriesGiveZero) {
  const List<StampedPose> gt = smooth_trajectory(90, 30);
  List<StampedPose> est;
  for (size_t i = 0; i < gt.size(); ++i) est.push_back(gt[i]);
  const EvalResult r = eval(gt, est);
  EXPECT_EQ(r.ate.error.count, 90u);
  EXPECT_LT(r.ate.error.rmse, 1e-12);
  EXPECT_EQ(r.rpe_frame.trans.count, 88u);  // TUM drops the pair that ends on the last frame
  EXPECT_LT(r.rpe_frame.trans.rmse, 1e-12);
  EXPECT_LT(r.rpe_frame.rot_deg.rmse, 1e-9);
  EXPECT_GT(r.rpe_second.trans.count, 0u);
  EXPECT_LT(r.rpe_second.trans.rmse, 1e-12);
  EXPECT_LT(r.rpe_second.rot_deg.rmse, 1e-9);
  EXPECT_LT(r.drift_m_per_s, 1e-12);
}

TEST(EvalTraj, ConstantOffsetGivesZeroAteAfterAlignment) {
  const List<StampedPose> gt = smooth_trajectory(120, 30);
  // A constant translation, and separately a constant rigid motion of the whole world.
  const Eigen::Isometry3d world = Eigen::Translation3d(3, -1, 0.5) *
                                  Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.2, 1, 0.3).normalized());
  for (int kind = 0; kind < 2; ++kind) {
    List<StampedPose> est;
    for (size_t i = 0; i < gt.size(); ++i) {
      if (kind == 0) {
        est.push_back(pose(gt[i].t, gt[i].p + Eigen::Vector3d(0.5, -2, 1), gt[i].q));
      } else {
        const Eigen::Isometry3d m = world * gt[i].T_c2w();
        est.push_back(pose(gt[i].t, m.translation(), Eigen::Quaterniond(m.linear())));
      }
    }
    const EvalResult r = eval(gt, est);
    EXPECT_LT(r.ate.error.rmse, 1e-9) << kind;
    EXPECT_LT(r.ate.error.max, 1e-9) << kind;
    // RPE is invariant to a world motion; a pure translation offset leaves it 0 too.
    EXPECT_LT(r.rpe_frame.trans.rmse, 1e-9) << kind;
    EXPECT_LT(r.rpe_second.trans.rmse, 1e-9) << kind;
    EXPECT_LT(r.rpe_second.rot_deg.rmse, 1e-6) << kind;
  }
}

// Three poses at t = 0, 1, 2 s on the x axis, identity rotations.
TEST(EvalTraj, HandComputedThreePoses) {
  List<StampedPose> gt;
  for (int i = 0; i < 3; ++i)
    gt.push_back(pose(i, Eigen::Vector3d(i, 0, 0), Eigen::Quaterniond::Identity()));
  {
    // est x = 0, 1, 2.3. Alignment is a shift by the mean difference 0.1: residuals 0.1, 0.1, 0.2,
    // ATE RMSE sqrt(0.06 / 3) = sqrt(0.02). RPE: the only pair kept is (0, 1) (the TUM tools drop
    // a pair ending on the last frame), and its motions agree: 0.
    List<StampedPose> est;
    const double x[3] = {0, 1, 2.3};
    for (int i = 0; i < 3; ++i)
      est.push_back(pose(i, Eigen::Vector3d(x[i], 0, 0), Eigen::Quaterniond::Identity()));
    const EvalResult r = eval(gt, est);
    EXPECT_NEAR(r.ate.error.rmse, std::sqrt(0.02), 1e-12);
    EXPECT_NEAR(r.ate.error.mean, 0.4 / 3, 1e-12);
    EXPECT_NEAR(r.ate.error.median, 0.1, 1e-12);
    EXPECT_NEAR(r.ate.error.max, 0.2, 1e-12);
    EXPECT_EQ(r.rpe_frame.trans.count, 1u);
    EXPECT_NEAR(r.rpe_frame.trans.rmse, 0, 1e-12);
  }
  {
    // est = gt, but pose 1 is rotated 10 degrees about z. ATE (positions) 0. Pair (0, 1):
    // E = (P1^-1 P0)^-1 (Q1^-1 Q0) = P1 Q1^-1 = (Rz, (1,0,0) - Rz (1,0,0)),
    // |t| = 2 sin(5 deg) = 0.17431149, angle 10 deg; the 1 s delta picks the same pair.
    List<StampedPose> est;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Quaterniond q =
          i == 1 ? Eigen::Quaterniond(Eigen::AngleAxisd(10 * kPi / 180, Eigen::Vector3d::UnitZ()))
                 : Eigen::Quaterniond::Identity();
      est.push_back(pose(i, Eigen::Vector3d(i, 0, 0), q));
    }
    const EvalResult r = eval(gt, est);
    EXPECT_NEAR(r.ate.error.rmse, 0, 1e-12);
    for (const RpeResult* p : {&r.rpe_frame, &r.rpe_second}) {
      EXPECT_EQ(p->trans.count, 1u);
      EXPECT_NEAR(p->trans.rmse, 2 * std::sin(5 * kPi / 180), 1e-12);
      EXPECT_NEAR(p->rot_deg.rmse, 10, 1e-9);
    }
    EXPECT_NEAR(r.drift_m_per_s, 2 * std::sin(5 * kPi / 180), 1e-12);
  }
}

TEST(EvalTraj, AssociationFollowsTumAssociate) {
  // Greedy by smallest difference: b = 0.015 goes to a = 0.01 (diff 0.005), not to a = 0.0
  // (0.015); a = 0.0 then takes b = -0.012. Differences of 0.02 or more never match.
  const double a[] = {0.0, 0.01, 1.0};
  const double b[] = {0.015, -0.012, 1.02};
  List<Match> m;
  associate(a, 3, b, 3, 0.02, &m);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].a, 0u);
  EXPECT_EQ(m[0].b, 1u);
  EXPECT_EQ(m[1].a, 1u);
  EXPECT_EQ(m[1].b, 0u);
}

TEST(EvalTraj, FindClosestIndexMatchesTum) {
  const double s[] = {0, 1, 2, 3, 4};
  EXPECT_EQ(find_closest_index(s, 5, 2.4), 2u);
  EXPECT_EQ(find_closest_index(s, 5, 2.6), 3u);
  EXPECT_EQ(find_closest_index(s, 5, 9), 4u);
  EXPECT_EQ(find_closest_index(s, 5, -3), 0u);
  EXPECT_EQ(find_closest_index(s, 5, 3), 3u);
}

TEST(EvalTraj, MalformedFilesNameFileAndLine) {
  const std::string dir = temp_dir();
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {
      {"# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", ":3: expected 8 fields"},
      {"1 0 0 0 0 0 0 1\r\n2 0 0 x 0 0 0 1\r\n", ":2: field 4 ('x') is not a number"},
      {"1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", ":2: duplicate timestamp"},
      {"1 0 0 0 0 0 0 0\n", ":1: zero quaternion"},
  };
  for (const Case& c : cases) {
    const std::string path = dir + "/bad.txt";
    std::ofstream(path) << c.text;
    List<StampedPose> t;
    std::string error;
    EXPECT_EQ(read_tum_trajectory(path, &t, &error), Status::kInvalidArgument);
    EXPECT_NE(error.find(path + c.expect), std::string::npos) << error;
  }
  // Tabs, commas, CRLF and trailing whitespace are fine; the result is sorted.
  const std::string path = dir + "/ok.txt";
  std::ofstream(path) << "# t x y z qx qy qz qw\r\n2\t1,2,3 0 0 0 2  \t\r\n\r\n1 0 0 0 0 0 0 1\n";
  List<StampedPose> t;
  std::string error;
  ASSERT_EQ(read_tum_trajectory(path, &t, &error), Status::kOk) << error;
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].t, 1);
  EXPECT_EQ(t[1].p, Eigen::Vector3d(1, 2, 3));
  EXPECT_DOUBLE_EQ(t[1].q.w(), 1);
}

// Random, noisy, partly missing and jittered trajectories: the C++ metrics equal an
// independent numpy implementation (tests/cli/eval_traj_reference.py) within 1e-6.
TEST(EvalTraj, AgreesWithNumpyReference) {
  const char* py = "/usr/bin/python3";
  const std::string script = std::string(DEEPTAM_SOURCE_DIR) + "/tests/cli/eval_traj_reference.py";
  if (access(py, X_OK) != 0 || std::system("/usr/bin/python3 -c 'import numpy' 2>/dev/null") != 0) {
    GTEST_SKIP() << "no /usr/bin/python3 with numpy";
  }
  const std::string dir = temp_dir();
  for (int seed = 1; seed <= 4; ++seed) {
    std::mt19937_64 rng(static_cast<uint64_t>(seed));
    std::normal_distribution<double> noise(0, 1);
    std::uniform_real_distribution<double> uni(0, 1);
    const List<StampedPose> full = smooth_trajectory(150 + 40 * seed, 30);
    List<StampedPose> gt, est;
    const Eigen::Isometry3d world =
        Eigen::Translation3d(noise(rng), noise(rng), noise(rng)) *
        Eigen::AngleAxisd(uni(rng) * 3,
                          Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized());
    for (size_t i = 0; i < full.size(); ++i) {
      if (uni(rng) > 0.05) gt.push_back(full[i]);     // gt with gaps
      if (uni(rng) < 0.08) continue;                  // est with other gaps
      const double jitter = (uni(rng) - 0.5) * 0.03;  // some beyond the 0.02 s association
      const Eigen::Isometry3d noisy =
          world * full[i].T_c2w() *
          Eigen::Translation3d(0.01 * noise(rng), 0.01 * noise(rng), 0.01 * noise(rng)) *
          Eigen::AngleAxisd(0.02 * std::abs(noise(rng)),
                            Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized());
      est.push_back(
          pose(full[i].t + jitter, noisy.translation(), Eigen::Quaterniond(noisy.linear())));
    }
    const std::string gpath = dir + "/gt.txt", epath = dir + "/est.txt";
    std::string error;
    ASSERT_EQ(write_tum_trajectory(gpath, gt.data(), gt.size(), &error), Status::kOk);
    ASSERT_EQ(write_tum_trajectory(epath, est.data(), est.size(), &error), Status::kOk);
    // Evaluate what was written (the files round stamps to 1e-6 s and values to 1e-9).
    List<StampedPose> g2, e2;
    ASSERT_EQ(read_tum_trajectory(gpath, &g2, &error), Status::kOk);
    ASSERT_EQ(read_tum_trajectory(epath, &e2, &error), Status::kOk);
    EvalResult r;
    ASSERT_EQ(evaluate_trajectory(g2, e2, EvalOptions(), &r, &error), Status::kOk) << error;

    const std::string out = dir + "/ref.txt";
    const std::string cmd =
        std::string(py) + " " + script + " " + gpath + " " + epath + " > " + out;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::map<std::string, double> ref;
    std::ifstream in(out);
    std::string key;
    double v;
    while (in >> key >> v) ref[key] = v;
    auto check = [&](const std::string& prefix, const ErrorStats& s) {
      ASSERT_EQ(ref.count(prefix + "count"), 1u) << prefix;
      EXPECT_EQ(static_cast<double>(s.count), ref[prefix + "count"]) << prefix;
      EXPECT_NEAR(s.rmse, ref[prefix + "rmse"], 1e-6) << prefix;
      EXPECT_NEAR(s.mean, ref[prefix + "mean"], 1e-6) << prefix;
      EXPECT_NEAR(s.median, ref[prefix + "median"], 1e-6) << prefix;
      EXPECT_NEAR(s.std, ref[prefix + "std"], 1e-6) << prefix;
      EXPECT_NEAR(s.min, ref[prefix + "min"], 1e-6) << prefix;
      EXPECT_NEAR(s.max, ref[prefix + "max"], 1e-6) << prefix;
    };
    SCOPED_TRACE("seed " + std::to_string(seed));
    check("ate_", r.ate.error);
    check("rpe1f_trans_", r.rpe_frame.trans);
    check("rpe1f_rot_", r.rpe_frame.rot_deg);
    check("rpe1s_trans_", r.rpe_second.trans);
    check("rpe1s_rot_", r.rpe_second.rot_deg);
    EXPECT_NEAR(r.drift_m_per_s, ref["drift"], 1e-6);
    EXPECT_GT(r.ate.error.rmse, 1e-3);        // the case is not trivial
    EXPECT_LT(r.ate.error.count, e2.size());  // some stamps fail the 0.02 s association
  }
}

// The `deeptam` program next to the test binaries (or $DEEPTAM_BINARY).
std::string deeptam_binary() {
  if (const char* env = std::getenv("DEEPTAM_BINARY")) return env;
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "";
  std::string self(buf, static_cast<size_t>(n));
  self = self.substr(0, self.rfind('/'));
  return self.substr(0, self.rfind('/')) + "/deeptam";
}

TEST(EvalTraj, CommandLineJsonAndPlot) {
  const std::string bin = deeptam_binary();
  if (access(bin.c_str(), X_OK) != 0) GTEST_SKIP() << "deeptam program not built: " << bin;
  const std::string dir = temp_dir();
  const List<StampedPose> gt = smooth_trajectory(90, 30);
  List<StampedPose> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    est.push_back(pose(gt[i].t,
                       gt[i].p + Eigen::Vector3d(0.01 * std::sin(static_cast<double>(i)), 0, 0),
                       gt[i].q));
  }
  std::string error;
  ASSERT_EQ(write_tum_trajectory(dir + "/gt.txt", gt.data(), gt.size(), &error), Status::kOk);
  ASSERT_EQ(write_tum_trajectory(dir + "/est.txt", est.data(), est.size(), &error), Status::kOk);
  const std::string cmd = bin + " eval traj --gt " + dir + "/gt.txt --est " + dir +
                          "/est.txt --json --plot " + dir + "/plot.png > " + dir + "/out.json";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(dir + "/out.json");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string json = ss.str();
  for (const char* key :
       {"\"ate\"", "\"rpe_1frame\"", "\"rpe_1s\"", "\"drift_m_per_s\"", "\"rmse\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
  }
  std::ifstream png(dir + "/plot.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  // A malformed file is an error naming file:line.
  std::ofstream(dir + "/bad.txt") << "1 2 3\n";
  const std::string bad =
      bin + " eval traj --gt " + dir + "/bad.txt --est " + dir + "/est.txt 2> " + dir + "/err.txt";
  EXPECT_NE(std::system(bad.c_str()), 0);
  std::ifstream err(dir + "/err.txt");
  std::stringstream es;
  es << err.rdbuf();
  EXPECT_NE(es.str().find("bad.txt:1: expected 8 fields"), std::string::npos) << es.str();
}

}  // namespace
}  // namespace eval
}  // namespace deeptam
