// The one preset lookup every loader uses: known answers for the folder
// order, the name prefix, file paths and the not-found message.
#include "funphase/core/preset_path.h"

#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "funphase/core/error.h"

namespace fs = std::filesystem;
using namespace funphase;

namespace {

const char* const kConfigDirVar = "FUNPHASE_CONFIG_DIR";

// Sets FUNPHASE_CONFIG_DIR (unsets it for nullptr) and restores the old value.
class ConfigDirGuard {
 public:
  explicit ConfigDirGuard(const char* value) {
    if (const char* old = std::getenv(kConfigDirVar)) saved_ = std::string(old);
    if (value) {
      ::setenv(kConfigDirVar, value, 1);
    } else {
      ::unsetenv(kConfigDirVar);
    }
  }
  ~ConfigDirGuard() {
    if (saved_) {
      ::setenv(kConfigDirVar, saved_->c_str(), 1);
    } else {
      ::unsetenv(kConfigDirVar);
    }
  }
  ConfigDirGuard(const ConfigDirGuard&) = delete;
  ConfigDirGuard& operator=(const ConfigDirGuard&) = delete;

 private:
  std::optional<std::string> saved_;
};

// An empty folder holding the given (empty-object) preset files.
fs::path preset_dir(const std::string& name, const std::vector<std::string>& files) {
  fs::path dir = fs::temp_directory_path() / ("funphase_preset_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (const auto& file : files) std::ofstream(dir / file) << "{}\n";
  return dir;
}

// The source tree's configs/, the second folder searched.
fs::path source_configs() { return fs::path(FUNPHASE_SOURCE_DIR) / "configs"; }

// Paths as strings (GoogleTest cannot print std::filesystem::path).
std::vector<std::string> strings(const std::vector<fs::path>& paths) {
  std::vector<std::string> out;
  for (const auto& p : paths) out.push_back(p.string());
  return out;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const PresetLookup kDiffusion{"diffusion", "diffusion_"};
const PresetLookup kDeepPhase{"DeepPhase", "deepphase_", true};

}  // namespace

TEST(PresetPath, SearchesEnvironmentThenSourceTreeThenWorkingFolder) {
  {
    ConfigDirGuard env("/some/where");
    std::vector<std::string> want = {"/some/where", source_configs().string(), "configs"};
    EXPECT_EQ(strings(preset_search_dirs()), want);
  }
  ConfigDirGuard unset(nullptr);
  std::vector<std::string> want = {source_configs().string(), "configs"};
  EXPECT_EQ(strings(preset_search_dirs()), want);
}

TEST(PresetPath, ConfigDirWinsOverSourceTree) {
  // configs/diffusion_tiny.json exists in the source tree too.
  fs::path dir = preset_dir("env_wins", {"diffusion_tiny.json"});
  {
    ConfigDirGuard env(dir.c_str());
    EXPECT_EQ(find_preset_file("tiny", kDiffusion).string(), (dir / "diffusion_tiny.json").string());
  }
  {
    ConfigDirGuard unset(nullptr);
    EXPECT_EQ(find_preset_file("tiny", kDiffusion).string(), (source_configs() / "diffusion_tiny.json").string());
  }
  fs::remove_all(dir);
}

TEST(PresetPath, PrefixIsAppliedOnceToBareNames) {
  fs::path dir = preset_dir("prefix", {"controller_zz_probe.json", "zz_probe.json"});
  ConfigDirGuard env(dir.c_str());
  const PresetLookup controller{"controller", "controller_"};
  EXPECT_EQ(find_preset_file("zz_probe", controller).string(), (dir / "controller_zz_probe.json").string());
  EXPECT_EQ(find_preset_file("controller_zz_probe", controller).string(),
            (dir / "controller_zz_probe.json").string());
  // No prefix: the name as given.
  EXPECT_EQ(find_preset_file("zz_probe").string(), (dir / "zz_probe.json").string());
  fs::remove_all(dir);
}

TEST(PresetPath, UnprefixedNameIsTriedOnlyWhenAskedAndOnlyAfterThePrefixedOne) {
  fs::path dir = preset_dir("unprefixed", {"zz_probe.json", "tiny.json"});
  ConfigDirGuard env(dir.c_str());
  EXPECT_EQ(find_preset_file("zz_probe", kDeepPhase).string(), (dir / "zz_probe.json").string());
  EXPECT_THROW(find_preset_file("zz_probe", kDiffusion), Error);
  // The source tree's deepphase_tiny.json beats tiny.json in the first folder.
  EXPECT_EQ(find_preset_file("tiny", kDeepPhase).string(), (source_configs() / "deepphase_tiny.json").string());
  fs::remove_all(dir);
}

TEST(PresetPath, FilePathsAreReturnedAsGiven) {
  EXPECT_TRUE(is_preset_file_path("my.json"));
  EXPECT_TRUE(is_preset_file_path("runs/config"));
  EXPECT_FALSE(is_preset_file_path("tiny"));
  EXPECT_FALSE(is_preset_file_path(".json"));
  // Neither prefixed nor searched for, nor checked: reading reports a missing file.
  EXPECT_EQ(find_preset_file("my.json", kDiffusion).string(), "my.json");
  EXPECT_EQ(find_preset_file("elsewhere/tiny.json", kDeepPhase).string(), "elsewhere/tiny.json");
  EXPECT_EQ(find_preset_file("/no/such/folder/tiny").string(), "/no/such/folder/tiny");
}

TEST(PresetPath, MissingPresetNamesEveryFileTried) {
  fs::path dir = preset_dir("missing", {});
  ConfigDirGuard env(dir.c_str());
  const std::string src = source_configs().string();
  EXPECT_EQ(message_of([] { find_preset_file("zz_none", kDiffusion); }),
            "diffusion preset 'zz_none' not found (looked for " + (dir / "diffusion_zz_none.json").string() + ", " +
                src + "/diffusion_zz_none.json, configs/diffusion_zz_none.json)");
  EXPECT_EQ(message_of([] { find_preset_file("zz_none"); }),
            "preset 'zz_none' not found (looked for " + (dir / "zz_none.json").string() + ", " + src +
                "/zz_none.json, configs/zz_none.json)");
  EXPECT_EQ(message_of([] { find_preset_file("zz_none", kDeepPhase); }),
            "DeepPhase preset 'zz_none' not found (looked for " + (dir / "deepphase_zz_none.json").string() + ", " +
                src + "/deepphase_zz_none.json, configs/deepphase_zz_none.json, " +
                (dir / "zz_none.json").string() + ", " + src + "/zz_none.json, configs/zz_none.json)");
  fs::remove_all(dir);
}
