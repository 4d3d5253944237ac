// `--model NAME|DIR --precision int8|float` resolution (cli/model_dir.h).
#include "cli/model_dir.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>

namespace deeptam {
namespace cli {
namespace {

class ModelDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/deeptam_models_XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    root_ = tmpl;
    ASSERT_EQ(::mkdir((root_ + "/m").c_str(), 0755), 0);
    ASSERT_EQ(::mkdir((root_ + "/m/int8").c_str(), 0755), 0);
    ASSERT_EQ(::mkdir((root_ + "/bare").c_str(), 0755), 0);
    std::ofstream(root_ + "/m/README.md") << "float/: run make-float.sh\n";
    ASSERT_EQ(::setenv("DEEPTAM_MODELS_DIR", root_.c_str(), 1), 0);
  }
  void TearDown() override {
    ::unsetenv("DEEPTAM_MODELS_DIR");
    std::remove((root_ + "/m/README.md").c_str());
    ::rmdir((root_ + "/m/int8").c_str());
    ::rmdir((root_ + "/m").c_str());
    ::rmdir((root_ + "/bare").c_str());
    ::rmdir(root_.c_str());
  }
  std::string root_;
};

TEST_F(ModelDirTest, NamedModelResolvesUnderTheModelsRoot) {
  std::string dir, error;
  ASSERT_TRUE(resolve_model_dir("m", "int8", &dir, &error)) << error;
  EXPECT_EQ(dir, root_ + "/m/int8");
}

TEST_F(ModelDirTest, MissingPrecisionFolderPointsAtTheModelCard) {
  std::string dir, error;
  EXPECT_FALSE(resolve_model_dir("m", "float", &dir, &error));
  EXPECT_NE(error.find(root_ + "/m/float"), std::string::npos) << error;
  EXPECT_NE(error.find(root_ + "/m/README.md says how to make it"), std::string::npos) << error;
}

TEST_F(ModelDirTest, UnknownModelOrCardlessFolderHasNoCardHint) {
  std::string dir, error;
  EXPECT_FALSE(resolve_model_dir("nope", "int8", &dir, &error));
  EXPECT_NE(error.find("no model named 'nope'"), std::string::npos) << error;
  EXPECT_EQ(error.find("README.md"), std::string::npos) << error;
  EXPECT_FALSE(resolve_model_dir("bare", "int8", &dir, &error));
  EXPECT_EQ(error.find("README.md"), std::string::npos) << error;
}

TEST_F(ModelDirTest, BadPrecisionAndMissingFolderAreNamed) {
  std::string dir, error;
  EXPECT_FALSE(resolve_model_dir("m", "fp16", &dir, &error));
  EXPECT_NE(error.find("'fp16' is not int8 or float"), std::string::npos) << error;
  EXPECT_FALSE(resolve_model_dir(root_ + "/absent", "int8", &dir, &error));
  EXPECT_NE(error.find("does not exist"), std::string::npos) << error;
  ASSERT_TRUE(resolve_model_dir(root_ + "/m/int8", "float", &dir, &error)) << error;
  EXPECT_EQ(dir, root_ + "/m/int8");  // a folder is taken as given, whatever --precision says
}

}  // namespace
}  // namespace cli
}  // namespace deeptam
