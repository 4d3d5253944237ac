// host/io/durable_file.h: atomic whole-file writes and whole-line appends, on a normal
// folder and on a full device (a 16 KiB tmpfs; mounting one needs root, the test skips
// without it).
#include "host/io/durable_file.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "host/io/image_io.h"

namespace deeptam {
namespace io {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> list_dir(const std::string& dir) {
  std::vector<std::string> names;
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return names;
  while (const dirent* e = ::readdir(d)) {
    const std::string n = e->d_name;
    if (n != "." && n != "..") names.push_back(n);
  }
  ::closedir(d);
  return names;
}

class DurableFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/deeptam_durable_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    if (mounted_) ::umount(dir_.c_str());
    for (const std::string& n : list_dir(dir_)) std::remove((dir_ + "/" + n).c_str());
    ::rmdir(dir_.c_str());
  }
  // Makes dir_ a tmpfs of `bytes`; false (the test then skips) without the right to mount.
  bool mount_small_device(size_t bytes) {
    const std::string opt = "size=" + std::to_string(bytes);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, opt.c_str()) == 0;
    return mounted_;
  }
  std::string dir_;
  bool mounted_ = false;
};

TEST_F(DurableFileTest, PartialPathIsAHiddenSibling) {
  EXPECT_EQ(partial_path("/a/b/summary.json"), "/a/b/.summary.json.partial");
  EXPECT_EQ(partial_path("x.png"), ".x.png.partial");
}

TEST_F(DurableFileTest, AtomicWriteReplacesAndLeavesNoTemporary) {
  const std::string path = dir_ + "/f.txt";
  std::string error;
  ASSERT_EQ(write_file_atomic(path, "old\n", 4, &error), Status::kOk) << error;
  ASSERT_EQ(write_file_atomic(path, "new content\n", 12, &error), Status::kOk) << error;
  EXPECT_EQ(read_all(path), "new content\n");
  EXPECT_EQ(list_dir(dir_), std::vector<std::string>{"f.txt"});
}

TEST_F(DurableFileTest, AtomicWriteIntoAMissingFolderNamesTheFile) {
  std::string error;
  const std::string path = dir_ + "/missing/f.txt";
  EXPECT_EQ(write_file_atomic(path, "x", 1, &error), Status::kDeviceError);
  EXPECT_EQ(error, path + ": No such file or directory");
}

TEST_F(DurableFileTest, FullDeviceKeepsTheOldFileWhole) {
  if (!mount_small_device(16384)) GTEST_SKIP() << "cannot mount a tmpfs (needs root)";
  const std::string path = dir_ + "/f.bin";
  std::string error;
  ASSERT_EQ(write_file_atomic(path, "old", 3, &error), Status::kOk) << error;
  const std::vector<char> big(64 * 1024, 'x');
  EXPECT_EQ(write_file_atomic(path, big.data(), big.size(), &error), Status::kDeviceError);
  EXPECT_EQ(error, path + ": No space left on device");
  EXPECT_EQ(read_all(path), "old");
  EXPECT_EQ(list_dir(dir_), std::vector<std::string>{"f.bin"});  // the temporary is gone
}

TEST_F(DurableFileTest, FullDeviceFailsAPngWithoutAPartialFile) {
  if (!mount_small_device(16384)) GTEST_SKIP() << "cannot mount a tmpfs (needs root)";
  // Noise does not compress: 128x128 RGB is 48 KiB of PNG.
  std::vector<uint8_t> px(128 * 128 * 3);
  uint32_t x = 1;
  for (uint8_t& p : px) p = static_cast<uint8_t>((x = x * 1664525u + 1013904223u) >> 24);
  const std::string path = dir_ + "/noise.png";
  std::string error;
  EXPECT_EQ(synthetic::write_png_rgb8(path.c_str(), px.data(), 128, 128, 6, &error),
            Status::kDeviceError);
  EXPECT_EQ(error, path + ": No space left on device");
  EXPECT_TRUE(list_dir(dir_).empty());
}

TEST_F(DurableFileTest, AppenderKeepsWholeLinesWhenTheDeviceFills) {
  if (!mount_small_device(8192)) GTEST_SKIP() << "cannot mount a tmpfs (needs root)";
  const std::string path = dir_ + "/lines.txt";
  LineAppender f;
  std::string error;
  ASSERT_EQ(f.open(path, &error), Status::kOk) << error;
  const std::string line = std::string(99, 'a') + "\n";  // 100 bytes: 8192 is not a multiple
  int appended = 0;
  Status s = Status::kOk;
  while ((s = f.append(line, &error)) == Status::kOk) ++appended;
  EXPECT_EQ(s, Status::kDeviceError);
  EXPECT_EQ(error, path + ": No space left on device");
  EXPECT_GT(appended, 0);
  const std::string text = read_all(path);
  EXPECT_EQ(text.size(), static_cast<size_t>(appended) * line.size());
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(f.close(&error), Status::kOk) << error;
}

TEST_F(DurableFileTest, AppenderWritesEachLineAtOnce) {
  const std::string path = dir_ + "/lines.txt";
  LineAppender f;
  std::string error;
  ASSERT_EQ(f.open(path, &error), Status::kOk) << error;
  ASSERT_EQ(f.append("1 2 3\n", &error), Status::kOk);
  EXPECT_EQ(read_all(path), "1 2 3\n");  // on disk before close: nothing is buffered
  ASSERT_EQ(f.append("4 5 6\n", &error), Status::kOk);
  ASSERT_EQ(f.close(&error), Status::kOk) << error;
  EXPECT_EQ(read_all(path), "1 2 3\n4 5 6\n");
}

}  // namespace
}  // namespace io
}  // namespace deeptam
